"""``tsunamisph bench``: solver throughput on 3D dam-break cases of a given particle count.

Each size is a water column (0.4 x 0.5 x 0.4 m) in a 1.0 x 0.5 x 0.5 m open-top box tank; only
the spacing changes with the size. A case runs ``warmup`` steps, the ``steps`` timed steps and
one last step (which also writes the final snapshot and checkpoint, so it is not timed), in a
fresh process so that its peak RSS is its own. One JSON object per case goes to stdout, and with
``--json FILE`` also into FILE (JSON lines; the records of docs/performance/solver.md are kept in
validation/results/bench/ and turned into its tables by ``python -m validation.report
performance --write``). A record carries the options that made it and the solver build.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import resource
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from tsunamisph.errors import InputError

TANK = (1.0, 0.5, 0.5)
COLUMN = (0.4, 0.5, 0.4)
WALL_LAYERS = 3  # ceil(2h/dx) for the default h/dx = 1.3 (only used to size the case)
PHASES = ("neighbours", "operators", "assembly", "ppe")

CASE_TEMPLATE = """\
name = "bench_dam_break_3d"
dimension = 3
spacing = {spacing!r}
end_time = {end_time!r}
output_interval = {output_interval!r}

[run]
checkpoint_every_steps = 0
checkpoint_every_minutes = 0.0

[tank]
min = [0.0, 0.0, 0.0]
max = [{tx!r}, {ty!r}, {tz!r}]
walls = ["x_min", "x_max", "y_min", "y_max", "z_min"]

[[fluid]]
name = "column"
min = [0.0, 0.0, 0.0]
max = [{cx!r}, {cy!r}, {cz!r}]
"""


def parse_size(text: str) -> int:
    """'2k' -> 2000, '1M' -> 1000000, '1.5M', '250000'."""
    t = text.strip().lower()
    scale = {"k": 1e3, "m": 1e6}.get(t[-1:], 1.0)
    try:
        value = float(t[:-1] if t[-1:] in "km" else t) * scale
    except ValueError:
        raise InputError(f"not a particle count: {text!r}", field="--sizes") from None
    if value < 100:
        raise InputError(f"at least 100 particles, got {text!r}", field="--sizes")
    return int(value)


def _cells(length: float, dx: float) -> int:
    """Lattice cell centres (i + 1/2) dx inside [0, length]."""
    return int(math.floor(length / dx - 0.5 + 1e-9)) + 1


def estimate_particles(dx: float) -> tuple[int, int]:
    """(fluid, wall) particle counts the solver will build at spacing dx (walls: 3 layers)."""
    nf = math.prod(_cells(c, dx) for c in COLUMN)
    nx, ny, nz = (_cells(t, dx) for t in TANK)
    n_layer = WALL_LAYERS
    nw = (nx + 2 * n_layer) * (ny + 2 * n_layer) * (nz + n_layer) - nx * ny * nz
    return nf, nw


def spacing_for(particles: int) -> float:
    """The spacing whose fluid + wall count is closest to `particles` (bisection on log dx)."""
    lo, hi = 1e-4, 0.2
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if sum(estimate_particles(mid)) > particles:
            lo = mid
        else:
            hi = mid
    return hi


def first_dt(case: dict[str, Any]) -> float:
    """The adaptive time step at rest: min(dt_max, visc h^2/nu, force sqrt(h/g))."""
    num, phys = case["numerics"], case["physics"]
    h = num["h_over_dx"] * case["spacing"]
    dt = num["dt_max"]
    if phys["nu"] > 0:
        dt = min(dt, num["visc_number"] * h * h / phys["nu"])
    if phys["gravity"] > 0:
        dt = min(dt, num["force_number"] * math.sqrt(h / phys["gravity"]))
    return dt


def write_case(folder: Path, particles: int, total_steps: int) -> Path:
    from tsunamisph.run.api import load_case

    path = folder / "case.toml"
    spacing = spacing_for(particles)
    fields = dict(zip(("tx", "ty", "tz"), TANK, strict=True))
    fields.update(zip(("cx", "cy", "cz"), COLUMN, strict=True))
    text = CASE_TEMPLATE.format(spacing=spacing, end_time=1.0, output_interval=1.0, **fields)
    path.write_text(text)
    end_time = (total_steps - 0.5) * first_dt(load_case(path))
    text = CASE_TEMPLATE.format(
        spacing=spacing, end_time=end_time, output_interval=10 * end_time, **fields
    )
    path.write_text(text)
    return path


def _peak_rss() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return 0


def run_one(label: str, particles: int, warmup: int, steps: int, threads: int) -> dict:
    """Run one benchmark case (meant for a fresh process) and return its JSON record."""
    from tsunamisph.run.api import run

    walls: dict[int, float] = {}
    cpu: dict[int, float] = {}
    rss: dict[int, int] = {}
    last_print = [time.monotonic()]
    total = warmup + steps + 1

    def progress(info: dict) -> bool:
        walls[info["step"]] = info["wall_seconds"]
        rss[info["step"]] = _peak_rss()
        use = resource.getrusage(resource.RUSAGE_SELF)
        cpu[info["step"]] = use.ru_utime + use.ru_stime
        if time.monotonic() - last_print[0] > 10 or info["step"] in (1, total):
            last_print[0] = time.monotonic()
            print(
                f"bench {label}: step {info['step']}/{total}, {info['wall_seconds']:.1f} s, "
                f"PPE {info['ppe_iterations']} it",
                file=sys.stderr,
                flush=True,
            )
        return True

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="tsph-bench-") as tmp:
        case = write_case(Path(tmp), particles, total)
        summary = run(case, Path(tmp) / "out", threads=threads, progress=progress)
        with open(Path(tmp) / "out" / "steps.csv", newline="") as f:
            rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    record = make_record(summary, rows, {"wall": walls, "cpu": cpu, "rss": rss}, warmup)
    record["load_average"] = [load, os.getloadavg()[0]]
    return record


def make_record(summary: dict, rows: list[dict], clocks: dict, warmup: int) -> dict:
    """The JSON record: timed window = steps warmup+1 .. last-1, from the wall clock and the
    process CPU time (all threads) sampled after every step; `clocks` maps "wall", "cpu", "rss"
    to {step: value}."""
    if summary["status"] != "completed":
        raise InputError(f"the benchmark run stopped: {summary['status']} {summary['message']}")
    last = int(rows[-1]["step"])
    first = min(warmup, last - 2)
    timed = [r for r in rows if first < r["step"] < last]
    particles = summary["n_fluid"] + summary["n_wall"]
    walls, cpu = clocks["wall"], clocks["cpu"]
    seconds = walls[last - 1] - walls[first]
    cpu_seconds = cpu[last - 1] - cpu[first]
    timing = summary["timing"]
    phase_total = sum(timing[k] for k in PHASES) or 1.0
    return {
        "particles": particles,
        "n_fluid": summary["n_fluid"],
        "n_wall": summary["n_wall"],
        "spacing": summary["spacing"],
        "threads": summary["threads"],
        "steps_timed": len(timed),
        "seconds_per_step": seconds / len(timed),
        "particle_steps_per_second": particles * len(timed) / seconds,
        "particle_steps_per_cpu_second": particles * len(timed) / cpu_seconds,
        "cpu_utilisation": cpu_seconds / seconds,
        "summary_particle_steps_per_second": summary["particle_steps_per_second"],
        "ppe_iterations_mean": sum(r["ppe_iterations"] for r in timed) / len(timed),
        "dt_seconds": sum(r["dt"] for r in timed) / len(timed),
        "bytes_per_particle": summary["peak_memory_bytes"] / particles,
        "bytes_per_particle_stepping": clocks["rss"][last - 1] / particles,
        "time_split": {k: timing[k] / phase_total for k in PHASES},
        "phase_seconds_per_step": {k: timing[k] / summary["steps"] for k in PHASES},
    }


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="solver throughput on 3D dam-break cases (JSON lines)")
    p.add_argument("--sizes", default="100k,1M", help="particle counts (default: 100k,1M)")
    p.add_argument("--steps", type=int, default=20, help="timed steps per case (default: 20)")
    p.add_argument("--warmup", type=int, default=3, help="untimed steps first (default: 3)")
    p.add_argument("--threads", type=int, default=2, help="worker threads (default: 2)")
    p.add_argument(
        "--json",
        type=Path,
        metavar="FILE",
        help="also write the records to FILE, one JSON line per case (FILE is replaced)",
    )
    p.set_defaults(func=main)


def solver_build() -> dict[str, str]:
    """The Rust extension that runs the cases: file name and the first 16 hex digits of its
    sha256 (the same figure as validation/common.py ``solver_build``)."""
    import tsunamisph._core as core

    so = Path(core.__file__)
    return {"file": so.name, "sha256": hashlib.sha256(so.read_bytes()).hexdigest()[:16]}


def write_records(records: list[dict], path: Path) -> None:
    """Write ``records`` to ``path`` as JSON lines (the parent folder is created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def main(args: argparse.Namespace) -> int:
    sizes = [(s.strip(), parse_size(s)) for s in args.sizes.split(",") if s.strip()]
    if args.steps < 1 or args.warmup < 1 or args.threads < 1:
        raise InputError("--steps, --warmup and --threads must be at least 1")
    options = {"steps": args.steps, "warmup": args.warmup}
    build = solver_build()
    records = []
    for label, n in sizes:
        with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
            job = pool.submit(run_one, label, n, args.warmup, args.steps, args.threads)
            record = {"size": label, **options, **job.result(), "solver_build": build}
        records.append(record)
        print(json.dumps(record), flush=True)
        if args.json:
            write_records(records, args.json)
    return 0
