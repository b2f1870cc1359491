"""Initial water particles on the same lattice as the walls.

For each water body, the lattice columns inside its outline (and the region) are filled from the
ground up to the water surface: a site stands for the cube ``[z - dx/2, z + dx/2]`` and is kept
when that cube lies below the surface (``z + dx/2 <= surface``). The surface is
``surface_elevation``, or the ground plus ``depth`` for a block of uniform thickness.

The ground cuts the columns: a site whose centre lies above the ground at its column centre is
water, one at or below it is a terrain wall site (:mod:`terrain_fill`), so in every column the
water's lowest particle is one spacing above the top wall particle, whatever the ground's offset
to the lattice, and the column holds the water between the ground and the surface to within half
a spacing (the cut of a case file's ``[[bed]]``, docs/boundaries.md). A clearance from the ground
left the sites within it empty: with half a spacing, a gap of two spacings wherever the ground
lies less than half a spacing below a site, into which the water fell at t = 0 (the Monai
model at 0.05 m held 5,507 sites of still water where its bathymetry holds 8,553 spacings^3;
with the cut 8,216).

Clearance: a site is dropped when it is closer than ``clearance * dx`` to any building prism or
to the plane of a side wall (:mod:`side_walls`); with the default 0.5 on lattice-aligned faces the
water and the wall particles are one spacing apart across the face.

Velocity: the stated vector, or the long-wave celerity ``c = sqrt(g h)`` along
``long_wave_direction`` (shallow-water theory; the reference system's tsunami block, h = 4 m gives
6.3 m/s), with ``h = depth`` or the mean water height of the block. Where bodies overlap, the
first one in the configuration keeps the site.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from tsunamisph.geometry.terrain import surface_height
from tsunamisph.gis.dem import Terrain
from tsunamisph.gis.footprints import Building
from tsunamisph.model.lattice import Lattice, expand_columns
from tsunamisph.model.particles import Fluid
from tsunamisph.model.side_walls import side_wall_distance
from tsunamisph.prepare.config import SideFace, WaterBodyConfig, WaterConfig, WaterKind


def _building_clear(p: np.ndarray, buildings: list[Building], gap: float) -> np.ndarray:
    """True where a site is at least ``gap`` away from every building prism."""
    ok = np.ones(len(p), bool)
    if gap <= 0 or not buildings or not len(p):
        return ok
    pts = shapely.points(p[:, 0], p[:, 1])
    tree = shapely.STRtree(pts)
    for b in buildings:
        idx = tree.query(b.footprint, predicate="dwithin", distance=gap)
        if idx.size == 0:
            continue
        d2 = shapely.distance(b.footprint, pts[idx])
        above = np.maximum(p[idx, 2] - b.top, 0.0)
        below = np.maximum(b.base - p[idx, 2], 0.0)
        d = np.sqrt(d2**2 + above**2 + below**2)
        ok[idx[d < gap]] = False
    return ok


def long_wave_velocity(body: WaterBodyConfig, h_mean: float, g: float) -> np.ndarray:
    h = body.depth if body.depth is not None else h_mean
    c = math.sqrt(g * max(h, 0.0))
    d = np.asarray(body.long_wave_direction, float)
    d /= np.linalg.norm(d)
    return np.array([c * d[0], c * d[1], 0.0])


def fill_body(
    body: WaterBodyConfig,
    index: int,
    outline,
    terrain: Terrain,
    lat: Lattice,
    buildings: list[Building],
    cfg: WaterConfig,
    side_walls: list[SideFace],
) -> tuple[Fluid, dict]:
    """Water particles of one body, and a report entry (counts, velocity, heights)."""
    dx = lat.dx
    gap = cfg.clearance * dx
    ii, jj = lat.columns_in(outline)
    x, y = lat.centres(ii, jj)
    f = surface_height(terrain, x, y)
    if body.kind == WaterKind.block and body.depth is not None:
        surface = f + body.depth
    else:
        surface = np.full(len(x), float(body.surface_elevation))
    wet = surface > f
    h_mean = float(np.mean((surface - f)[wet])) if wet.any() else 0.0
    k0 = lat.k_from(f)
    k1 = lat.k_to(surface - dx / 2)
    col, k = expand_columns(k0, k1)
    p = np.column_stack([x[col], y[col], lat.z(k)])
    ok = p[:, 2] > f[col]  # the cut: at or below the ground is the terrain's
    ok &= _building_clear(p, buildings, gap)
    ok &= side_wall_distance(p, side_walls, lat) >= gap - 1e-9 * dx  # 0.5 dx is exactly gap
    owner = lat.owner[jj[col], ii[col]]
    tops = np.array([-np.inf] + [b.top for b in sorted(buildings, key=lambda b: b.body)])
    ok &= ~((owner > 0) & (p[:, 2] <= tops[owner]))
    p = p[ok]
    if body.kind == WaterKind.block and body.long_wave_direction is not None:
        v = long_wave_velocity(body, h_mean, cfg.gravity)
    else:
        v = np.asarray(body.velocity, float)
    vel = np.tile(v, (len(p), 1))
    info = {
        "name": body.name,
        "kind": body.kind.value,
        "particles": int(len(p)),
        "velocity": [float(c) for c in v],
        "mean_height": h_mean,
    }
    return Fluid(p, vel, np.full(len(p), index, np.int32)), info


def fill_water(
    bodies: list[tuple[WaterBodyConfig, object]],
    terrain: Terrain,
    lat: Lattice,
    buildings: list[Building],
    cfg: WaterConfig,
    side_walls: list[SideFace] | None = None,
) -> tuple[Fluid, list[dict]]:
    """All water bodies; a lattice site taken by an earlier body is not filled again."""
    parts, infos, taken = [], [], np.empty(0, np.int64)
    for index, (body, outline) in enumerate(bodies):
        fl, info = fill_body(body, index, outline, terrain, lat, buildings, cfg, side_walls or [])
        key = np.round(fl.position / lat.dx - 0.5).astype(np.int64)
        lin = (key[:, 2] * (lat.ny + 1) + key[:, 1]) * (lat.nx + 1) + key[:, 0]
        fresh = ~np.isin(lin, taken)
        taken = np.concatenate([taken, lin[fresh]])
        fl = Fluid(fl.position[fresh], fl.velocity[fresh], fl.source[fresh])
        info["particles"] = int(len(fl))
        parts.append(fl)
        infos.append(info)
    return Fluid.concat(parts), infos
