"""Closest points on triangles and on the terrain height field, vectorised.

:func:`closest_on_triangles` is Ericson's region test (C. Ericson, *Real-Time Collision
Detection*, Morgan Kaufmann 2005, section 5.1.5 "Closest point on triangle to point"): the point is
classified into one of the seven Voronoi regions of the triangle (3 vertices, 3 edges, face) from
dot products, all regions evaluated at once with numpy and the first matching one selected.

:func:`closest_on_terrain` finds, for points near the terrain, the nearest point of the
triangulated height field (the same surface as ``terrain.stl``):

1. start from the point's own column; project the point onto the plane of the triangle under the
   current estimate, and repeat (3 iterations). On a smooth surface this converges to the foot of
   the perpendicular (the nearest point when it lies inside a triangle);
2. then test exactly, with Ericson's routine, the 18 triangles of the 3 x 3 cells around that
   estimate and keep the nearest. This repairs estimates at creases (ridges, valleys, steps).

It is exact whenever the true nearest point lies within one cell of the projected estimate, which
holds for the particle layers (distance below a few spacings) on any terrain whose slope changes
over more than a cell; the error otherwise is bounded by the distance to the estimate.
"""

from __future__ import annotations

import numpy as np

from tsunamisph.geometry.terrain import cell_of, cell_triangles, surface_gradient, surface_height
from tsunamisph.gis.dem import Terrain

_CHUNK = 16384


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", a, b)


def closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Closest point of triangle ``(a, b, c)`` to ``p`` (all ``(..., 3)``, broadcast)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = p - b
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = p - c
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    with np.errstate(divide="ignore", invalid="ignore"):
        v_ab = d1 / (d1 - d3)
        w_ac = d2 / (d2 - d6)
        w_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        denom = 1.0 / (va + vb + vc)
    conds = [
        (d1 <= 0) & (d2 <= 0),
        (d3 >= 0) & (d4 <= d3),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),
        (d6 >= 0) & (d5 <= d6),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0),
    ]
    choices = [
        a,
        b,
        a + v_ab[..., None] * ab,
        c,
        a + w_ac[..., None] * ac,
        b + w_bc[..., None] * (c - b),
    ]
    interior = a + ab * (vb * denom)[..., None] + ac * (vc * denom)[..., None]
    out = interior
    for cond, choice in zip(reversed(conds), reversed(choices), strict=True):
        out = np.where(cond[..., None], choice, out)
    return out


def _project(terrain: Terrain, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Project ``p`` onto the plane of the triangle under ``q`` (xy clamped to the grid)."""
    g = terrain.grid
    lx, ly = g.length
    qx, qy = np.clip(q[:, 0], 0, lx), np.clip(q[:, 1], 0, ly)
    gx, gy = surface_gradient(terrain, qx, qy)
    zq = surface_height(terrain, qx, qy)
    n = np.column_stack([-gx, -gy, np.ones_like(gx)])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a = np.column_stack([qx, qy, zq])
    return p - _dot(p - a, n)[:, None] * n


def closest_on_terrain(terrain: Terrain, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest surface points ``(n, 3)`` and the unit normals of their triangles ``(n, 3)``."""
    q_all = np.empty_like(p)
    n_all = np.empty_like(p)
    g = terrain.grid
    offsets = np.array([(di, dj) for dj in (-1, 0, 1) for di in (-1, 0, 1)])
    for s in range(0, len(p), _CHUNK):
        pc = p[s : s + _CHUNK]
        q = pc.copy()
        for _ in range(3):
            q = _project(terrain, pc, q)
        ic, jc, _, _ = cell_of(terrain, q[:, 0], q[:, 1])
        ii = np.clip(ic[:, None] + offsets[None, :, 0], 0, g.nx - 1)
        jj = np.clip(jc[:, None] + offsets[None, :, 1], 0, g.ny - 1)
        tri = cell_triangles(terrain, ii, jj).reshape(len(pc), 18, 3, 3)
        cand = closest_on_triangles(pc[:, None, :], tri[..., 0, :], tri[..., 1, :], tri[..., 2, :])
        d2 = _dot(cand - pc[:, None, :], cand - pc[:, None, :])
        best = np.argmin(d2, axis=1)
        rows = np.arange(len(pc))
        q_all[s : s + _CHUNK] = cand[rows, best]
        t = tri[rows, best]
        nrm = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        n_all[s : s + _CHUNK] = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    return q_all, n_all


def closest_on_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Nearest points of 2D segments ``a -> b`` (``(m, 2)``) to points ``p`` (``(n, 2)``).

    Returns the nearest point ``(n, 2)``, its distance ``(n,)`` and the segment index ``(n,)``.
    Memory is bounded by working on blocks of points.
    """
    ab = b - a
    ab2 = np.maximum(_dot(ab, ab), 1e-300)
    block = max(1, 4_000_000 // max(1, len(a)))
    q = np.empty_like(p)
    dist = np.empty(len(p))
    seg = np.empty(len(p), dtype=np.int64)
    for s in range(0, len(p), block):
        pc = p[s : s + block, None, :]
        t = np.clip(_dot(pc - a[None], ab[None]) / ab2[None], 0.0, 1.0)
        cand = a[None] + t[..., None] * ab[None]
        d2 = _dot(cand - pc, cand - pc)
        k = np.argmin(d2, axis=1)
        rows = np.arange(len(k))
        q[s : s + block] = cand[rows, k]
        dist[s : s + block] = np.sqrt(d2[rows, k])
        seg[s : s + block] = k
    return q, dist, seg
