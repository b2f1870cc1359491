"""Shared helpers of the validation checks: paths, cached runs, reading run folders.

A run is cached: ``run_case`` writes the case copy it runs (with any ``numerics`` overrides) into
its result folder and skips the run when that folder already holds a ``summary.json`` with
status ``completed`` or ``blown_up`` (a deterministic result too) for the same case text,
spacing, end time and solver build (the sha256 of the extension, ``solver_build``;
``TSUNAMISPH_RERUN=1`` forces the run). A run of the same key that was
stopped before its end (Ctrl-C, a killed process: no summary, or status ``interrupted``) is
resumed from its last checkpoint (the case's ``run.checkpoint_every_minutes``). Long runs print
their progress every ``PROGRESS_SECONDS``.

A run whose time step stays below ``stall_dt`` for ``STALL_STEPS`` consecutive steps is stopped
with status ``stalled`` (a runaway the solver's own checks did not stop: the CFL limit shrinks
the step with the growing speeds and the run would never end); the result is cached like a
blow-up (``validation_stalled.json``).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CASES = REPO / "cases"
RESULTS = REPO / "validation" / "results"
PLOTS = REPO / "docs" / "validation"
THREADS = int(os.environ.get("TSUNAMISPH_THREADS", "2"))
PROGRESS_SECONDS = 60.0
STALL_STEPS = 200
G = 9.81
RHO0 = 1000.0


def shared_data() -> Path:
    """The experiment folder: ``$TSUNAMISPH_SHARED_DATA`` or ``<repo>/../shared/data``."""
    env = os.environ.get("TSUNAMISPH_SHARED_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


def set_keys(text: str, table: str, values: dict[str, object]) -> str:
    """Return the TOML ``text`` with ``key = value`` set in ``[table]`` (the table is appended
    when missing, a key is replaced when present; ``table = ""`` is the top level, whose keys
    must already be present). Values are written with ``repr`` (numbers, lists of numbers,
    strings in double quotes)."""

    def lit(v: object) -> str:
        return f'"{v}"' if isinstance(v, str) else repr(v)

    header = f"[{table}]"
    lines = text.splitlines()
    if table == "":
        lines = ["[]"] + lines
    if header not in [ln.strip() for ln in lines]:
        lines += ["", header] + [f"{k} = {lit(v)}" for k, v in values.items()]
        return "\n".join(lines) + "\n"
    out, inside, pending = [], False, dict(values)
    for ln in lines:
        s = ln.strip()
        if s.startswith("["):
            if inside and pending:
                out += [f"{k} = {lit(v)}" for k, v in pending.items()]
                pending = {}
            inside = s == header
        elif inside:
            m = re.match(r"(\w+)\s*=", s)
            if m and m.group(1) in pending:
                ln = f"{m.group(1)} = {lit(pending.pop(m.group(1)))}"
        out.append(ln)
    if inside and pending:
        out += [f"{k} = {lit(v)}" for k, v in pending.items()]
    if table == "":
        out = out[1:]
    return "\n".join(out) + "\n"


def run_case(
    case: Path,
    out: Path,
    *,
    spacing: float | None = None,
    t_end: float | None = None,
    edits: dict[str, dict[str, object]] | None = None,
    append: str = "",
    stall_dt: float | None = None,
) -> dict:
    """Run ``case`` (with ``edits``: table -> {key: value}, and the TOML text ``append`` added at
    the end, e.g. more ``[[probe]]`` tables) into ``out``; returns summary.json (or, for a run
    stopped by ``stall_dt``, the same with status ``stalled``).

    The case actually run is ``out.parent / (out.name + ".toml")``."""
    from tsunamisph.run import run

    text = case.read_text()
    for table, values in (edits or {}).items():
        text = set_keys(text, table, values)
    text += append
    out.parent.mkdir(parents=True, exist_ok=True)
    case_copy = out.parent / f"{out.name}.toml"
    case_copy.write_text(text)
    # The solver build is part of the key: a run of another build is not this build's result.
    build = solver_build()["sha256"]
    key = hashlib.sha256(f"{text}|{spacing}|{t_end}|{build}".encode()).hexdigest()
    stamp = out / "validation_key.txt"
    summary_path = out / "summary.json"
    failure_path = out / "validation_failure.json"
    stalled_path = out / "validation_stalled.json"
    resume = False
    if os.environ.get("TSUNAMISPH_RERUN") != "1" and stamp.is_file() and stamp.read_text() == key:
        status = json.loads(summary_path.read_text())["status"] if summary_path.is_file() else None
        if status in ("completed", "blown_up"):
            print(f"  [cached, {status}] {out.relative_to(REPO)}", flush=True)
            return json.loads(summary_path.read_text())
        if failure_path.is_file():
            print(f"  [cached, crashed run] {out.relative_to(REPO)}", flush=True)
            return json.loads(failure_path.read_text())
        if stalled_path.is_file():
            print(f"  [cached, stalled] {out.relative_to(REPO)}", flush=True)
            return json.loads(stalled_path.read_text())
        resume = (out / "checkpoints" / "latest.ckpt").is_file()
    if out.exists() and not resume:
        import shutil

        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    stamp.write_text(key)
    t0 = time.time()
    build = solver_build()
    rel = out.relative_to(REPO)
    what = "resuming" if resume else "running"
    print(f"  {what} {case.name} dx={spacing} t_end={t_end} -> {rel}", flush=True)
    last = [time.time()]
    small = {"steps": 0, "since": float("nan"), "stalled": False}

    def progress(info: dict) -> bool:
        if time.time() - last[0] > PROGRESS_SECONDS:
            last[0] = time.time()
            print(
                f"    t = {info['time']:.4f} / {info['end_time']:.4f} s, step {info['step']}, "
                f"dt {info['dt']:.2e} s, {info['wall_seconds']:.0f} s",
                flush=True,
            )
        if stall_dt is not None:
            if info["dt"] < stall_dt:
                if small["steps"] == 0:
                    small["since"] = info["time"]
                small["steps"] += 1
            else:
                small["steps"] = 0
            if small["steps"] >= STALL_STEPS:
                small["stalled"] = True
                return False
        return True

    try:
        if resume:
            summary = run(None, out, resume=True, threads=THREADS, progress=progress)
        else:
            summary = run(
                case_copy, out, spacing=spacing, t_end=t_end, threads=THREADS, progress=progress
            )
    except BaseException as exc:  # noqa: BLE001 - the Rust core panics as PanicException
        if isinstance(exc, KeyboardInterrupt):
            raise
        summary = crashed_summary(out, exc)
        (out / "validation_failure.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(
            f"  RUN FAILED at step {summary['steps']}, t = {summary['simulated_seconds']:.4f} s:"
            f" {summary['message']}",
            flush=True,
        )
    if small["stalled"]:
        summary = dict(summary)
        summary["status"] = "stalled"
        summary["message"] = (
            f"stopped: the time step stayed below {stall_dt:.3g} s for {STALL_STEPS} steps from "
            f"t = {small['since']:.6f} s (a runaway the solver did not stop)"
        )
        stalled_path.write_text(json.dumps(summary, indent=2) + "\n")
        print(f"  RUN STALLED at t = {summary['simulated_seconds']:.4f} s", flush=True)
    (out / "solver_build.json").write_text(json.dumps(build) + "\n")
    print(
        f"  done in {time.time() - t0:.0f} s: {summary['steps']} steps, status {summary['status']}",
        flush=True,
    )
    return summary


def crashed_summary(out: Path, exc: BaseException) -> dict:
    """A summary for a run that raised (solver panic): status ``crashed``, the message, and
    steps / simulated time / counts from the last row of steps.csv (probes.csv holds the data up
    to the crash)."""
    steps = read_csv(out / "steps.csv") if (out / "steps.csv").is_file() else {}
    last = {k: float(v[-1]) for k, v in steps.items() if len(v)}
    return {
        "status": "crashed",
        "message": " ".join(str(exc).split()),
        "exception": type(exc).__name__,
        "steps": int(last.get("step", 0)),
        "simulated_seconds": last.get("time", 0.0),
        "n_fluid": int(last.get("n_fluid", 0)),
        "n_wall": -1,
        "wall_clock_seconds": float("nan"),
        "volume_drift": last.get("volume_drift", float("nan")),
    }


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A CSV with a header row as a dict of float columns."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], np.array(rows[1:], dtype=float)
    return {name: body[:, i] for i, name in enumerate(head)}


def snapshots(run_dir: Path) -> list[Path]:
    """The run's snapshot files in time order."""
    return sorted((run_dir / "snapshots").glob("snap_*.vtu"))


def read_snapshot(path: Path) -> dict[str, np.ndarray]:
    """One VTU snapshot (meshio): ``points`` (N,3), point arrays, and ``time`` (s)."""
    import meshio

    mesh = meshio.read(path)
    data = {}
    for k, v in mesh.point_data.items():
        v = np.asarray(v)
        data[k] = v.reshape(-1) if v.ndim == 2 and v.shape[1] == 1 else v
    data["points"] = np.asarray(mesh.points)
    t = mesh.field_data.get("TIME")
    data["time"] = float(np.ravel(t)[0]) if t is not None else float("nan")
    return data


def rms(a: np.ndarray) -> float:
    """Root mean square of ``a`` (nan ignored)."""
    return float(np.sqrt(np.nanmean(np.square(a))))


_BUILD: dict | None = None


def default_numerics(*keys: str) -> tuple:
    """The case schema's defaults of ``[numerics]`` keys (the solver's own), read from the Rust
    extension when called (importing a check must not need the extension)."""
    from tsunamisph import _core

    schema = json.loads(_core.case_schema())
    numerics = (schema.get("definitions") or schema["$defs"])["Numerics"]["properties"]
    return tuple(numerics[k]["default"] for k in keys)


def solver_build() -> dict:
    """File name, mtime and sha256 prefix of the Rust extension as it was when this process first
    loaded it (others may rebuild the file while a validation runs)."""
    global _BUILD
    if _BUILD is None:
        import tsunamisph._core as core

        so = Path(core.__file__)
        _BUILD = {
            "file": so.name,
            "mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(so.stat().st_mtime)),
            "sha256": hashlib.sha256(so.read_bytes()).hexdigest()[:16],
        }
    return _BUILD


def prepared_model(cfg, key: str, root: Path) -> Path:
    """The prepare configuration ``cfg`` prepared into ``root``/prepare, again only when ``key``
    (the configuration's text and what was changed in it) differs from the last time."""
    from tsunamisph.prepare import prepare

    digest = hashlib.sha256(key.encode()).hexdigest()
    prep, stamp = root / "prepare", root / "prepare_key.txt"
    kept = stamp.is_file() and stamp.read_text() == digest
    if not (kept and (prep / "model/model.json").is_file()):
        log(f"  preparing {prep}")
        root.mkdir(parents=True, exist_ok=True)
        prepare(cfg, prep, overwrite=True)
        stamp.write_text(digest)
    return prep


def save_metrics(check: str, metrics: dict) -> None:
    """Write ``validation/results/<check>/metrics.json`` (with the solver build of each run)."""
    metrics = dict(metrics)
    metrics["solver_build"] = solver_build()
    d = RESULTS / check
    d.mkdir(parents=True, exist_ok=True)
    (d / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float) + "\n")


def kept_runs(check: str, prefix: str) -> dict:
    """The runs (entries whose key starts with ``prefix``) of ``validation/results/<check>/
    metrics.json``, each with the solver build that made it: a run saved before runs carried
    their own build gets the file's. A subset of a check's runs updates these and keeps the
    others, and the generated tables name every build they come from."""
    path = RESULTS / check / "metrics.json"
    if not path.is_file():
        return {}
    data = json.loads(path.read_text())
    runs = {
        k: v
        for k, v in data.items()
        if k != "solver_build" and k.startswith(prefix) and isinstance(v, dict)
    }
    for v in runs.values():
        if not v.get("solver_build") and data.get("solver_build"):
            v["solver_build"] = data["solver_build"]
    return runs


def run_on_ranks(source: Path, out: Path, ranks: int) -> Path:
    """Run the case file ``source`` (a one-rank check's run folder's case.toml, as that run
    wrote it) on ``ranks`` MPI ranks of one thread each (``tsunamisph.run.mpi.run_decomposed``)
    into ``out``, its case copied beside it as ``<out>.toml``. Cached by the case text, the
    sha256 of the ``tsph_mpi_run`` program and the number of ranks (``validation_key.txt``);
    ``TSUNAMISPH_RERUN=1`` forces the run. Returns ``out``."""
    from tsunamisph.run import mpi

    if not source.is_file():
        raise SystemExit(f"{source}: run the one-rank check first")
    out.mkdir(parents=True, exist_ok=True)
    case = out.parent / f"{out.name}.toml"
    case.write_text(source.read_text())
    exe = hashlib.sha256(mpi.binary().read_bytes()).hexdigest()[:16]
    key = f"{hashlib.sha256(case.read_bytes()).hexdigest()[:16]} tsph_mpi_run {exe} np{ranks}"
    stamp = out / "validation_key.txt"
    cached = (out / "summary.json").is_file() and stamp.is_file() and stamp.read_text() == key
    if cached and os.environ.get("TSUNAMISPH_RERUN") != "1":
        print(f"  cached {out}", flush=True)
        return out
    print(f"  running {case.name} on {ranks} ranks -> {out}", flush=True)
    stamp.unlink(missing_ok=True)
    mpi.run_decomposed(case, out, ranks, threads=1)
    stamp.write_text(key)
    return out


def jacobi_pair(run_case: Path, prefix: Path, ranks: int) -> tuple[dict[int, Path], bool]:
    """The case a run folder's case.toml ``run_case`` holds (the whole case as run, its
    [numerics] table written out) with the Jacobi preconditioner instead of the multigrid, run
    on 1 and on ``ranks`` MPI ranks (:func:`run_on_ranks`) into ``<prefix>_np1`` and
    ``<prefix>_np<ranks>``, the case beside them as ``<prefix>_case.toml``. Jacobi's iterates
    do not depend on the partition, so the two runs are one run unless another sum of the step
    is added over the ranks in rank order (an absorbing inlet's face level, docs/scaling.md):
    returns the run folders by rank count and whether their steps.csv are the same bytes."""
    text = run_case.read_text()
    multigrid = 'ppe_preconditioner = "multigrid"'
    source = prefix.parent / f"{prefix.name}_case.toml"
    if text.count(multigrid) != 1:
        raise SystemExit(f"{run_case}: expected one {multigrid} line in the run's case.toml")
    source.parent.mkdir(parents=True, exist_ok=True)
    source.write_text(text.replace(multigrid, 'ppe_preconditioner = "jacobi"'))
    runs = {n: run_on_ranks(source, prefix.parent / f"{prefix.name}_np{n}", n) for n in (1, ranks)}
    steps = {n: (d / "steps.csv").read_bytes() for n, d in runs.items()}
    return runs, steps[1] == steps[ranks]


def with_build(run: dict) -> dict:
    """``run`` with the current solver build (see :func:`kept_runs`)."""
    return {**run, "solver_build": solver_build()}


def figure():
    """matplotlib.pyplot with the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def log(msg: str) -> None:
    print(msg, file=sys.stdout, flush=True)
