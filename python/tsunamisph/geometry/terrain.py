"""The terrain surface: two triangles per analysis-grid cell, normals up.

Cell ``(i, j)`` with corners ``00 = (i, j)``, ``10 = (i+1, j)``, ``11 = (i+1, j+1)`` and
``01 = (i, j+1)`` is split along its ``00-11`` diagonal into the triangles ``(00, 10, 11)`` and
``(00, 11, 01)``, both counter-clockwise seen from above, so their normals point up.
:func:`surface_height` evaluates exactly this piecewise-linear surface, so the STL, the particles
and the building bases all see the same ground.
"""

from __future__ import annotations

import numpy as np

from tsunamisph.gis.dem import Terrain


def terrain_mesh(terrain: Terrain) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(V, 3)`` (model coordinates) and triangles ``(2 nx ny, 3)`` of the terrain."""
    g = terrain.grid
    xs = g.res * np.arange(g.nx + 1)
    ys = g.res * np.arange(g.ny + 1)
    gx, gy = np.meshgrid(xs, ys)
    verts = np.column_stack([gx.ravel(), gy.ravel(), terrain.z.ravel()])
    j, i = np.meshgrid(np.arange(g.ny), np.arange(g.nx), indexing="ij")
    v00 = (j * (g.nx + 1) + i).ravel()
    v10, v01 = v00 + 1, v00 + g.nx + 1
    v11 = v01 + 1
    tris = np.empty((2 * v00.size, 3), dtype=np.int64)
    tris[0::2] = np.column_stack([v00, v10, v11])
    tris[1::2] = np.column_stack([v00, v11, v01])
    return verts, tris


def cell_of(terrain: Terrain, x: np.ndarray, y: np.ndarray):
    """Cell indices ``(i, j)`` (clamped to the grid) and local coordinates ``u, v`` in [0, 1]."""
    g = terrain.grid
    fx, fy = np.asarray(x) / g.res, np.asarray(y) / g.res
    i = np.clip(np.floor(fx).astype(np.int64), 0, g.nx - 1)
    j = np.clip(np.floor(fy).astype(np.int64), 0, g.ny - 1)
    return i, j, fx - i, fy - j


def surface_height(terrain: Terrain, x, y) -> np.ndarray:
    """Ground elevation of the triangulated terrain at model points ``(x, y)`` (m)."""
    i, j, u, v = cell_of(terrain, x, y)
    z = terrain.z
    h00, h10 = z[j, i], z[j, i + 1]
    h01, h11 = z[j + 1, i], z[j + 1, i + 1]
    lower = u >= v  # triangle (00, 10, 11)
    return np.where(
        lower,
        h00 + u * (h10 - h00) + v * (h11 - h10),
        h00 + v * (h01 - h00) + u * (h11 - h01),
    )


def surface_gradient(terrain: Terrain, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Slope ``(dz/dx, dz/dy)`` of the triangle under each point."""
    g = terrain.grid
    i, j, u, v = cell_of(terrain, x, y)
    z = terrain.z
    h00, h10 = z[j, i], z[j, i + 1]
    h01, h11 = z[j + 1, i], z[j + 1, i + 1]
    lower = u >= v
    gx = np.where(lower, h10 - h00, h11 - h01) / g.res
    gy = np.where(lower, h11 - h10, h01 - h00) / g.res
    return gx, gy


def cell_triangles(terrain: Terrain, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Corner coordinates ``(n, 2, 3, 3)`` of the two triangles of cells ``(i, j)``."""
    g = terrain.grid
    z = terrain.z
    x0, y0 = i * g.res, j * g.res
    x1, y1 = x0 + g.res, y0 + g.res
    p00 = np.stack([x0, y0, z[j, i]], -1)
    p10 = np.stack([x1, y0, z[j, i + 1]], -1)
    p11 = np.stack([x1, y1, z[j + 1, i + 1]], -1)
    p01 = np.stack([x0, y1, z[j + 1, i]], -1)
    return np.stack([np.stack([p00, p10, p11], -2), np.stack([p00, p11, p01], -2)], -3)
