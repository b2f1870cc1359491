"""Buildings as closed prisms: footprint extruded from a buried base up to the roof.

Levels (reference system, "Building STL"): ``ground`` = min/mean/max of the terrain under the
footprint (sampled at its vertices and at the grid nodes inside it), ``top = ground + height``,
``base = lowest ground under the footprint - burial_depth``, so the prism reaches below the
terrain everywhere and water cannot pass under the building.

Mesh: the footprint (holes included) is oriented with exterior counter-clockwise and holes
clockwise (shapely ``orient``), triangulated once by ear clipping (mapbox-earcut, no Steiner
points); the roof uses these triangles at ``top``, the floor the reversed ones at ``base``, and
each ring edge ``a -> b`` becomes the wall quad ``(a, b, b', a')``. Roof, floor and walls share
their vertices, so each part is watertight, and every face is wound counter-clockwise seen from
outside (normals outward): for a counter-clockwise ring the right-hand side of ``a -> b`` is the
outside.
"""

from __future__ import annotations

import mapbox_earcut
import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from tsunamisph.geometry.terrain import surface_height
from tsunamisph.gis.dem import Terrain
from tsunamisph.gis.footprints import Building
from tsunamisph.prepare.config import BuildingsConfig, GroundReference


def ground_samples(terrain: Terrain, footprint) -> np.ndarray:
    """Terrain heights under a footprint: at its vertices and at the grid nodes inside it."""
    xy = shapely.get_coordinates(footprint)
    g = terrain.grid
    minx, miny, maxx, maxy = footprint.bounds
    i0, i1 = int(np.ceil(minx / g.res)), int(np.floor(maxx / g.res))
    j0, j1 = int(np.ceil(miny / g.res)), int(np.floor(maxy / g.res))
    if i1 >= i0 and j1 >= j0:
        gx, gy = np.meshgrid(g.res * np.arange(i0, i1 + 1), g.res * np.arange(j0, j1 + 1))
        inside = shapely.contains_xy(footprint, gx.ravel(), gy.ravel())
        xy = np.vstack([xy, np.column_stack([gx.ravel()[inside], gy.ravel()[inside]])])
    return surface_height(terrain, xy[:, 0], xy[:, 1])


def set_levels(buildings: list[Building], terrain: Terrain, cfg: BuildingsConfig) -> None:
    """Fill ``ground``, ``base`` and ``top`` of every building from the terrain."""
    pick = {
        GroundReference.min: np.min,
        GroundReference.mean: np.mean,
        GroundReference.max: np.max,
    }[cfg.ground]
    for b in buildings:
        z = ground_samples(terrain, b.footprint)
        b.ground = float(pick(z))
        b.top = b.ground + b.height
        b.base = float(z.min()) - cfg.burial_depth


def rings_of(poly: Polygon) -> list[np.ndarray]:
    """Rings (open, no repeated end point) of an oriented polygon: exterior first."""
    poly = orient(poly, 1.0)
    return [np.asarray(r.coords)[:-1, :2] for r in (poly.exterior, *poly.interiors)]


def extrude_polygon(poly: Polygon, base: float, top: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed prism of one polygon: vertices ``(2n, 3)`` and outward-wound triangles."""
    rings = rings_of(poly)
    xy = np.vstack(rings)
    n = len(xy)
    ends = np.cumsum([len(r) for r in rings]).astype(np.uint32)
    tri = mapbox_earcut.triangulate_float64(xy, ends).reshape(-1, 3).astype(np.int64)
    a, b, c = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    tri[cross < 0] = tri[cross < 0][:, ::-1]  # counter-clockwise seen from above
    walls = []
    start = 0
    for r in rings:
        k = np.arange(len(r))
        va = start + k
        vb = start + (k + 1) % len(r)
        walls.append(np.column_stack([va, vb, vb + n]))
        walls.append(np.column_stack([va, vb + n, va + n]))
        start += len(r)
    verts = np.vstack(
        [np.column_stack([xy, np.full(n, base)]), np.column_stack([xy, np.full(n, top)])]
    )
    faces = np.vstack([tri + n, tri[:, ::-1], *walls])
    return verts, faces


def building_mesh(b: Building) -> tuple[np.ndarray, np.ndarray]:
    """All parts of one building as one mesh (each part a closed prism)."""
    verts, faces, off = [], [], 0
    for part in b.parts():
        v, f = extrude_polygon(part, b.base, b.top)
        verts.append(v)
        faces.append(f + off)
        off += len(v)
    return np.vstack(verts), np.vstack(faces)
