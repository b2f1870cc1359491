"""Reading what ``post`` needs from a run folder and its prepared model (docs/formats.md)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tsunamisph.errors import InputError
from tsunamisph.run.folder import read_case

#: The hazard grids the solver writes to DIR/hazard/ ((ny, nx) float64, row j from the south).
GRIDS = ("max_depth", "max_speed", "max_momentum_flux", "arrival_time")
#: model.json ``crs`` of a model in the laboratory frame (``LOCAL`` of tsunamisph/gis/crs.py).
LOCAL = "local"
#: What the products of a local model say about their coordinates (GeoTIFF tag ``frame``,
#: GeoJSON member ``frame``): they carry no CRS.
LOCAL_FRAME = "local metres (laboratory frame, no CRS)"
#: The single-step maxima beside the filtered ``max_depth`` and ``max_momentum_flux`` (read when
#: present: a run folder may hold none).
RAW_GRIDS = ("max_depth_raw", "max_momentum_flux_raw")


@dataclass
class LandGrid:
    """Cells of ``cell_size`` m; cell (0, 0) has its lower-left corner at ``origin`` (model m)."""

    origin: tuple[float, float]
    cell_size: float
    nx: int
    ny: int

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates (x, y), each (ny, nx), model coordinates (m)."""
        s = self.cell_size
        x = self.origin[0] + (np.arange(self.nx) + 0.5) * s
        y = self.origin[1] + (np.arange(self.ny) + 0.5) * s
        return np.meshgrid(x, y)


@dataclass
class RunInputs:
    run: Path
    case: dict[str, Any]
    model_dir: Path
    model: dict[str, Any]
    land: LandGrid
    ground: np.ndarray
    grids: dict[str, np.ndarray]
    threshold: float
    probes: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def crs(self) -> str:
        return self.model["crs"]

    @property
    def local(self) -> bool:
        """True for a model in the laboratory frame (``crs = "local"``): plain metres, no CRS."""
        return str(self.crs).strip().lower() == LOCAL

    @property
    def origin(self) -> tuple[float, float, float]:
        o = self.model.get("origin", [0.0, 0.0, 0.0])
        return float(o[0]), float(o[1]), float(o[2] if len(o) > 2 else 0.0)


def _npy(path: Path, shape: tuple[int, int]) -> np.ndarray:
    if not path.is_file():
        raise InputError(
            "is missing",
            file=path,
            fix="run the case with `tsunamisph run` (the solver writes DIR/hazard/ when the "
            "case has a [model] prepared with land_grid.json)",
        )
    a = np.load(path)
    if a.shape != shape:
        raise InputError(f"has shape {a.shape}, expected {shape} (the land grid)", file=path)
    return a.astype(np.float64)


def read_probes(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        return {}
    with path.open() as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}


def read_run(run: str | Path) -> RunInputs:
    """Read and check the run folder ``run`` for ``post``."""
    run = Path(run)
    case_path = run / "case.toml"
    if not case_path.is_file():
        raise InputError(
            "is not a run folder (no case.toml)",
            file=run,
            fix="give the folder written by `tsunamisph run CASE --out DIR`",
        )
    case = read_case(run)
    if "model" not in case:
        raise InputError(
            "the case has no [model]: hazard products live on a prepared model's land grid",
            file=case_path,
            field="model",
            fix="run a case with a [model] section (docs/case-reference-model.md)",
        )
    model_dir = Path(case["model"]["path"])
    mj = model_dir / "model" / "model.json"
    if not mj.is_file():
        raise InputError("cannot find the model description", file=mj, fix="check [model].path")
    model = json.loads(mj.read_text())
    lg_path = model_dir / "model" / "land_grid.json"
    if not lg_path.is_file():
        raise InputError(
            "the model has no land grid",
            file=lg_path,
            fix="prepare the model again with this version (`tsunamisph prepare`)",
        )
    lg = json.loads(lg_path.read_text())
    land = LandGrid(tuple(lg["origin"]), float(lg["cell_size"]), int(lg["nx"]), int(lg["ny"]))
    shape = (land.ny, land.nx)
    ground = _npy(model_dir / "model" / "ground.npy", shape)
    grids = {g: _npy(run / "hazard" / f"{g}.npy", shape) for g in GRIDS}
    for g in RAW_GRIDS:
        if (run / "hazard" / f"{g}.npy").is_file():
            grids[g] = _npy(run / "hazard" / f"{g}.npy", shape)
    threshold = float(case.get("hazard", {}).get("arrival_threshold", 0.1))
    return RunInputs(
        run=run,
        case=case,
        model_dir=model_dir,
        model=model,
        land=land,
        ground=ground,
        grids=grids,
        threshold=threshold,
        probes=read_probes(run / "probes.csv"),
    )
