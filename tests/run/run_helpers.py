"""Helpers of the run-stage tests: coarse copies of the shipped cases, readers of the outputs."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "cases"
DAM_BREAK = CASES / "dam_break_2d.toml"
STILL_WATER = CASES / "still_water_2d.toml"

# Coarse enough for a run of 0.1 s in about a second (200 fluid particles).
COARSE = 0.0146

SUMMARY_KEYS = {
    "dimension",
    "n_fluid",
    "n_wall",
    "steps",
    "simulated_seconds",
    "wall_clock_seconds",
    "particle_steps_per_second",
    "ppe_iterations_mean",
    "ppe_iterations_max",
    "peak_memory_bytes",
    "volume_drift",
    "status",
}
# Summary values that do not depend on the machine's speed.
DETERMINISTIC_KEYS = [
    "case",
    "status",
    "dimension",
    "spacing",
    "n_fluid",
    "n_wall",
    "n_removed",
    "steps",
    "simulated_seconds",
    "ppe_iterations_mean",
    "ppe_iterations_max",
    "volume_drift",
]
POINT_ARRAYS = {
    "velocity": (np.float64, 3),
    "pressure": (np.float64, 1),
    "density": (np.float64, 1),
    "free_surface": (np.uint8, 1),
    "kind": (np.uint8, 1),
    "body": (np.int32, 1),
    "id": (np.uint64, 1),
}


def with_sections(text: str, sections: str) -> str:
    """Insert TOML tables (e.g. "[numerics]\\n...") before the case's [tank] table, so that the
    top-level keys above stay top-level."""
    assert "\n[tank]\n" in text
    return text.replace("\n[tank]\n", f"\n{sections.strip()}\n\n[tank]\n", 1)


def write_case(folder: Path, text: str, name: str = "case.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def read_summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def read_pvd(out: Path) -> list[tuple[float, str]]:
    """(time, relative file) of every data set in particles.pvd."""
    tree = ET.parse(out / "particles.pvd")
    return [(float(d.get("timestep")), d.get("file")) for d in tree.iter("DataSet")]


def read_snapshot(path: Path):
    import meshio

    return meshio.read(path)
