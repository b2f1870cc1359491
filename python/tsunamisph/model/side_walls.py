"""Side walls of a wave tank: vertical walls on chosen sides of the region's bounding box.

The tank is the lattice extent ``[0, X] x [0, Y]`` (``X = nx dx``, ``Y = ny dx``: the whole lattice
columns of :mod:`lattice`, within a spacing of the region's bounding box). Its sides are the wall
planes ``x = 0`` (``x_min``), ``x = X`` (``x_max``), ``y = 0`` (``y_min``) and ``y = Y``
(``y_max``). A wall is ``layers`` columns of the same lattice just outside its plane
(``i = -layers .. -1`` for ``x_min``, ``i = nx .. nx + layers - 1`` for ``x_max``, likewise in y),
so its sites are distinct from every terrain, building and water site. Where an x wall meets a
chosen y wall, the ``layers x layers`` corner columns belong to the x wall: the tank is closed.

Height: in each wall column the sites run from ``f - L / cos(theta)`` up to ``side_wall_top``,
with ``L = layers dx``, ``f`` the lower of the ground on the wall plane and at the neighbouring
tank column, and ``theta`` the steepest slope around that column, the depth the terrain layers
reach there (:mod:`terrain_fill`): wall and ground layers meet with no gap at the foot of the wall.

Nearest point and normal, as for building walls (:mod:`building_fill`): the nearest point of the
tank's side at the same height, ``q = (clip(x, 0, X), clip(y, 0, Y), z)`` (the wall plane is
continued below the ground; the buried part is not a wet surface), and the outward normal
``(q - p) / |q - p|``, pointing from the wall into the tank: ``+x`` on ``x_min``, ``-x`` on
``x_max``, ``+y`` on ``y_min``, ``-y`` on ``y_max``, and horizontal towards the vertical corner
edge in the corner columns. Each side is one body (kind ``side_wall``, named ``side_wall_<side>``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from shapely.geometry import Polygon, box

from tsunamisph.errors import InputError
from tsunamisph.geometry.terrain import surface_height
from tsunamisph.gis.dem import Terrain
from tsunamisph.model.lattice import Lattice, expand_columns, lattice_shape
from tsunamisph.model.particles import Boundary
from tsunamisph.model.terrain_fill import min_cos_per_column
from tsunamisph.prepare.config import BoundaryConfig, SideFace

_X = (SideFace.x_min, SideFace.x_max)


def wall_columns(
    side: SideFace, sides: list[SideFace], nx: int, ny: int, layers: int
) -> tuple[np.ndarray, np.ndarray]:
    """Lattice column indices ``(i, j)`` of the wall on ``side`` (``sides``: all chosen)."""
    outside = {
        SideFace.x_min: np.arange(-layers, 0),
        SideFace.x_max: np.arange(nx, nx + layers),
        SideFace.y_min: np.arange(-layers, 0),
        SideFace.y_max: np.arange(ny, ny + layers),
    }[side]
    if side in _X:
        j0 = -layers if SideFace.y_min in sides else 0
        j1 = ny + layers if SideFace.y_max in sides else ny
        jj, ii = np.meshgrid(np.arange(j0, j1), outside, indexing="ij")
    else:
        jj, ii = np.meshgrid(outside, np.arange(nx), indexing="ij")
    return ii.ravel(), jj.ravel()


def _on_side(lat: Lattice, ii: np.ndarray, jj: np.ndarray):
    """Plan position of the columns' nearest points on the tank's side."""
    x, y = lat.centres(ii, jj)
    return np.clip(x, 0.0, lat.nx * lat.dx), np.clip(y, 0.0, lat.ny * lat.dx)


def fill_side_walls(
    cfg: BoundaryConfig, terrain: Terrain, lat: Lattice, first_body: int
) -> Boundary:
    """Wall particles of every chosen side; side ``n`` of ``cfg.side_walls`` is body
    ``first_body + n``."""
    dx, layers = lat.dx, cfg.layers
    thick = layers * dx
    cos = min_cos_per_column(terrain, lat)
    parts = []
    for n, side in enumerate(cfg.side_walls):
        ii, jj = wall_columns(side, cfg.side_walls, lat.nx, lat.ny, layers)
        x, y = lat.centres(ii, jj)
        qx, qy = _on_side(lat, ii, jj)
        ai, aj = np.clip(ii, 0, lat.nx - 1), np.clip(jj, 0, lat.ny - 1)  # tank column next to it
        f = np.minimum(
            surface_height(terrain, qx, qy), surface_height(terrain, *lat.centres(ai, aj))
        )
        k0 = lat.k_from(f - thick / cos[aj, ai])
        k1 = lat.k_to(np.full(len(x), float(cfg.side_wall_top)))
        col, k = expand_columns(k0, k1)
        p = np.column_stack([x[col], y[col], lat.z(k)])
        q = np.column_stack([qx[col], qy[col], p[:, 2]])
        d = q - p
        normal = d / np.linalg.norm(d, axis=1, keepdims=True)  # |d| >= dx / 2: outside the plane
        parts.append(Boundary(p, q, normal, np.full(len(p), first_body + n, np.int32)))
    return Boundary.concat(parts)


def side_wall_bodies(sides: list[SideFace], first_body: int) -> list[dict]:
    """The ``bodies`` entries of model.json for the side walls."""
    return [
        {"id": first_body + n, "name": f"side_wall_{s.value}", "kind": "side_wall", "side": s.value}
        for n, s in enumerate(sides)
    ]


def side_wall_distance(p: np.ndarray, sides: list[SideFace], lat: Lattice) -> np.ndarray:
    """Distance (m) of points inside the tank to the nearest chosen wall plane (inf: none)."""
    x_max, y_max = lat.nx * lat.dx, lat.ny * lat.dx
    d = np.full(len(p), np.inf)
    for side in sides:
        plane = {
            SideFace.x_min: p[:, 0],
            SideFace.x_max: x_max - p[:, 0],
            SideFace.y_min: p[:, 1],
            SideFace.y_max: y_max - p[:, 1],
        }[side]
        d = np.minimum(d, plane)
    return d


def check_side_walls(
    cfg: BoundaryConfig,
    region: Polygon,
    terrain: Terrain,
    spacing: float,
    file: str | Path | None = None,
) -> None:
    """Refuse side walls around a region that does not fill its box, or below the ground."""
    if not cfg.side_walls:
        return
    nx, ny = lattice_shape(terrain.grid.length, spacing)
    tank = box(0.0, 0.0, nx * spacing, ny * spacing)
    if not region.buffer(1e-9 * max(tank.bounds)).covers(tank):
        raise InputError(
            "side walls stand on the sides of the region's bounding box, but the region does not "
            "fill that box",
            file=file,
            field="boundary.side_walls",
            fix="give the region as a bbox in the model CRS (or remove boundary.side_walls)",
        )
    lat = Lattice(spacing, nx, ny, np.ones((ny, nx), bool), np.zeros((ny, nx), np.int32))
    for side in cfg.side_walls:
        ii, jj = wall_columns(side, [], nx, ny, 1)
        ground = float(surface_height(terrain, *_on_side(lat, ii, jj)).max())
        if cfg.side_wall_top <= ground:
            raise InputError(
                f"side_wall_top = {cfg.side_wall_top:g} m is not above the ground along the "
                f"{side.value} wall (up to {ground:.4g} m)",
                file=file,
                field="boundary.side_wall_top",
                fix=f"raise side_wall_top above {ground:.4g} m",
            )
