"""The static scene every picture shares: terrain and buildings from the prepared model, or the
wall particles of the run when it has no STL (box-tank cases)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv

from tsunamisph.errors import InputError
from tsunamisph.render.runfolder import RunFolder, Snapshot, find_key

MODEL_KEYS = ("model", "model_dir", "prepare_dir", "prepared")


@dataclass(frozen=True)
class ModelFiles:
    """The files render uses from a ``prepare`` output folder (docs/formats.md)."""

    root: Path
    terrain: Path | None
    buildings: Path | None
    origin: tuple[float, float, float]

    @property
    def model_json(self) -> Path:
        return self.root / "model" / "model.json"


def resolve_model_dir(run: RunFolder, cli_model: Path | None) -> Path | None:
    """``--model``, else the prepared folder named in case.toml (relative to the run), else None."""
    if cli_model is not None:
        if not Path(cli_model).is_dir():
            raise InputError(
                "the prepared model folder does not exist",
                file=cli_model,
                field="--model",
                fix="pass the folder written by `tsunamisph prepare`",
            )
        return Path(cli_model)
    table = run.case.get("model")
    # docs/case-reference-model.md: `[model] path = "..."`, relative to the case file.
    value = table.get("path") if isinstance(table, dict) else find_key(run.case, MODEL_KEYS)
    if not isinstance(value, str):
        return None
    path = Path(value)
    for candidate in (path, run.root / path, run.case_path.parent / path):
        if candidate.is_dir():
            return candidate
    raise InputError(
        f"case.toml names the model folder {value!r}, which does not exist",
        file=run.case_path,
        field="model",
        fix="pass the prepared model folder with --model PREPARE_DIR",
    )


def find_model_files(model_dir: Path) -> ModelFiles:
    """Check the prepared folder holds at least one of the terrain and building STL."""
    terrain = model_dir / "geometry" / "terrain.stl"
    buildings = model_dir / "geometry" / "buildings.stl"
    if not terrain.is_file() and not buildings.is_file():
        raise InputError(
            "the prepared model folder has neither geometry/terrain.stl nor geometry/buildings.stl",
            file=model_dir,
            field="--model",
            fix="pass the folder written by `tsunamisph prepare`, or leave --model out to draw "
            "the wall particles",
        )
    origin = (0.0, 0.0, 0.0)
    model_json = model_dir / "model" / "model.json"
    if model_json.is_file():
        try:
            raw = json.loads(model_json.read_text(encoding="utf-8")).get("origin", origin)
            origin = (float(raw[0]), float(raw[1]), float(raw[2]))
        except (ValueError, TypeError, IndexError) as exc:
            raise InputError(
                f"cannot read the origin ({exc})", file=model_json, field="origin"
            ) from exc
    return ModelFiles(
        root=model_dir,
        terrain=terrain if terrain.is_file() else None,
        buildings=buildings if buildings.is_file() else None,
        origin=origin,
    )


@dataclass(frozen=True)
class StaticScene:
    """Terrain, buildings (model coordinates) and the first snapshot's wall and fluid points."""

    terrain: pv.PolyData | None
    buildings: pv.PolyData | None
    wall_points: np.ndarray
    fluid_points: np.ndarray
    spacing: float
    model: ModelFiles | None

    @property
    def has_geometry(self) -> bool:
        """True when STL geometry is drawn, False when the wall particles stand in for it."""
        return self.terrain is not None or self.buildings is not None

    @property
    def bounds(self) -> np.ndarray:
        """``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` of all static geometry and the fluid."""
        parts = [self.fluid_points, self.wall_points]
        for mesh in (self.terrain, self.buildings):
            if mesh is not None:
                parts.append(np.asarray(mesh.points))
        points = np.concatenate([p for p in parts if len(p)])
        return np.stack([points.min(axis=0), points.max(axis=0)])

    @property
    def fluid_centre(self) -> np.ndarray:
        """Centroid of the fluid at the first snapshot (the scene centre when there is none)."""
        if len(self.fluid_points):
            return self.fluid_points.mean(axis=0)
        return self.bounds.mean(axis=0)

    def ground_height(self, x: float, y: float) -> tuple[float, bool]:
        """Height of the ground at (x, y) and whether a building stands there.

        Casts a vertical ray on the terrain and building meshes; without STL the ground is the
        highest wall particle within two spacings (the tank floor).
        """
        low, high = self.bounds
        top, bottom = high[2] + 10.0, low[2] - 10.0
        hits: list[tuple[float, bool]] = []
        for mesh, is_building in ((self.terrain, False), (self.buildings, True)):
            if mesh is None:
                continue
            points, _ = mesh.ray_trace((x, y, top), (x, y, bottom), first_point=True)
            if len(points):
                hits.append((float(np.asarray(points).reshape(-1)[2]), is_building))
        if hits:
            return max(hits)
        if len(self.wall_points):
            near = np.hypot(self.wall_points[:, 0] - x, self.wall_points[:, 1] - y)
            close = self.wall_points[near <= 2.0 * self.spacing]
            if len(close):
                return float(close[:, 2].max()), False
        return float(low[2]), False


def load_static_scene(model: ModelFiles | None, first: Snapshot, spacing: float) -> StaticScene:
    """Read the STL of ``model`` (when given) and keep the first snapshot's wall/fluid points."""
    terrain = buildings = None
    if model is not None:
        terrain = _read_stl(model.terrain) if model.terrain else None
        buildings = _read_stl(model.buildings) if model.buildings else None
    return StaticScene(
        terrain=terrain,
        buildings=buildings,
        wall_points=first.points[first.wall],
        fluid_points=first.points[first.fluid],
        spacing=spacing,
        model=model,
    )


def _read_stl(path: Path) -> pv.PolyData:
    try:
        mesh = pv.read(path)
    except Exception as exc:  # VTK raises many types for a broken file
        raise InputError(f"cannot read the STL ({exc})", file=path) from exc
    if mesh.n_cells == 0:
        raise InputError("the STL holds no triangle", file=path)
    return mesh.clean()
