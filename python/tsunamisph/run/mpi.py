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

import os
import shutil
import subprocess
from pathlib import Path

from tsunamisph.errors import InputError

#: The environment variables by which an MPI launcher tells a process the job's size.
SIZE_VARIABLES = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE")
BUILD = "cargo build --release -p tsph-mpi --features mpi --bin tsph_mpi_run (scripts/setup.sh)"


def launched_ranks() -> int:
    """The number of ranks of the MPI job this process belongs to (1 outside ``mpirun``)."""
    for name in SIZE_VARIABLES:
        value = os.environ.get(name, "")
        if value.isdigit():
            return int(value)
    return 1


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
) -> list[str]:
    """``tsph_mpi_run``'s arguments: ``CASE --out DIR [...]``, or ``--resume DIR`` (the run
    folder's own case)."""
    args = ["--resume", str(out)] if resume else [str(case), "--out", str(out)]
    for flag, value in (("--spacing", spacing), ("--t-end", t_end), ("--threads", threads)):
        if value is not None:
            args += [flag, str(value)]
    return args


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
    if resume:
        from tsunamisph.run.api import check_resumable

        check_resumable(out, ranks)
    cmd += [str(binary()), *arguments(case, out, spacing, t_end, threads, resume)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    summary = out / "summary.json"
    if done.returncode != 0 and not summary.is_file():
        raise InputError(
            f"the run of {case or out} on {ranks} ranks failed (exit code {done.returncode}): "
            + (done.stderr.strip() or done.stdout.strip())[-2000:],
            fix="see the message above",
        )
    return json.loads(summary.read_text())
