"""Builders for the post-stage tests: a tiny hand-made prepared model (a flat channel floor with
a plateau at its far end, a dam-break water block at its start) and per-cell depths recomputed
from VTU snapshots with the solver's definition (crates/tsph-run/src/hazard.rs)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

DX = 0.25
LENGTH, WIDTH = 10.0, 1.0  # m, channel along +x
PLATEAU_X, PLATEAU_TOP = 7.0, 1.5  # m: the ground rises to PLATEAU_TOP for x >= PLATEAU_X
WATER_X, WATER_DEPTH = 2.0, 1.0  # m: water block 0 <= x < WATER_X, WATER_DEPTH deep
LAYERS = 3


def _centres(n: int) -> np.ndarray:
    return (np.arange(n) + 0.5) * DX


def write_channel_model(folder: Path) -> Path:
    """A prepare-style model folder (docs/formats.md) with land_grid.json and ground.npy."""
    xs, ys = _centres(round(LENGTH / DX)), _centres(round(WIDTH / DX))
    pos, sp, nrm = [], [], []
    for x in xs:
        high = x >= PLATEAU_X
        top = PLATEAU_TOP if high else 0.0
        for y in ys:
            k = np.arange(-LAYERS, round(top / DX))
            for z in (k + 0.5) * DX:
                d_top = top - z
                d_west = x - PLATEAU_X if high else np.inf
                if min(d_top, d_west) > LAYERS * DX:
                    continue
                pos.append((x, y, z))
                if d_west < d_top:
                    sp.append((PLATEAU_X, y, z))
                    nrm.append((-1.0, 0.0, 0.0))
                else:
                    sp.append((x, y, top))
                    nrm.append((0.0, 0.0, 1.0))
    pos, sp, nrm = (np.array(a, dtype="<f8") for a in (pos, sp, nrm))
    water = [
        (x, y, z) for x in xs[xs < WATER_X] for y in ys for z in _centres(round(WATER_DEPTH / DX))
    ]
    water = np.array(water, dtype="<f8")
    m = folder / "model"
    (m / "boundary").mkdir(parents=True)
    (m / "fluid").mkdir()
    np.save(m / "boundary" / "position.npy", pos)
    np.save(m / "boundary" / "surface_point.npy", sp)
    np.save(m / "boundary" / "normal.npy", nrm)
    np.save(m / "boundary" / "body.npy", np.zeros(len(pos), "<i4"))
    np.save(m / "fluid" / "position.npy", water)
    np.save(m / "fluid" / "velocity.npy", np.zeros_like(water))
    info = {
        "format": "tsunamisph-model",
        "version": 1,
        "crs": "EPSG:32756",
        "origin": [380000.0, 6350000.0, 0.0],
        "spacing": DX,
        "dimension": 3,
        "layers": LAYERS,
        "bounds": [pos.min(axis=0).tolist(), pos.max(axis=0).tolist()],
        "bodies": [{"id": 0, "name": "terrain", "kind": "terrain"}],
        "n_boundary": len(pos),
        "n_fluid": len(water),
    }
    (m / "model.json").write_text(json.dumps(info))
    nx, ny = len(xs), len(ys)
    grid = {"origin": [0.0, 0.0], "cell_size": DX, "nx": nx, "ny": ny}
    (m / "land_grid.json").write_text(json.dumps(grid))
    ground = np.where(xs >= PLATEAU_X, PLATEAU_TOP, 0.0)[None, :].repeat(ny, axis=0)
    np.save(m / "ground.npy", ground.astype("<f8"))
    (m / "buildings.geojson").write_text('{"type": "FeatureCollection", "features": []}')
    return folder


def channel_case(path: Path, model: Path, sites: list[tuple[str, list]], end_time=1.6) -> Path:
    lines = [
        'name = "channel"',
        "dimension = 3",
        f"spacing = {DX}",
        f"end_time = {end_time}",
        "output_interval = 0.4",
        "",
        "[model]",
        f'path = "{model}"',
        "",
        "[tank]",
        f"min = [0.0, 0.0, 0.0]\nmax = [{LENGTH}, {WIDTH}, 3.0]",
        'walls = ["x_min", "x_max", "y_min", "y_max"]',
        "",
        "[run]",
        "checkpoint_every_steps = 0",
        "",
        "[[probe]]",
        'type = "velocity"',
        'name = "g1"',
        "position = [3.0, 0.5, 0.2]",
        "",
        "[[probe]]",
        'type = "level"',
        'name = "g1_level"',
        "position = [3.0, 0.5, 0.0]",
        "top = 2.0",
    ]
    for name, poly in sites:
        lines += ["", "[[evacuation_site]]", f'name = "{name}"', f"polygon = {poly}"]
    path.write_text("\n".join(lines) + "\n")
    return path


#: crates/tsph-run/src/hazard.rs COLUMN_GAP_DX: the widest gap (in dx) within a standing column.
COLUMN_GAP_DX = 4.0


def snapshot_depths(vtu: Path, ground: np.ndarray, origin, cell: float, dx: float) -> np.ndarray:
    """Per-cell depth of one snapshot, the solver's definition (crates/tsph-run/src/hazard.rs):
    a fluid particle covers the cells whose centre lies in its dx x dx column; the standing
    column of a cell is its particles sorted by z from the lowest upwards while each is at most
    COLUMN_GAP_DX dx above the one below or above the ground if that is higher; depth = z of the
    column's top + dx/2 - ground where that is positive, else 0."""
    import pyvista as pv

    g = pv.read(vtu)
    pts = np.asarray(g.points)[np.asarray(g.point_data["kind"]) == 0]
    ny, nx = ground.shape
    e = 1e-9

    def rng(v, o, n):
        a = np.clip(np.ceil((v - dx / 2 - o) / cell - 0.5 - e), 0, n).astype(int)
        b = np.clip(np.ceil((v + dx / 2 - o) / cell - 0.5 - e), 0, n).astype(int)
        return a, b

    ax, bx = rng(pts[:, 0], origin[0], nx)
    ay, by = rng(pts[:, 1], origin[1], ny)
    zs: dict[tuple[int, int], list[float]] = {}
    for p in range(len(pts)):
        for j in range(ay[p], by[p]):
            for i in range(ax[p], bx[p]):
                zs.setdefault((j, i), []).append(float(pts[p, 2]))
    depth = np.zeros((ny, nx))
    gap = COLUMN_GAP_DX * dx
    for (j, i), z in zs.items():
        g, top = ground[j, i], None
        for zk in sorted(z):
            if zk > (g if top is None else max(top, g)) + gap:
                break
            top = zk
        if top is not None and top + dx / 2 > g:
            depth[j, i] = top + dx / 2 - g
    return np.where(np.isnan(ground), np.nan, depth)
