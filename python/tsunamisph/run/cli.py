"""``tsunamisph run CASE.toml --out DIR`` with a progress bar (simulated time, steps/s, ETA)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from tsunamisph.errors import InputError
from tsunamisph.run import mpi
from tsunamisph.run.api import check_resumable, check_threads, load_case, prepare_case, run


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run a case file with the stabilized ISPH solver")
    p.add_argument("case", nargs="?", type=Path, help="case file (TOML)")
    p.add_argument("--out", type=Path, help="output folder (default: out/<case name>)")
    p.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")
    p.add_argument("--spacing", type=float, help="override the particle spacing (m)")
    p.add_argument("--t-end", type=float, help="override the end time (s)")
    p.add_argument("--threads", type=int, help="worker threads (default: all cores)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    console = Console(stderr=True)
    check_threads(args.threads)
    ranks = mpi.launched_ranks()
    if ranks > 1:
        # One rank of `mpirun -np N tsunamisph run ...`: check the case here, then become the
        # rank of the decomposed run (tsunamisph.run.mpi).
        if args.resume is not None:
            check_resumable(args.resume, ranks)
            mpi.exec_rank(mpi.arguments(None, args.resume, None, None, args.threads, True))
        if args.case is None:
            raise InputError(
                f"a run on {ranks} MPI ranks needs a case file",
                fix="mpirun -np N tsunamisph run CASE.toml --out DIR",
            )
        out = args.out or Path("out") / args.case.stem
        # A case naming its prepare configuration is prepared into out/prepare by the first
        # rank to take the lock; the others find it there (the same key) and reuse it.
        with mpi.prepare_lock(out):
            model = prepare_case(
                args.case,
                out,
                spacing=args.spacing,
                t_end=args.t_end,
                progress=mpi.launched_rank() == 0,
            )
        load_case(args.case, spacing=args.spacing, t_end=args.t_end, prepared=model)
        folder = model.folder if model is not None else None
        mpi.exec_rank(
            mpi.arguments(args.case, out, args.spacing, args.t_end, args.threads, False, folder)
        )
    prepared = None
    if args.resume is not None:
        out = args.resume
        check_resumable(out)
    else:
        if args.case is None:
            raise InputError("no case file given", fix="tsunamisph run CASE.toml --out DIR")
        out = args.out or Path("out") / args.case.stem
        # Check the case (and the overrides) before anything is shown or run; a case that
        # names its prepare configuration is checked as far as it can be without the model,
        # then prepared into out/prepare (unless that already holds it), then checked in full.
        prepared = prepare_case(
            args.case, out, spacing=args.spacing, t_end=args.t_end, progress=True
        )
        if prepared is not None:
            console.print(prepared.describe(), highlight=False, markup=False)
        load_case(args.case, spacing=args.spacing, t_end=args.t_end, prepared=prepared)

    with Progress(
        TextColumn("[bold]run[/bold]"),
        BarColumn(),
        TextColumn("t = {task.fields[t]:.4f} / {task.fields[t_end]:.4f} s"),
        TextColumn("{task.fields[rate]:.1f} steps/s"),
        TextColumn("PPE {task.fields[ppe]} it"),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    ) as bar:
        task = bar.add_task("run", total=1.0, t=0.0, t_end=0.0, rate=0.0, ppe=0)
        state = {"last": 0.0, "t0": time.monotonic(), "step0": None}

        def progress(info: dict) -> bool:
            now = time.monotonic()
            if state["step0"] is None:
                state["step0"] = info["step"]
            if now - state["last"] > 0.25 or info["time"] >= info["end_time"]:
                state["last"] = now
                elapsed = max(now - state["t0"], 1e-9)
                bar.update(
                    task,
                    completed=info["time"] / info["end_time"],
                    t=info["time"],
                    t_end=info["end_time"],
                    rate=(info["step"] - state["step0"]) / elapsed,
                    ppe=info["ppe_iterations"],
                )
            return True

        summary = run(
            args.case,
            out,
            resume=args.resume is not None,
            spacing=args.spacing,
            t_end=args.t_end,
            threads=args.threads,
            progress=progress,
            prepared=prepared,
        )
    status = summary["status"]
    colour = {"completed": "green", "interrupted": "yellow"}.get(status, "red")
    console.print(
        f"[{colour}]{status}[/{colour}]: {summary['steps']} steps, "
        f"t = {summary['simulated_seconds']:.4f} s, {summary['n_fluid']} fluid + "
        f"{summary['n_wall']} wall particles, "
        f"{summary['particle_steps_per_second'] / 1e6:.3f} M particle-steps/s, "
        f"PPE {summary['ppe_iterations_mean']:.1f} it (max {summary['ppe_iterations_max']})"
    )
    if summary.get("message"):
        console.print(summary["message"], highlight=False, markup=False)
    if summary.get("max_runup") is not None:
        # A wave tank (docs/boundaries.md): the highest bed point water touched.
        at = ", ".join(f"{v:.4f}" for v in summary["max_runup_at"])
        console.print(
            f"maximum run-up {summary['max_runup']:.4f} m above still water at ({at}) m",
            markup=False,
        )
    console.print(f"results in {out}/ (summary.json, probes.csv, particles.pvd)", markup=False)
    if status != "blown_up" and (Path(out) / "hazard" / "max_depth.npy").is_file():
        # A [model] case: the hazard products (docs/post.md) and the site/building tables.
        from tsunamisph.post.api import post_run, print_report

        print_report(post_run(out), console)
    return 0 if status == "completed" else 1
