"""The particle spacing of a run, from which surface meshes and point sizes are scaled."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tsunamisph.errors import InputError
from tsunamisph.render.runfolder import RunFolder, find_key

SPACING_KEYS = ("spacing", "particle_spacing", "dx")


@dataclass(frozen=True)
class Spacing:
    """Initial particle spacing ``dx`` (m) and where it was found."""

    value: float
    source: str

    @property
    def radius(self) -> float:
        """Particle radius used for surface reconstruction: half the spacing (m)."""
        return 0.5 * self.value


def particle_spacing(
    run: RunFolder, model_dir: Path | None, points: np.ndarray, override: float | None = None
) -> Spacing:
    """The spacing from ``--spacing``, else case.toml, else model/model.json, else the particles.

    The last resort is the median nearest-neighbour distance of ``points`` (the fluid of the
    first snapshot, on its initial lattice).
    """
    if override is not None:
        if override <= 0:
            raise InputError("the spacing must be positive", field="--spacing")
        return Spacing(float(override), "--spacing")
    value = find_key(run.case, SPACING_KEYS)
    if value is not None:
        if not isinstance(value, int | float) or value <= 0:
            raise InputError(
                f"spacing {value!r} is not a positive number", file=run.case_path, field="spacing"
            )
        return Spacing(float(value), str(run.case_path))
    if model_dir is not None:
        model_json = model_dir / "model" / "model.json"
        if model_json.is_file():
            spacing = json.loads(model_json.read_text(encoding="utf-8")).get("spacing")
            if isinstance(spacing, int | float) and spacing > 0:
                return Spacing(float(spacing), str(model_json))
    return Spacing(estimate_spacing(points), "nearest-neighbour distance of the first snapshot")


def estimate_spacing(points: np.ndarray) -> float:
    """Median distance from each particle to its nearest neighbour (m)."""
    from scipy.spatial import cKDTree

    if len(points) < 2:
        raise InputError(
            "cannot estimate the particle spacing from fewer than two particles",
            field="spacing",
            fix="pass --spacing DX",
        )
    sample = points if len(points) <= 200_000 else points[:: len(points) // 200_000]
    distance, _ = cKDTree(points).query(sample, k=2)
    return float(np.median(distance[:, 1]))
