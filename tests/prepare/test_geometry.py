"""Geometry: extruded buildings are closed, outward, of the right volume; closest points exact."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import MultiPolygon, Polygon

from tsunamisph.geometry.checks import check_closed
from tsunamisph.geometry.extrude import building_mesh, extrude_polygon
from tsunamisph.geometry.stl import read_stl, write_stl
from tsunamisph.gis.footprints import Building
from tsunamisph.model.closest import closest_on_segments, closest_on_triangles

COURTYARD = Polygon([(0, 0), (20, 0), (20, 12), (0, 12)], [[(5, 4), (5, 8), (12, 8), (12, 4)]])
L_SHAPE = Polygon([(0, 0), (10, 0), (10, 3), (3, 3), (3, 9), (0, 9)])  # concave


@pytest.mark.parametrize("poly", [COURTYARD, L_SHAPE, L_SHAPE.reverse()], ids=["hole", "L", "cw"])
def test_extruded_footprint_is_closed_outward_and_has_area_times_height(poly):
    base, top = -5.0, 7.5
    v, f = extrude_polygon(poly, base, top)
    c = check_closed(v, f)
    assert c["watertight"] and c["winding_consistent"] and c["outward_normals"]
    assert c["degenerate_triangles"] == 0
    assert c["volume"] == pytest.approx(poly.area * (top - base), rel=1e-12)
    mesh = trimesh.Trimesh(v, f, process=False)
    # every face normal points away from the solid: a point just off each face along its normal
    # lies outside the prism, one just behind it inside
    for sign, expect in ((1e-3, False), (-1e-3, True)):
        probe = mesh.triangles_center + sign * mesh.face_normals
        inside = shapely.contains_xy(poly, probe[:, 0], probe[:, 1]) & (
            (probe[:, 2] > base) & (probe[:, 2] < top)
        )
        assert (inside == expect).all()


def test_multipolygon_building_has_one_closed_part_per_polygon():
    mp = MultiPolygon([COURTYARD, Polygon([(30, 0), (34, 0), (34, 4), (30, 4)])])
    b = Building("b", "b", mp, 6.0, "attribute", body=1, ground=1.0, base=-4.0, top=7.0)
    v, f = building_mesh(b)
    mesh = trimesh.Trimesh(v, f, process=False)
    assert mesh.is_watertight
    assert len(mesh.split(only_watertight=True)) == 2
    assert mesh.volume == pytest.approx(mp.area * 11.0, rel=1e-12)


def test_stl_roundtrip_keeps_triangles_normals_and_body_ids(tmp_path):
    v, f = extrude_polygon(L_SHAPE, 0.0, 3.0)
    write_stl(tmp_path / "b.stl", v, f, attr=np.full(len(f), 7))
    tri, normals, attr = read_stl(tmp_path / "b.stl")
    assert tri.shape == (len(f), 3, 3)
    np.testing.assert_allclose(tri, v[f], atol=1e-5)
    assert (attr == 7).all()
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    np.testing.assert_allclose(normals, n / np.linalg.norm(n, axis=1, keepdims=True), atol=1e-6)
    loaded = trimesh.load(tmp_path / "b.stl")
    assert loaded.is_watertight


def test_closest_point_on_triangle_matches_dense_sampling():
    rng = np.random.default_rng(1)
    a, b, c = rng.normal(size=(3, 3))
    p = rng.normal(scale=2.0, size=(400, 3))
    q = closest_on_triangles(p, a, b, c)
    # dense barycentric samples of the triangle
    s, t = np.meshgrid(np.linspace(0, 1, 301), np.linspace(0, 1, 301))
    keep = s + t <= 1
    pts = a + s[keep, None] * (b - a) + t[keep, None] * (c - a)
    brute = np.min(np.linalg.norm(p[:, None] - pts[None], axis=2), axis=1)
    exact = np.linalg.norm(q - p, axis=1)
    assert (exact <= brute + 1e-12).all()
    assert np.max(brute - exact) < 0.02  # sampling resolution


def test_closest_point_on_segments():
    a = np.array([[0.0, 0.0], [10.0, 0.0]])
    b = np.array([[10.0, 0.0], [10.0, 10.0]])
    q, d, seg = closest_on_segments(np.array([[5.0, 2.0], [12.0, 5.0], [-1.0, -1.0]]), a, b)
    np.testing.assert_allclose(q, [[5, 0], [10, 5], [0, 0]])
    np.testing.assert_allclose(d, [2, 2, np.sqrt(2)])
    assert seg.tolist() == [0, 1, 0]
