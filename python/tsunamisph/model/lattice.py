"""The particle lattice shared by every body: one cubic lattice, so no two particles coincide.

Particles sit at cell centres ``((i + 1/2) dx, (j + 1/2) dx, (k + 1/2) dx)`` in model coordinates;
a particle stands for the cube ``[i dx, (i + 1) dx] x ...``. Columns ``(i, j)`` are kept when their
centre lies inside the region polygon. Each column records which building footprint contains it
(``owner``, 0 = none; with overlapping footprints kept, the lower body id owns the column), so a
lattice site belongs to at most one body by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from tsunamisph.gis.footprints import Building


@dataclass
class Lattice:
    dx: float
    nx: int
    ny: int
    inside: np.ndarray  # (ny, nx) bool: column centre inside the region
    owner: np.ndarray  # (ny, nx) int32: building body id whose footprint holds the column

    def centres(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (i + 0.5) * self.dx, (j + 0.5) * self.dx

    def k_from(self, z: np.ndarray) -> np.ndarray:
        """Lowest layer index whose centre is at or above ``z``."""
        return np.ceil(z / self.dx - 0.5 - 1e-9).astype(np.int64)

    def k_to(self, z: np.ndarray) -> np.ndarray:
        """Highest layer index whose centre is at or below ``z``."""
        return np.floor(z / self.dx - 0.5 + 1e-9).astype(np.int64)

    def z(self, k: np.ndarray) -> np.ndarray:
        return (k + 0.5) * self.dx

    def columns_in(self, poly, mask=None) -> tuple[np.ndarray, np.ndarray]:
        """Column indices ``(i, j)`` whose centre lies in ``poly`` (and in the region)."""
        minx, miny, maxx, maxy = poly.bounds
        i0 = max(0, int(math.floor(minx / self.dx - 0.5)))
        i1 = min(self.nx - 1, int(math.ceil(maxx / self.dx - 0.5)))
        j0 = max(0, int(math.floor(miny / self.dx - 0.5)))
        j1 = min(self.ny - 1, int(math.ceil(maxy / self.dx - 0.5)))
        if i1 < i0 or j1 < j0:
            return np.empty(0, np.int64), np.empty(0, np.int64)
        jj, ii = np.meshgrid(np.arange(j0, j1 + 1), np.arange(i0, i1 + 1), indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        x, y = self.centres(ii, jj)
        ok = shapely.contains_xy(poly, x, y) & self.inside[jj, ii]
        if mask is not None:
            ok &= mask[jj, ii]
        return ii[ok], jj[ok]


def expand_columns(k0: np.ndarray, k1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For columns with layer ranges ``[k0, k1]``: (column index, layer index) of every site."""
    counts = np.maximum(k1 - k0 + 1, 0)
    col = np.repeat(np.arange(len(k0)), counts)
    starts = np.cumsum(counts) - counts
    k = np.arange(counts.sum()) - np.repeat(starts, counts) + np.repeat(k0, counts)
    return col, k


def lattice_shape(length: tuple[float, float], dx: float) -> tuple[int, int]:
    """Columns ``(nx, ny)`` of the lattice over a grid of ``length`` (m): whole cells of ``dx``."""
    return int(math.floor(length[0] / dx + 1e-9)), int(math.floor(length[1] / dx + 1e-9))


def make_lattice(
    region: Polygon, length: tuple[float, float], dx: float, buildings: list[Building]
) -> Lattice:
    """The lattice over the grid extent, its region mask and the column owners."""
    nx, ny = lattice_shape(length, dx)
    jj, ii = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x, y = (ii + 0.5) * dx, (jj + 0.5) * dx
    inside = shapely.contains_xy(region, x, y)
    lat = Lattice(dx, nx, ny, inside, np.zeros((ny, nx), np.int32))
    for b in sorted(buildings, key=lambda b: -b.body):  # lower ids written last: they win
        i, j = lat.columns_in(b.footprint)
        lat.owner[j, i] = b.body
    return lat
