"""The run's facts (summary.json, case.toml, the model, the hazard grids) as label/value rows,
and the warnings a reader has to see: how the run ended, the prepare and render notes."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tsunamisph.report.runfolder import RunFolder

#: `[hazard] arrival_threshold` default (docs/post.md).
ARRIVAL_THRESHOLD = 0.1


@dataclass(frozen=True)
class Fact:
    label: str
    value: str


def duration(seconds: float) -> str:
    """``12.3 s``, ``4 min 05 s``, ``2 h 03 min``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def size(n_bytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n_bytes < 1024 or unit == "GiB":
            return f"{n_bytes:.0f} {unit}" if unit == "B" else f"{n_bytes:.1f} {unit}"
        n_bytes /= 1024
    return ""


def count(n: Any) -> str:
    return f"{int(n):,}".replace(",", "\u202f")


def _hazard_facts(run: RunFolder) -> list[Fact]:
    """Inundated area and largest inundation depth from DIR/hazard/max_depth.npy."""
    path = run.root / "hazard" / "max_depth.npy"
    grid_path = run.model_dir / "model" / "land_grid.json" if run.model_dir else None
    if not path.is_file() or grid_path is None or not grid_path.is_file():
        return []
    depth = np.load(path)
    cell = float(json.loads(grid_path.read_text())["cell_size"])
    threshold = float(run.case.get("hazard", {}).get("arrival_threshold", ARRIVAL_THRESHOLD))
    wet = np.nan_to_num(depth) > threshold
    facts = [Fact("inundated area", f"{wet.sum() * cell * cell:,.0f} m² (depth > {threshold:g} m)")]
    if wet.any():
        facts.append(Fact("largest inundation depth", f"{np.nanmax(depth):.2f} m"))
    return facts


def run_facts(run: RunFolder) -> list[Fact]:
    s = run.summary
    facts = [Fact("case", str(s.get("case") or run.case.get("name") or run.root.name))]
    status = str(s.get("status", "?"))
    facts.append(Fact("status", status + (f": {s['message']}" if s.get("message") else "")))
    if run.model is not None:
        facts.append(Fact("model", f"{run.model_dir} ({run.model.get('crs', 'no CRS')})"))
        buildings = [b for b in run.model.get("bodies", []) if b.get("kind") == "building"]
        facts.append(Fact("buildings in the model", count(len(buildings))))
    if "dimension" in s:
        facts.append(Fact("dimension", f"{s['dimension']}D"))
    if "spacing" in s:
        facts.append(Fact("particle spacing", f"{s['spacing']:g} m"))
    if "n_fluid" in s:
        facts.append(
            Fact(
                "particles",
                f"{count(s['n_fluid'])} water, {count(s.get('n_wall', 0))} wall"
                + (f", {count(s['n_removed'])} removed" if s.get("n_removed") else ""),
            )
        )
    if "simulated_seconds" in s:
        facts.append(
            Fact("simulated time", f"{s['simulated_seconds']:g} s in {count(s['steps'])} steps")
        )
    if "wall_clock_seconds" in s:
        threads = f" on {s['threads']} threads" if s.get("threads") else ""
        facts.append(Fact("wall time", duration(float(s["wall_clock_seconds"])) + threads))
    if s.get("particle_steps_per_second"):
        rate = s["particle_steps_per_second"] / 1e6
        facts.append(Fact("speed", f"{rate:.3f} M particle-steps/s"))
    if "ppe_iterations_mean" in s:
        facts.append(
            Fact(
                "pressure solver",
                f"{s['ppe_iterations_mean']:.1f} iterations a step (max {s['ppe_iterations_max']})",
            )
        )
    if s.get("peak_memory_bytes"):
        facts.append(Fact("peak memory", size(float(s["peak_memory_bytes"]))))
    mb = s.get("mass_balance")
    if isinstance(mb, dict):
        facts.append(
            Fact(
                "mass balance (particles)",
                f"{count(mb.get('initial', 0))} initial + {count(mb.get('injected', 0))} injected"
                f" - {count(mb.get('withdrawn', 0))} withdrawn through inlets"
                f" - {count(mb.get('removed_outlets', 0))} through outlets"
                f" - {count(mb.get('removed_lost', 0))} lost = {count(mb.get('present', 0))} "
                f"present (error {mb.get('balance_error', 0)})",
            )
        )
    if "volume_drift" in s and math.isfinite(float(s["volume_drift"])):
        facts.append(Fact("volume drift", f"{100 * float(s['volume_drift']):+.3f} %"))
    if isinstance(s.get("max_runup"), (int, float)):
        at = ", ".join(f"{float(v):.3f}" for v in s.get("max_runup_at") or [])
        facts.append(
            Fact("maximum run-up", f"{float(s['max_runup']):.4f} m above still water at ({at}) m")
        )
    return facts + _hazard_facts(run)


def warnings(run: RunFolder) -> list[str]:
    """How the run ended when not completed, its blow-up, a mass-balance error, and the notes of
    prepare and render."""
    s = run.summary
    out: list[str] = []
    if s.get("status") != "completed":
        out.append(f"the run ended with status '{s.get('status')}': {s.get('message') or '-'}")
    if s.get("blow_up"):
        out.append(f"blow-up: {json.dumps(s['blow_up'])}")
    mb = s.get("mass_balance")
    if isinstance(mb, dict) and mb.get("balance_error"):
        out.append(f"particle mass balance off by {mb['balance_error']}")
    if run.model_dir is not None:
        prepare = run.json(run.model_dir / "report.json") or {}
        out += [f"prepare: {w}" for w in prepare.get("warnings", [])]
    if run.render is not None:
        manifest = run.json(run.render / "render.json") or {}
        out += [f"render: {n}" for n in manifest.get("notes", [])]
    return out
