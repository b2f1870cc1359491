"""Building wall particles: lattice sites inside each prism, near its walls and roof.

A site of a column owned by building ``b`` (column centre inside the footprint) at height ``z``
with ``max(base, f - L) <= z <= top`` (``f`` the ground at the column, ``L = layers dx``) lies
inside the prism. Its nearest point on the prism surface is exact and cheap because the walls
are vertical:

* walls: the nearest point of the footprint boundary in plan (all rings, holes included) at the
  same height, distance ``d_w`` (computed once per column);
* roof: ``(x, y, top)``, distance ``top - z``.

The nearer of the two is the surface point; the outward normal is the unit vector from the site
to it (horizontal for walls, +z for the roof), or the edge's outward normal for a site exactly on
a wall. The buried floor is not a wet surface and is not used. With ``shell`` fill a site is kept
when ``min(d_w, top - z) < L``; ``solid`` keeps every site.

No gap at the ground: the sites go down to ``f - L`` (or the base, which is ``burial_depth``
below the lowest ground), i.e. as deep as the terrain layers next to the building, and terrain
sites inside the prism are left to the building (:mod:`terrain_fill`), so the wall layers and the
ground layers meet without a hole along the foot of every wall.
"""

from __future__ import annotations

import numpy as np

from tsunamisph.geometry.extrude import rings_of
from tsunamisph.geometry.terrain import surface_height
from tsunamisph.gis.dem import Terrain
from tsunamisph.gis.footprints import Building
from tsunamisph.model.closest import closest_on_segments
from tsunamisph.model.lattice import Lattice, expand_columns
from tsunamisph.model.particles import Boundary
from tsunamisph.prepare.config import BuildingFill


def boundary_segments(b: Building) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments ``a -> b`` of all rings (oriented: outside on the right) and outward normals."""
    a_list, b_list = [], []
    for part in b.parts():
        for ring in rings_of(part):
            a_list.append(ring)
            b_list.append(np.roll(ring, -1, axis=0))
    a, bb = np.vstack(a_list), np.vstack(b_list)
    t = bb - a
    n = np.column_stack([t[:, 1], -t[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return a, bb, n


def fill_building(
    b: Building, terrain: Terrain, lat: Lattice, layers: int, fill: BuildingFill
) -> Boundary:
    """Wall particles of one building (body ``b.body``)."""
    dx = lat.dx
    thick = layers * dx
    ii, jj = lat.columns_in(b.footprint, mask=lat.owner == b.body)
    if ii.size == 0:
        return Boundary.empty()
    x, y = lat.centres(ii, jj)
    pc = np.column_stack([x, y])
    a, bb, edge_n = boundary_segments(b)
    q2, dw, seg = closest_on_segments(pc, a, bb)
    f = surface_height(terrain, x, y)
    k0 = lat.k_from(np.maximum(b.base, f - thick))
    k1 = lat.k_to(np.full(len(x), b.top))
    col, k = expand_columns(k0, k1)
    z = lat.z(k)
    d_roof = b.top - z
    d_wall = dw[col]
    if fill == BuildingFill.shell:
        keep = np.minimum(d_roof, d_wall) < thick
        col, z, d_roof, d_wall = col[keep], z[keep], d_roof[keep], d_wall[keep]
    p = np.column_stack([x[col], y[col], z])
    roof = d_roof < d_wall
    q = np.where(
        roof[:, None],
        np.column_stack([p[:, :2], np.full(len(p), b.top)]),
        np.column_stack([q2[col], z]),
    )
    d_h = q2[col] - pc[col]
    on_wall = d_wall < 1e-6 * dx
    n_wall = np.where(
        on_wall[:, None], edge_n[seg[col]], d_h / np.where(on_wall, 1.0, d_wall)[:, None]
    )
    n = np.where(
        roof[:, None], np.array([0.0, 0.0, 1.0]), np.column_stack([n_wall, np.zeros(len(p))])
    )
    return Boundary(p, q, n, np.full(len(p), b.body, np.int32))


def fill_buildings(
    buildings: list[Building],
    terrain: Terrain,
    lat: Lattice,
    layers: int,
    fill: BuildingFill,
    progress=None,
) -> Boundary:
    parts = []
    for b in buildings:
        parts.append(fill_building(b, terrain, lat, layers, fill))
        if progress is not None:
            progress(1)
    return Boundary.concat(parts)
