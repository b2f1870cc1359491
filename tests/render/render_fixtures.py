"""Builders of tiny synthetic run folders and prepared models, exactly as docs/formats.md says.

The solver does not have to exist: a "town" (terrain slope, two box buildings, a water block
that moves landward over three snapshots) and a "tank" (a box of wall particles with a water
block, no STL) are built here with pyvista and written as VTU + PVD + STL.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyvista as pv

RHO, G = 1000.0, 9.81
TOWN_ORIGIN = (500000.0, 3700000.0, 0.0)
TOWN_SPACING = 1.0
TANK_SPACING = 0.05


def terrain_height(x: np.ndarray) -> np.ndarray:
    """The town's ground: flat sea floor up to x = 20 m, then a 5 % slope up to x = 60 m."""
    return np.maximum(0.0, (np.asarray(x) - 20.0) * 0.05)


def write_snapshot(
    path: Path,
    time: float,
    step: int,
    points: np.ndarray,
    kind: np.ndarray,
    pressure: np.ndarray,
    body: np.ndarray,
) -> None:
    n = len(points)
    cells = np.column_stack([np.ones(n, dtype=np.int64), np.arange(n)]).ravel()
    grid = pv.UnstructuredGrid(cells, np.full(n, pv.CellType.VERTEX, dtype=np.uint8), points)
    velocity = np.zeros((n, 3))
    velocity[kind == 0, 0] = 2.0
    grid.point_data["velocity"] = velocity
    grid.point_data["pressure"] = pressure.astype(np.float64)
    grid.point_data["density"] = np.full(n, RHO)
    free = np.zeros(n, dtype=np.uint8)
    grid.point_data["free_surface"] = free
    grid.point_data["kind"] = kind.astype(np.uint8)
    grid.point_data["body"] = body.astype(np.int32)
    grid.point_data["id"] = np.arange(n, dtype=np.uint64)
    grid.field_data["TIME"] = np.array([time], dtype=np.float64)
    grid.field_data["STEP"] = np.array([step], dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    grid.save(path, binary=True)


def write_pvd(root: Path, entries: list[tuple[float, str]]) -> None:
    rows = "\n".join(
        f'    <DataSet timestep="{t:.6g}" group="" part="0" file="{name}"/>' for t, name in entries
    )
    (root / "particles.pvd").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        f"{rows}\n  </Collection>\n</VTKFile>\n"
    )


def lattice(low, high, dx) -> np.ndarray:
    axes = [np.arange(lo + dx / 2, hi, dx) for lo, hi in zip(low, high, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def build_town_model(root: Path) -> Path:
    """A prepared model folder: terrain.stl, buildings.stl, model.json, buildings.geojson."""
    geometry = root / "geometry"
    geometry.mkdir(parents=True)
    xs, ys = np.arange(0.0, 60.01, 2.0), np.arange(0.0, 30.01, 2.0)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    terrain = (
        pv.StructuredGrid(gx, gy, terrain_height(gx))
        .extract_surface(algorithm="dataset_surface")
        .triangulate()
    )
    terrain.save(geometry / "terrain.stl", binary=True)
    boxes = [(35.0, 43.0, 5.0, 13.0, 9.0), (45.0, 51.0, 16.0, 26.0, 6.0)]
    meshes = []
    for x0, x1, y0, y1, h in boxes:
        base = float(terrain_height(x0))
        meshes.append(pv.Box((x0, x1, y0, y1, base, base + h)).triangulate())
    buildings = (
        meshes[0].merge(meshes[1]).extract_surface(algorithm="dataset_surface").triangulate()
    )
    buildings.save(geometry / "buildings.stl", binary=True)
    (root / "model").mkdir()
    (root / "model" / "model.json").write_text(
        json.dumps(
            {
                "format": "tsunamisph-model",
                "version": 1,
                "crs": "EPSG:6677",
                "origin": list(TOWN_ORIGIN),
                "spacing": TOWN_SPACING,
                "dimension": 3,
                "bounds": [[0, 0, 0], [60, 30, 12]],
                "n_boundary": 0,
                "n_fluid": 0,
                "bodies": [{"id": 0, "name": "terrain", "kind": "terrain"}],
            }
        )
    )
    return root


def build_town_run(root: Path, model_dir: Path | None, n_snapshots: int = 3) -> Path:
    """A run folder whose water block (15 x 30 x 4 m, 1 m spacing) moves 4 m landward a second."""
    root.mkdir(parents=True)
    fluid0 = lattice((0.0, 0.0, 0.0), (15.0, 30.0, 4.0), TOWN_SPACING)
    walls = lattice((0.0, 0.0, -1.0), (60.0, 30.0, 0.0), TOWN_SPACING)
    walls[:, 2] += terrain_height(walls[:, 0])
    entries = []
    for k in range(n_snapshots):
        fluid = fluid0.copy()
        fluid[:, 0] += 4.0 * k
        fluid[:, 2] += terrain_height(fluid[:, 0])
        top = fluid[:, 2].max() + TOWN_SPACING / 2
        points = np.concatenate([fluid, walls])
        kind = np.concatenate([np.zeros(len(fluid)), np.ones(len(walls))]).astype(np.uint8)
        pressure = np.concatenate([RHO * G * (top - fluid[:, 2]), np.zeros(len(walls))])
        body = np.concatenate([-np.ones(len(fluid)), np.zeros(len(walls))]).astype(np.int32)
        name = f"snapshots/snap_{k:06d}.vtu"
        write_snapshot(root / name, float(k), 100 * k, points, kind, pressure, body)
        entries.append((float(k), name))
    write_pvd(root, entries)
    case = f"[particles]\nspacing = {TOWN_SPACING}\n"
    if model_dir is not None:
        case = f'model = "{model_dir}"\n' + case
    (root / "case.toml").write_text(case)
    return root


def build_tank_run(root: Path) -> Path:
    """A box tank (2 x 1 x 0.6 m) of wall particles, water 0.5 x 1 x 0.4 m, no STL, no case."""
    root.mkdir(parents=True)
    dx = TANK_SPACING
    fluid = lattice((0.0, 0.0, 0.0), (0.5, 1.0, 0.4), dx)
    floor = lattice((-dx, -dx, -dx), (2.0 + dx, 1.0 + dx, 0.0), dx)
    side_x = lattice((-dx, -dx, 0.0), (0.0, 1.0 + dx, 0.6), dx)
    side_y = lattice((0.0, -dx, 0.0), (2.0, 0.0, 0.6), dx)
    walls = np.concatenate(
        [floor, side_x, side_x + [2.0 + dx, 0, 0], side_y, side_y + [0, 1.0 + dx, 0]]
    )
    points = np.concatenate([fluid, walls])
    kind = np.concatenate([np.zeros(len(fluid)), np.ones(len(walls))]).astype(np.uint8)
    pressure = np.concatenate([RHO * G * (0.4 - fluid[:, 2]), np.zeros(len(walls))])
    body = np.concatenate([-np.ones(len(fluid)), np.zeros(len(walls))]).astype(np.int32)
    write_snapshot(root / "snapshots/snap_000000.vtu", 0.0, 0, points, kind, pressure, body)
    write_pvd(root, [(0.0, "snapshots/snap_000000.vtu")])
    return root


def write_depth_geotiff(path: Path, *, absolute: bool = True) -> Path:
    """A synthetic max-depth map on a 1 m grid: 3 m deep at x <= 15 m, dry beyond x = 45 m.

    ``absolute``: georeferenced in the model CRS (origin added), else in model coordinates.
    """
    import rasterio
    from affine import Affine

    x = np.arange(0.5, 60.0, 1.0)
    depth = np.clip(3.0 - 0.1 * (x - 15.0), 0.0, 3.0)
    band = np.tile(depth, (30, 1)).astype(np.float32)
    band[:, x > 45.0] = -9999.0
    west, north = (TOWN_ORIGIN[0], TOWN_ORIGIN[1] + 30.0) if absolute else (0.0, 30.0)
    path.parent.mkdir(parents=True, exist_ok=True)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=30,
        width=60,
        count=1,
        dtype="float32",
        crs="EPSG:6677",
        transform=Affine(1.0, 0.0, west, 0.0, -1.0, north),
        nodata=-9999.0,
    ) as dst:
        dst.write(band, 1)
    return path


def build_dam_break_2d(root: Path) -> Path:
    """A 2D case (x-z plane, y = 0): a 0.4 x 0.3 m water column in a 1.6 m wide basin."""
    root.mkdir(parents=True)
    dx = 0.02
    xs, zs = np.arange(dx / 2, 0.4, dx), np.arange(dx / 2, 0.3, dx)
    fluid = np.array([[x, 0.0, z] for x in xs for z in zs])
    floor = np.array([[x, 0.0, -dx / 2] for x in np.arange(-dx / 2, 1.6 + dx, dx)])
    points = np.concatenate([fluid, floor])
    kind = np.concatenate([np.zeros(len(fluid)), np.ones(len(floor))]).astype(np.uint8)
    pressure = np.concatenate([RHO * G * (0.3 - fluid[:, 2]), np.zeros(len(floor))])
    body = np.concatenate([-np.ones(len(fluid)), np.zeros(len(floor))]).astype(np.int32)
    write_snapshot(root / "snapshots/snap_000000.vtu", 0.0, 0, points, kind, pressure, body)
    write_pvd(root, [(0.0, "snapshots/snap_000000.vtu")])
    (root / "case.toml").write_text(f'name = "dam"\ndimension = 2\nspacing = {dx}\n')
    return root
