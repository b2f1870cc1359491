"""Decomposed runs over MPI ranks (issue 17; docs/scaling.md).

The ranks run tsph-mpi's ``tsph_mpi_run`` (crates/tsph-mpi/src/bin/tsph_mpi_run.rs, tsph-run
``runner::run_ranks``): the Python extension stays free of MPI, so the default install needs no
Open MPI. Two ways in:

- ``mpirun -np N tsunamisph run CASE --out DIR``: each rank's ``tsunamisph`` checks the case,
  then replaces itself with ``tsph_mpi_run`` (same arguments), which joins the MPI job that
  ``mpirun`` started (:func:`exec_rank`);
- :func:`run_decomposed` (the Python API): ``mpirun -np N tsph_mpi_run ...`` as a child process.

What a decomposed run supports and writes: tsph-run's ``runner::run_ranks`` doc.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tsunamisph.errors import InputError

#: The environment variables by which an MPI launcher tells a process the job's size.
SIZE_VARIABLES = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE")
#: ... and its rank.
RANK_VARIABLES = ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK")
BUILD = "cargo build --release -p tsph-mpi --features mpi --bin tsph_mpi_run (scripts/setup.sh)"


def _launcher_value(names: tuple[str, ...], default: int) -> int:
    """The first of the launcher's variables ``names`` that holds a number, else ``default``."""
    for name in names:
        value = os.environ.get(name, "")
        if value.isdigit():
            return int(value)
    return default


def launched_ranks() -> int:
    """The number of ranks of the MPI job this process belongs to (1 outside ``mpirun``)."""
    return _launcher_value(SIZE_VARIABLES, 1)


def binary() -> Path:
    """``tsph_mpi_run``: ``$TSPH_MPI_RUN``, else the repository's ``target/release``."""
    env = os.environ.get("TSPH_MPI_RUN")
    path = Path(env) if env else Path(__file__).resolve().parents[3] / "target/release/tsph_mpi_run"
    if not path.is_file():
        raise InputError(
            f"a run on several MPI ranks needs {path}, which is not built",
            fix=f"build it: {BUILD}; or set TSPH_MPI_RUN to its path",
        )
    return path


def arguments(
    case: Path | None,
    out: Path,
    spacing: float | None,
    t_end: float | None,
    threads: int | None,
    resume: bool = False,
    prepared: Path | None = None,
) -> list[str]:
    """``tsph_mpi_run``'s arguments: ``CASE --out DIR [...]``, or ``--resume DIR`` (the run
    folder's own case); ``prepared``: the folder the case's ``[model] prepare`` configuration
    was prepared into."""
    args = ["--resume", str(out)] if resume else [str(case), "--out", str(out)]
    for flag, value in (
        ("--spacing", spacing),
        ("--t-end", t_end),
        ("--threads", threads),
        ("--prepared", prepared),
    ):
        if value is not None:
            args += [flag, str(value)]
    return args


def launched_rank() -> int:
    """This process's rank in the MPI job it belongs to (0 outside ``mpirun``)."""
    return _launcher_value(RANK_VARIABLES, 0)


@contextmanager
def prepare_lock(out: Path) -> Iterator[None]:
    """Hold ``out/.prepare.lock`` (``flock``): the ranks of one job preparing the same model
    into ``out/prepare`` take turns, so the first prepares it and the others find it
    prepared."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".prepare.lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def exec_rank(args: list[str]) -> None:
    """Replace this process (one rank of an ``mpirun`` job) with ``tsph_mpi_run ARGS``
    (:func:`arguments`)."""
    exe = binary()
    os.execv(exe, [str(exe), *args])


def run_decomposed(
    case: Path | None,
    out: Path,
    ranks: int,
    *,
    spacing: float | None = None,
    t_end: float | None = None,
    threads: int | None = None,
    resume: bool = False,
) -> dict:
    """Run ``case`` on ``ranks`` MPI ranks into ``out`` (``mpirun`` as a child process; as
    root with ``--allow-run-as-root``, and ``--oversubscribe`` so that more ranks than cores
    start), or with ``resume`` continue the run in ``out`` from its ranks' checkpoints (on as
    many ranks as wrote them; ``case`` unused); returns summary.json. A failed job raises
    :class:`InputError` with its output."""
    import json

    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise InputError(
            "a run on several MPI ranks needs mpirun (Open MPI)",
            fix="bash scripts/setup.sh installs Open MPI",
        )
    cmd = [mpirun, "-np", str(ranks), "--oversubscribe"]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    prepared = None
    if resume:
        from tsunamisph.run.api import check_resumable

        check_resumable(out, ranks)
    elif case is not None:
        from tsunamisph.run.api import prepare_case

        # A case naming its prepare configuration: prepared here, once, before the ranks start.
        model = prepare_case(case, out, spacing=spacing, t_end=t_end)
        prepared = model.folder if model is not None else None
    cmd += [str(binary()), *arguments(case, out, spacing, t_end, threads, resume, prepared)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    summary = out / "summary.json"
    if done.returncode != 0 and not summary.is_file():
        raise InputError(
            f"the run of {case or out} on {ranks} ranks failed (exit code {done.returncode}): "
            + (done.stderr.strip() or done.stdout.strip())[-2000:],
            fix="see the message above",
        )
    return json.loads(summary.read_text())
