"""Terrain wall particles: the lattice sites within ``layers`` spacings below the ground.

For each lattice column with ground height ``f`` (the triangulated surface at the column centre),
candidate sites run from the highest centre at or below ``f`` down to ``f - L / cos(theta)``,
where ``L = layers * dx`` and ``theta`` is the steepest slope among the 3 x 3 cells around the
column (so steep ground still gets ``layers`` layers measured perpendicular to it; slopes are
capped at ~81 degrees). For each candidate the nearest surface point is computed
(:func:`~tsunamisph.model.closest.closest_on_terrain`) and the site is kept when its distance is
below ``L``. Sites inside a building prism (owner column, at or above its base) are left to the
building, which fills them itself.

The outward normal at a particle is the direction from the particle to its nearest surface point
(the gradient of the distance field, consistent with mirroring the particle across the wall as
the virtual-marker method does); for a particle on the surface itself, the triangle's normal.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import minimum_filter

from tsunamisph.geometry.terrain import surface_height
from tsunamisph.gis.dem import Terrain
from tsunamisph.gis.footprints import Building
from tsunamisph.model.closest import closest_on_terrain
from tsunamisph.model.lattice import Lattice, expand_columns
from tsunamisph.model.particles import Boundary

_MIN_COS = 0.15


def min_cos_per_column(terrain: Terrain, lat: Lattice) -> np.ndarray:
    """cos of the steepest slope among the 3 x 3 cells around each lattice column."""
    g = terrain.grid
    z = terrain.z
    # the two triangles of each cell: (00, 10, 11) and (00, 11, 01)
    gx1, gy1 = (z[:-1, 1:] - z[:-1, :-1]) / g.res, (z[1:, 1:] - z[:-1, 1:]) / g.res
    gx2, gy2 = (z[1:, 1:] - z[1:, :-1]) / g.res, (z[1:, :-1] - z[:-1, :-1]) / g.res
    cos = np.minimum(1 / np.sqrt(1 + gx1**2 + gy1**2), 1 / np.sqrt(1 + gx2**2 + gy2**2))
    cos = minimum_filter(cos, size=3, mode="nearest")
    jj, ii = np.meshgrid(np.arange(lat.ny), np.arange(lat.nx), indexing="ij")
    x, y = lat.centres(ii, jj)
    ci = np.clip((x / g.res).astype(np.int64), 0, g.nx - 1)
    cj = np.clip((y / g.res).astype(np.int64), 0, g.ny - 1)
    return np.maximum(cos[cj, ci], _MIN_COS)


def outward_normals(p: np.ndarray, q: np.ndarray, face_n: np.ndarray, dx: float) -> np.ndarray:
    """(q - p)/|q - p|, or the face normal where the particle is on the surface."""
    d = q - p
    dist = np.linalg.norm(d, axis=1)
    on = dist < 1e-6 * dx
    n = np.where(on[:, None], face_n, d / np.where(on, 1.0, dist)[:, None])
    return n


def fill_terrain(
    terrain: Terrain,
    lat: Lattice,
    buildings: list[Building],
    layers: int,
    progress=None,
    rows_per_block: int = 64,
) -> Boundary:
    """Terrain wall particles (body 0), row block by row block (memory ~ particle count)."""
    dx = lat.dx
    thick = layers * dx
    cos = min_cos_per_column(terrain, lat)
    base_of = np.full(len(buildings) + 1, np.inf)
    for b in buildings:
        base_of[b.body] = b.base
    parts: list[Boundary] = []
    for j0 in range(0, lat.ny, rows_per_block):
        rows = slice(j0, min(lat.ny, j0 + rows_per_block))
        jj, ii = np.nonzero(lat.inside[rows])
        jj = jj + j0
        x, y = lat.centres(ii, jj)
        f = surface_height(terrain, x, y)
        k1 = lat.k_to(f)
        k0 = lat.k_from(f - thick / cos[jj, ii])
        col, k = expand_columns(k0, k1)
        z = lat.z(k)
        owner = lat.owner[jj[col], ii[col]]
        keep = z < base_of[owner]  # owner 0 has base +inf: always terrain
        col, z = col[keep], z[keep]
        p = np.column_stack([x[col], y[col], z])
        q, face_n = closest_on_terrain(terrain, p)
        dist = np.linalg.norm(q - p, axis=1)
        ok = dist < thick
        p, q, face_n = p[ok], q[ok], face_n[ok]
        parts.append(Boundary(p, q, outward_normals(p, q, face_n, dx), np.zeros(len(p), np.int32)))
        if progress is not None:
            progress(rows.stop - rows.start)
    return Boundary.concat(parts)
