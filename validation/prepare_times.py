"""Wall time and peak memory of ``tsunamisph prepare``, for docs/performance/prepare.md:
``python -m validation.prepare_times [--size M]``.

- ``synthetic``: ``scripts/bench_prepare.py --size 600 --spacing 1.0 --json FILE`` (a synthetic
  town of 144 box buildings on a wavy DEM; its record: particle counts, the wall time of
  ``prepare``, the peak RSS of its process, the step split, the load average before and after);
- ``merewether``, ``yokosuka``: ``tsunamisph prepare cases/prepare_<name>.toml --out TMP
  --quiet`` in a child process (the shared GIS data): the wall time of the command (the preview
  included, the interpreter start too), the peak RSS of the child (``os.wait4``), the particle
  counts and buildings of the model's model.json, the load average before and after.

Written to validation/results/prepare_times/metrics.json with the build; this is a timing: run
it on a quiet machine. ``--size M`` (e.g. 100) runs the synthetic town at M m and writes into
validation/results/quick/prepare_times/ (a smoke check).

``synthetic`` and ``cases`` render the tables of the page from it (validation/report.py
sections ``prepare_synthetic`` and ``prepare_cases``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from validation import common

SIZE, SPACING = 600.0, 1.0
CASES = ("merewether", "yokosuka")


def _child(cmd: list[str]) -> tuple[float, float, list[float]]:
    """Run ``cmd``; (wall seconds, peak RSS of the child in MiB, the 1-minute load average
    before and after). Raises on a failed command."""
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=common.REPO)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return wall, usage.ru_maxrss / 1024, [load, os.getloadavg()[0]]


def synthetic(size: float = SIZE, spacing: float = SPACING) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench_prepare.json"
        args = ["--size", f"{size:g}", "--spacing", f"{spacing:g}"]
        common.log(f"scripts/bench_prepare.py {' '.join(args)}")
        _child([sys.executable, "scripts/bench_prepare.py", *args, "--json", str(out)])
        record = json.loads(out.read_text())
    return {"command": f"scripts/bench_prepare.py {' '.join(args)}", **record}


def case(name: str) -> dict:
    config = f"cases/prepare_{name}.toml"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / name
        common.log(f"tsunamisph prepare {config}")
        cmd = [sys.executable, "-m", "tsunamisph", "prepare", config, "--out", str(out), "--quiet"]
        wall, peak, load = _child(cmd)
        info = json.loads((out / "model" / "model.json").read_text())
        spacing = info["spacing"]
    return {
        "config": config,
        "spacing": spacing,
        "buildings": sum(b.get("kind") == "building" for b in info["bodies"]),
        "n_boundary": info["n_boundary"],
        "n_fluid": info["n_fluid"],
        "wall_seconds": wall,
        "peak_rss_mib": peak,
        "load_average": load,
    }


def main(size: float = SIZE) -> dict:
    quick = size != SIZE
    if quick:
        common.RESULTS = common.RESULTS / "quick"
    m = {"synthetic": synthetic(size)}
    if not quick:
        m.update({name: case(name) for name in CASES})
    common.save_metrics("prepare_times", m)
    return m


def _load(r: dict) -> str:
    la = r["load_average"]
    return f"{la[0]:.1f} / {la[1]:.1f}"


def synthetic_table(m: dict) -> str:
    r = m["synthetic"]
    p = r["particles"]
    steps = ", ".join(f"{k} {v:.2f}" for k, v in r["steps_seconds"].items())
    return "\n".join(
        [
            f"`PYTHONPATH=python python {r['command']}` ({r['size_m']:g} m x {r['size_m']:g} m, "
            f"{r['buildings']} buildings, {r['cores']} cores):",
            "",
            "| boundary particles | water particles | wall time | peak RSS | load average before "
            "/ after |",
            "| --- | --- | --- | --- | --- |",
            f"| {p['boundary']:,} (terrain {p['terrain']:,}, buildings {p['buildings']:,}) | "
            f"{p['fluid']:,} | {r['wall_seconds']:.1f} s | {r['peak_rss_mib']:.0f} MiB | "
            f"{_load(r)} |",
            "",
            f"Steps (s): {steps}.",
        ]
    )


def cases_table(m: dict) -> str:
    rows = [
        "| case | spacing | buildings | boundary + water particles | wall time (incl. the "
        "preview) | peak RSS | load average before / after |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in CASES:
        r = m.get(name)
        if not r:
            continue
        rows.append(
            f"| `{r['config']}` | {r['spacing']:g} m | {r['buildings']} | {r['n_boundary']:,} + "
            f"{r['n_fluid']:,} | {r['wall_seconds']:.1f} s | {r['peak_rss_mib']:.0f} MiB | "
            f"{_load(r)} |"
        )
    return "\n".join(rows)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m validation.prepare_times", description=__doc__)
    ap.add_argument("--size", type=float, default=SIZE, help="synthetic town side (m) alone")
    main(size=ap.parse_args().size)
