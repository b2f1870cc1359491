"""``mpirun -np N tsunamisph run``: the checks before a rank becomes ``tsph_mpi_run``, and a
2-rank run against one rank (tsunamisph.run.mpi; docs/scaling.md)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from run_helpers import CASES, DAM_BREAK, ROOT, write_case

from tsunamisph.run import mpi


def as_rank(*args: str | Path, **env: str) -> subprocess.CompletedProcess:
    """``tsunamisph ARGS`` as if it were one of the 2 ranks of an ``mpirun`` job."""
    return subprocess.run(
        [sys.executable, "-m", "tsunamisph", *map(str, args)],
        cwd=ROOT,
        env={**os.environ, "COLUMNS": "1000", "OMPI_COMM_WORLD_SIZE": "2", **env},
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_job_size_is_read_from_the_launcher(monkeypatch):
    for name in mpi.SIZE_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    assert mpi.launched_ranks() == 1
    monkeypatch.setenv("PMI_SIZE", "4")
    assert mpi.launched_ranks() == 4


def test_resume_is_refused_on_another_number_of_ranks_than_wrote_the_checkpoints(tmp_path):
    r = as_rank("run", "--resume", tmp_path)
    assert r.returncode == 2, r.stderr
    assert "no checkpoint to resume from" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "latest.ckpt").write_bytes(b"")
    r = as_rank("run", "--resume", tmp_path, TSPH_MPI_RUN=str(tmp_path / "none"))
    assert r.returncode == 2, r.stderr
    assert "written by 1 rank(s) and is resumed on 2" in r.stderr, r.stderr
    assert f"tsunamisph run --resume {tmp_path}" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "checkpoints" / "latest.ckpt").unlink()
    (tmp_path / "checkpoints" / "latest.rank0of2.ckpt").write_bytes(b"")
    r = subprocess.run(
        [sys.executable, "-m", "tsunamisph", "run", "--resume", str(tmp_path)],
        cwd=ROOT,
        env={**os.environ, "COLUMNS": "1000"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    assert f"mpirun -np 2 tsunamisph run --resume {tmp_path}" in r.stderr, r.stderr


def test_a_rank_checks_the_case_before_it_becomes_the_mpi_run(tmp_path):
    case = write_case(tmp_path, DAM_BREAK.read_text().replace("spacing = 0.00365", "spacing = -1"))
    r = as_rank("run", case, "--out", tmp_path / "out", TSPH_MPI_RUN=str(tmp_path / "none"))
    assert r.returncode == 2, r.stderr
    assert "spacing" in r.stderr and "positive" in r.stderr
    assert "not built" not in r.stderr


def test_a_missing_mpi_program_is_named_with_the_fix(tmp_path):
    r = as_rank("run", DAM_BREAK, "--out", tmp_path / "out", TSPH_MPI_RUN=str(tmp_path / "none"))
    assert r.returncode == 2, r.stderr
    assert "not built" in r.stderr and "cargo build --release -p tsph-mpi" in r.stderr


@pytest.mark.skipif(
    shutil.which("mpirun") is None or not (ROOT / "target/release/tsph_mpi_run").is_file(),
    reason="Open MPI or tsph_mpi_run not built (scripts/setup.sh, scripts/test-mpi.sh)",
)
def test_two_ranks_write_the_one_rank_tables(tmp_path):
    from tsunamisph.run import run

    text = (CASES / "still_water_3d.toml").read_text()
    case = write_case(tmp_path, text + '\n[numerics]\nppe_preconditioner = "jacobi"\n')
    one = run(case, tmp_path / "one", t_end=0.03, threads=1)
    two = mpi.run_decomposed(case, tmp_path / "two", 2, t_end=0.03, threads=1)
    assert two["status"] == "completed" and two["steps"] == one["steps"]
    for table in ("steps.csv", "probes.csv"):
        assert (tmp_path / "one" / table).read_text() == (tmp_path / "two" / table).read_text()
    assert (tmp_path / "two" / "snapshots" / "snap_000000.pvtu").is_file()
    # Resumed on 2 ranks from their checkpoints (the finished run: the same tables again).
    again = mpi.run_decomposed(None, tmp_path / "two", 2, threads=1, resume=True)
    assert again["status"] == "completed" and again["steps"] == two["steps"]
    steps = [(tmp_path / run / "steps.csv").read_text() for run in ("one", "two")]
    assert steps[0] == steps[1]


@pytest.mark.skipif(
    shutil.which("mpirun") is None or not (ROOT / "target/release/tsph_mpi_run").is_file(),
    reason="Open MPI or tsph_mpi_run not built (scripts/setup.sh, scripts/test-mpi.sh)",
)
def test_two_ranks_prepare_a_named_configuration_once_and_run_on_it(tmp_path):
    """`mpirun -np 2 tsunamisph run` of a case naming its prepare configuration: one rank
    prepares it into out/prepare (the other waits for the lock and reuses it), both become the
    2-rank run on that folder."""
    import tomllib

    from test_prepare_from_case import CASE, CONFIG, write_dem

    write_dem(tmp_path / "lab.asc")
    (tmp_path / "prepare_lab.toml").write_text(CONFIG)
    case = tmp_path / "case.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    cmd = ["mpirun", "-np", "2", "--oversubscribe"]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    cmd += [sys.executable, "-m", "tsunamisph", "run", str(case), "--out", str(out)]
    r = subprocess.run(
        [*cmd, "--threads", "1"], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr + r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] >= 2
    assert (out / "prepare" / "prepare_key.json").is_file()
    stored = tomllib.loads((out / "case.toml").read_text())["model"]
    assert stored["path"] == str((out / "prepare").resolve())
    assert "Traceback" not in r.stderr
