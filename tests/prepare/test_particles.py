"""Particle properties on synthetic ground: counts, nearest points, normals, exclusivity."""

from __future__ import annotations

import numpy as np
import pytest
from prepare_helpers import flat_config, run
from scipy.spatial import cKDTree

from tsunamisph.geometry.terrain import surface_height, terrain_mesh
from tsunamisph.gis.dem import Terrain
from tsunamisph.gis.region import Grid
from tsunamisph.model.closest import closest_on_terrain, closest_on_triangles

E0, N0 = 500000.0, 6300000.0


def _box_geojson(tmp_path, rings, heights):
    import json

    feats = [
        {
            "type": "Feature",
            "properties": {"height": h},
            "geometry": {"type": "Polygon", "coordinates": r},
        }
        for r, h in zip(rings, heights, strict=True)
    ]
    path = tmp_path / "b.geojson"
    path.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32756"}},
                "features": feats,
            }
        )
    )
    return path


def _ring(x0, y0, x1, y1):
    return [
        [
            [E0 + x0, N0 + y0],
            [E0 + x1, N0 + y0],
            [E0 + x1, N0 + y1],
            [E0 + x0, N0 + y1],
            [E0 + x0, N0 + y0],
        ]
    ]


@pytest.fixture(scope="module")
def flat_box(tmp_path_factory, load):
    tmp = tmp_path_factory.mktemp("flat")
    bfile = _box_geojson(tmp, [_ring(10.3, 8.3, 30.3, 18.3)], [8.0])
    cfg = flat_config(
        buildings={"files": [str(bfile)], "burial_depth": 5.0},
        boundary={"layers": 3, "building_fill": "solid"},
        water={
            "bodies": [
                {
                    "kind": "block",
                    "crs": "EPSG:32756",
                    "depth": 4.0,
                    "bbox": [E0 + 32, N0 + 0, E0 + 40, N0 + 30],
                    "long_wave_direction": [-1.0, 0.0],
                }
            ]
        },
    )
    report = run(cfg, tmp / "out")
    return report, *load(tmp / "out")


def test_flat_terrain_layers_and_counts(flat_box):
    report, doc, b, fl = flat_box
    terrain = b.position[b.body == 0]
    # flat ground at z = 2: 3 layers at 1.5, 0.5, -0.5 over the 40 x 30 columns minus the building
    assert sorted(np.unique(terrain[:, 2]).tolist()) == [-0.5, 0.5, 1.5]
    np.testing.assert_allclose(b.surface_point[b.body == 0][:, 2], 2.0)
    np.testing.assert_allclose(b.normal[b.body == 0], [[0, 0, 1]] * len(terrain), atol=1e-12)
    assert report["particles"]["duplicate_sites"] == 0


def test_solid_building_count_is_volume_over_spacing_cubed(flat_box):
    report, doc, b, fl = flat_box
    bld = b.position[b.body == 1]
    # 20 x 10 m footprint, from the ground minus 3 layers (z = -1) to the roof (2 + 8 = 10)
    expected = 20 * 10 * (10.0 - (2.0 - 3.0))
    assert len(bld) == pytest.approx(expected, rel=0.05)
    body = doc["bodies"][1]
    assert body["top"] == pytest.approx(10.0) and body["base"] == pytest.approx(-3.0)


def test_nearest_points_lie_on_walls_and_normals_point_out(flat_box):
    report, doc, b, fl = flat_box
    sel = b.body == 1
    p, q, n = b.position[sel], b.surface_point[sel], b.normal[sel]
    x, y = q[:, 0], q[:, 1]
    on_wall = (
        np.isclose(x, 10.3) | np.isclose(x, 30.3) | np.isclose(y, 8.3) | np.isclose(y, 18.3)
    ) & (q[:, 2] <= 10.0 + 1e-9)
    on_roof = np.isclose(q[:, 2], 10.0)
    assert (on_wall | on_roof).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    d = np.linalg.norm(q - p, axis=1)
    # the normal points from the particle to its surface point (out of the solid)
    assert (np.einsum("ij,ij->i", n, q - p) >= d - 1e-9).all()
    # layered terrain: every terrain particle within the wall thickness (3 dx) of the ground
    all_d = np.linalg.norm(b.surface_point - b.position, axis=1)[b.body == 0]
    assert all_d.max() < 3.0


def test_no_gap_at_the_foot_of_the_walls(flat_box):
    report, doc, b, fl = flat_box
    tree = cKDTree(b.position)
    # points along the foot of the walls, on the ground (z = 2), all round the building
    t = np.linspace(0, 1, 200)
    foot = np.vstack(
        [
            np.column_stack([10.3 + 20 * t, np.full_like(t, 8.3)]),
            np.column_stack([10.3 + 20 * t, np.full_like(t, 18.3)]),
            np.column_stack([np.full_like(t, 10.3), 8.3 + 10 * t]),
            np.column_stack([np.full_like(t, 30.3), 8.3 + 10 * t]),
        ]
    )
    for dz in (0.0, -0.5, -1.0):
        d, _ = tree.query(np.column_stack([foot, np.full(len(foot), 2.0 + dz)]))
        assert d.max() < 1.0  # every point of the wall foot has a wall particle within dx


def test_water_block_volume_velocity_and_clearance(flat_box):
    report, doc, b, fl = flat_box
    # block 8 m x 30 m x 4 m on flat ground: one particle per cubic metre
    assert len(fl) == 8 * 30 * 4
    np.testing.assert_allclose(fl.velocity[:, 0], -np.sqrt(9.81 * 4.0))
    assert fl.position[:, 2].min() == pytest.approx(2.5)
    tree = cKDTree(b.position)
    d, _ = tree.query(fl.position)
    assert d.min() >= 1.0 - 1e-9  # no water particle on a wall site


def test_shell_fill_keeps_only_layers_near_walls_and_roof(tmp_path, load):
    bfile = _box_geojson(tmp_path, [_ring(5.0, 5.0, 35.0, 25.0)], [10.0])
    cfg = flat_config(buildings={"files": [str(bfile)]}, boundary={"layers": 2})
    run(cfg, tmp_path / "out")
    _, b, _ = load(tmp_path / "out")
    d = np.linalg.norm(b.surface_point - b.position, axis=1)[b.body == 1]
    assert d.max() < 2.0
    interior_column = b.position[
        (b.body == 1)
        & (np.abs(b.position[:, 0] - 20.5) < 0.1)
        & (np.abs(b.position[:, 1] - 15.5) < 0.1)
    ]
    assert sorted(interior_column[:, 2].tolist()) == [10.5, 11.5]  # roof 12: 2 layers


def _wavy_terrain(n=40, res=1.0):
    x = np.arange(n + 1) * res
    gx, gy = np.meshgrid(x, x)
    z = 3.0 * np.sin(gx / 6.0) * np.cos(gy / 9.0) + 0.4 * gx
    return Terrain(Grid(crs=None, x0=0, y0=0, res=res, nx=n, ny=n), z)


def test_closest_on_terrain_matches_brute_force_over_all_triangles():
    t = _wavy_terrain()
    v, f = terrain_mesh(t)
    rng = np.random.default_rng(3)
    xy = rng.uniform(5, 35, size=(300, 2))
    z = surface_height(t, xy[:, 0], xy[:, 1]) - rng.uniform(0, 3.0, 300)
    p = np.column_stack([xy, z])
    q, n = closest_on_terrain(t, p)
    tri = v[f]
    brute = np.empty(len(p))
    for k in range(len(p)):
        c = closest_on_triangles(p[k], tri[:, 0], tri[:, 1], tri[:, 2])
        brute[k] = np.min(np.linalg.norm(c - p[k], axis=1))
    np.testing.assert_allclose(np.linalg.norm(q - p, axis=1), brute, atol=1e-9)
    assert (n[:, 2] > 0).all()
