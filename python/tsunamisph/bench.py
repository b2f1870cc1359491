"""``tsunamisph bench``: solver throughput on 3D dam-break cases of a given particle count, and
time to solution on a case file.

``--sizes``: each size is a water column (0.4 x 0.5 x 0.4 m) in a 1.0 x 0.5 x 0.5 m open-top box
tank; only the spacing changes with the size. A case runs ``warmup`` steps, the ``steps`` timed
steps and one last step (which also writes the final snapshot and checkpoint, so it is not
timed), in a fresh process so that its peak RSS is its own.

``--case column`` (cases/dam_break_column_3d.toml, or any case file): the whole case to
``--t-end`` at each of ``--spacings``, each in a fresh process; wall seconds per simulated second
of the whole run and of the stepping alone, next to the figures of other solvers on that case
(``COLUMN_REFERENCE``).

One JSON object per run goes to stdout, and with ``--json FILE`` also into FILE (JSON lines; the
records of docs/performance/solver.md are kept in validation/results/bench/ and turned into its
tables by ``python -m validation.report performance --write``); a readable summary of each goes
to stderr. A record carries the options that made it and the solver build.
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
#: steps.csv ``dt_limit`` codes (docs/formats.md): the limit that set each step's dt.
DT_LIMITS = {0: "fixed", 1: "cfl", 2: "force", 3: "viscous", 4: "dt_max", 5: "end_time"}

#: ``--case`` names: case files in the source tree's cases/ folder.
CASES_DIR = Path(__file__).resolve().parents[2] / "cases"
CASES = {"column": "dam_break_column_3d.toml"}
CASE_SPACINGS = "0.015,0.010"
CASE_T_END = 0.5

#: Wall seconds per simulated second of other solvers on cases/dam_break_column_3d.toml's
#: geometry (DualSPHysics CaseDambreak), 0.5 s from rest: issue 15's measurements on a 2-core
#: (2-thread) machine. Spacing (m) -> (solver, low, high, what was timed; "" = not stated).
COLUMN_REFERENCE: dict[float, list[tuple[str, float, float, str]]] = {
    0.015: [
        ("DualSPHysics 5.4 CPU (WCSPH)", 582.0, 582.0, ""),
        ("SPlisHSPlasH 2.16 DFSPH (example settings)", 20.8, 31.0, "stepping"),
        ("SPlisHSPlasH 2.16 DFSPH", 34.0, 43.0, "whole run, wall maps built"),
        ("SPlisHSPlasH IISPH", 57.6, 57.6, ""),
    ],
    0.010: [
        ("SPlisHSPlasH 2.16 DFSPH", 213.0, 287.0, ""),
        ("DualSPHysics 5.4 CPU (WCSPH)", 3276.0, 3276.0, ""),
    ],
}
#: Issue 15's target (wall s per simulated s, half of DFSPH's time) by spacing (m).
COLUMN_TARGET = {0.015: 14.0, 0.010: 107.0}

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
        "fluid_particle_steps_per_second": sum(r["n_fluid"] for r in timed) / seconds,
        "particle_steps_per_cpu_second": particles * len(timed) / cpu_seconds,
        "cpu_utilisation": cpu_seconds / seconds,
        "summary_particle_steps_per_second": summary["particle_steps_per_second"],
        "ppe_iterations_mean": sum(r["ppe_iterations"] for r in timed) / len(timed),
        "dt_seconds": sum(r["dt"] for r in timed) / len(timed),
        "dt_limit_share": dt_limit_share(timed),
        "bytes_per_particle": summary["peak_memory_bytes"] / particles,
        "bytes_per_particle_stepping": clocks["rss"][last - 1] / particles,
        "time_split": {k: timing[k] / phase_total for k in PHASES},
        "phase_seconds_per_step": {k: timing[k] / summary["steps"] for k in PHASES},
    }


def dt_limit_share(rows: list[dict]) -> dict[str, float]:
    """Share of the steps of ``rows`` (steps.csv) whose dt each limit set (``DT_LIMITS``)."""
    counts = dict.fromkeys(DT_LIMITS.values(), 0)
    for r in rows:
        code = int(r["dt_limit"])
        if code not in DT_LIMITS:
            raise InputError(f"steps.csv: unknown dt_limit code {code}")
        counts[DT_LIMITS[code]] += 1
    return {k: v / len(rows) for k, v in counts.items()}


def resolve_case(name: str) -> Path:
    """A ``--case`` name (``CASES``) or the path of a case file."""
    path = CASES_DIR / CASES[name] if name in CASES else Path(name)
    if not path.is_file():
        fix = (
            "the named cases are in the source tree's cases/ folder: run from a checkout, or "
            "pass the case file's path"
            if name in CASES
            else f"name a case ({', '.join(CASES)}) or an existing case file"
        )
        raise InputError("the bench case file does not exist", file=path, field="--case", fix=fix)
    return path


def parse_spacings(text: str) -> list[float]:
    """'0.015,0.010' -> [0.015, 0.01]; each positive."""
    out = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        try:
            value = float(item)
        except ValueError:
            raise InputError(f"not a spacing in metres: {item!r}", field="--spacings") from None
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"a spacing must be positive, got {item!r}", field="--spacings")
        out.append(value)
    if not out:
        raise InputError("no spacing given", field="--spacings", fix="e.g. --spacings 0.015,0.010")
    return out


def run_case(label: str, path: str, spacing: float, t_end: float, threads: int) -> dict:
    """Run the case file ``path`` at ``spacing`` to ``t_end`` (meant for a fresh process) and
    return its JSON record."""
    from tsunamisph.run.api import run

    walls: dict[int, float] = {}
    last_print = [time.monotonic()]

    def progress(info: dict) -> bool:
        walls[info["step"]] = info["wall_seconds"]
        if time.monotonic() - last_print[0] > 10 or info["step"] == 1:
            last_print[0] = time.monotonic()
            print(
                f"bench {label} dx = {spacing:g} m: t = {info['time']:.4f}/{t_end:g} s, step "
                f"{info['step']}, {info['wall_seconds']:.1f} s, PPE {info['ppe_iterations']} it",
                file=sys.stderr,
                flush=True,
            )
        return True

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="tsph-bench-") as tmp:
        start = time.perf_counter()
        summary = run(
            path,
            Path(tmp) / "out",
            spacing=spacing,
            t_end=t_end,
            threads=threads,
            progress=progress,
        )
        whole = time.perf_counter() - start
        with open(Path(tmp) / "out" / "steps.csv", newline="") as f:
            rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    record = make_case_record(summary, rows, walls, whole)
    record["load_average"] = [load, os.getloadavg()[0]]
    return record


def make_case_record(summary: dict, rows: list[dict], walls: dict, whole_seconds: float) -> dict:
    """The JSON record of a whole-case run: ``walls`` maps step -> wall seconds since the
    stepping started (the progress callback's clock), ``whole_seconds`` is the wall time of the
    whole ``run`` call (model building and the first outputs included)."""
    if summary["status"] != "completed":
        raise InputError(f"the benchmark run stopped: {summary['status']} {summary['message']}")
    if not rows:
        raise InputError("the benchmark run took no step", fix="raise --t-end")
    simulated = summary["simulated_seconds"]
    stepping = walls[int(rows[-1]["step"])]
    fluid_steps = sum(r["n_fluid"] for r in rows)
    n_wall = summary["n_wall"]
    return {
        "spacing": summary["spacing"],
        "t_end": simulated,
        "n_fluid": summary["mass_balance"]["initial"],
        "n_fluid_end": summary["n_fluid"],
        "n_wall": n_wall,
        "threads": summary["threads"],
        "steps": len(rows),
        "dt_mean": simulated / len(rows),
        "dt_limit_share": dt_limit_share(rows),
        "ppe_iterations_mean": sum(r["ppe_iterations"] for r in rows) / len(rows),
        "whole_run_seconds": whole_seconds,
        "stepping_seconds": stepping,
        "set_up_seconds": whole_seconds - stepping,
        "wall_seconds_per_simulated_second": whole_seconds / simulated,
        "stepping_seconds_per_simulated_second": stepping / simulated,
        "fluid_particle_steps_per_second": fluid_steps / stepping,
        "particle_steps_per_second": (fluid_steps + n_wall * len(rows)) / stepping,
        "bytes_per_particle": summary["peak_memory_bytes"] / (summary["n_fluid"] + n_wall),
        "time_split": {
            k: summary["timing"][k] / (sum(summary["timing"][q] for q in PHASES) or 1.0)
            for k in PHASES
        },
    }


def _share_text(share: dict[str, float]) -> str:
    names = {"cfl": "CFL", "dt_max": "dt_max", "end_time": "end time"}
    parts = [f"{names.get(k, k)} {100 * v:.0f} %" for k, v in share.items() if v > 0]
    return ", ".join(parts) or "none"


def _reference_spacing(spacing: float) -> float | None:
    return next((s for s in COLUMN_REFERENCE if math.isclose(s, spacing, rel_tol=1e-6)), None)


def case_report(r: dict) -> str:
    """The readable lines of a case record, with the reference figures of its spacing (for the
    column case)."""
    lines = [
        f"bench {r['case']} dx = {r['spacing']:g} m: {r['n_fluid']:,} fluid + {r['n_wall']:,} "
        f"wall particles, {r['steps']} steps to {r['t_end']:g} s, mean dt {r['dt_mean']:.3g} s, "
        f"PPE {r['ppe_iterations_mean']:.1f} it",
        f"  wall s per simulated s: {r['wall_seconds_per_simulated_second']:.1f} whole run, "
        f"{r['stepping_seconds_per_simulated_second']:.1f} stepping "
        f"(set-up and last outputs {r['set_up_seconds']:.2f} s)",
        f"  particle-steps/s (stepping): {r['fluid_particle_steps_per_second'] / 1e6:.3f} M "
        f"fluid, {r['particle_steps_per_second'] / 1e6:.3f} M total",
        f"  dt set by: {_share_text(r['dt_limit_share'])}",
    ]
    ref = _reference_spacing(r["spacing"]) if r["case"] == "column" else None
    if ref is None:
        return "\n".join(lines)
    lines.append("  reference (issue 15, 2-core machine), wall s per simulated s:")
    for solver, lo, hi, what in COLUMN_REFERENCE[ref]:
        figure = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
        lines.append(f"    {solver}: {figure}" + (f" ({what})" if what else ""))
    lines.append(f"    target: <= {COLUMN_TARGET[ref]:g}")
    return "\n".join(lines)


def size_report(r: dict) -> str:
    """The readable line of a size record."""
    return (
        f"bench {r['size']}: {r['particles']:,} particles ({r['n_fluid']:,} fluid), "
        f"{r['seconds_per_step']:.3f} s per step, "
        f"{r['particle_steps_per_second'] / 1e6:.3f} M particle-steps/s, "
        f"{r['fluid_particle_steps_per_second'] / 1e6:.3f} M fluid, "
        f"PPE {r['ppe_iterations_mean']:.1f} it, dt {r['dt_seconds']:.3g} s "
        f"(set by: {_share_text(r['dt_limit_share'])})"
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench", help="solver throughput on 3D dam breaks, time to solution on a case (JSON lines)"
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument("--sizes", help="particle counts (default: 100k,1M)")
    which.add_argument(
        "--case",
        metavar="NAME|FILE",
        help=f"run a whole case instead: {', '.join(CASES)} (cases/{CASES['column']}) or a "
        "case file",
    )
    p.add_argument("--steps", type=int, help="--sizes: timed steps per case (default: 20)")
    p.add_argument("--warmup", type=int, help="--sizes: untimed steps first (default: 3)")
    p.add_argument("--spacings", help=f"--case: particle spacings in m (default: {CASE_SPACINGS})")
    p.add_argument(
        "--t-end", type=float, help=f"--case: simulated end time in s (default: {CASE_T_END})"
    )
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


def _in_fresh_process(fn, *args) -> dict:
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def main(args: argparse.Namespace) -> int:
    if args.threads < 1:
        raise InputError("must be at least 1", field="--threads")
    if args.case is not None:
        return main_case(args)
    for name in ("spacings", "t_end"):
        if getattr(args, name) is not None:
            raise InputError("only with --case", field="--" + name.replace("_", "-"))
    steps = 20 if args.steps is None else args.steps
    warmup = 3 if args.warmup is None else args.warmup
    sizes = [(s.strip(), parse_size(s)) for s in (args.sizes or "100k,1M").split(",") if s.strip()]
    if steps < 1 or warmup < 1:
        raise InputError("--steps and --warmup must be at least 1")
    options = {"steps": steps, "warmup": warmup}
    build = solver_build()
    records = []
    for label, n in sizes:
        result = _in_fresh_process(run_one, label, n, warmup, steps, args.threads)
        record = {"size": label, **options, **result, "solver_build": build}
        records.append(record)
        print(json.dumps(record), flush=True)
        print(size_report(record), file=sys.stderr, flush=True)
        if args.json:
            write_records(records, args.json)
    return 0


def main_case(args: argparse.Namespace) -> int:
    """``--case``: the whole case at each spacing, each in a fresh process."""
    for name in ("steps", "warmup"):
        if getattr(args, name) is not None:
            raise InputError("only with --sizes", field="--" + name)
    path = resolve_case(args.case)
    spacings = parse_spacings(CASE_SPACINGS if args.spacings is None else args.spacings)
    t_end = CASE_T_END if args.t_end is None else args.t_end
    if not (math.isfinite(t_end) and t_end > 0):
        raise InputError(f"must be positive, got {t_end}", field="--t-end")
    label = args.case if args.case in CASES else path.stem
    from tsunamisph.run.api import load_case

    for dx in spacings:  # all inputs checked before the first run
        load_case(path, spacing=dx, t_end=t_end)
    build = solver_build()
    records = []
    for dx in spacings:
        result = _in_fresh_process(run_case, label, str(path), dx, t_end, args.threads)
        record = {"case": label, "case_file": str(path), **result, "solver_build": build}
        records.append(record)
        print(json.dumps(record), flush=True)
        print(case_report(record), file=sys.stderr, flush=True)
        if args.json:
            write_records(records, args.json)
    return 0
