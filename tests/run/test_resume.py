"""Kill a run with SIGKILL after a checkpoint, resume it, and get exactly the uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from run_helpers import (
    DAM_BREAK,
    DETERMINISTIC_KEYS,
    read_pvd,
    read_snapshot,
    read_summary,
    with_sections,
    write_case,
)

# 800 fluid particles, about 130 steps: a few seconds, time enough to kill it mid-way.
ARGS = ["--spacing", "0.0073", "--t-end", "0.1", "--threads", "1"]


def start(case, out, log):
    return subprocess.Popen(
        [sys.executable, "-m", "tsunamisph", "run", str(case), "--out", str(out), *ARGS],
        stdout=subprocess.DEVNULL,
        stderr=log,
        env={**os.environ, "COLUMNS": "1000"},
    )


def test_resume_after_sigkill_is_identical(run_cli, tmp_path):
    text = with_sections(DAM_BREAK.read_text(), "[run]\ncheckpoint_every_steps = 5")
    case = write_case(tmp_path, text)

    killed = tmp_path / "killed"
    with (tmp_path / "killed.log").open("w") as log:
        proc = start(case, killed, log)
        try:
            ckpt = killed / "checkpoints" / "latest.ckpt"
            # Past the first checkpoint and the second snapshot (t = 0.04 s of 0.1 s), so that
            # the kill lands between checkpoints with outputs written after the last one.
            deadline = time.monotonic() + 60
            while not (ckpt.is_file() and (killed / "snapshots" / "snap_000002.vtu").is_file()):
                assert proc.poll() is None, (tmp_path / "killed.log").read_text()
                assert time.monotonic() < deadline, "no checkpoint after 60 s"
                time.sleep(0.005)
            assert proc.poll() is None, "the run finished before it could be killed"
            proc.send_signal(signal.SIGKILL)
        finally:
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "summary.json").exists(), "the run completed before the kill"
    assert ckpt.is_file()

    r = run_cli("run", "--resume", killed, "--threads", "1")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr

    full = tmp_path / "full"
    r = run_cli("run", case, "--out", full, *ARGS)
    assert r.returncode == 0, r.stderr

    a, b = read_summary(full), read_summary(killed)
    assert b["status"] == "completed"
    assert {k: b[k] for k in DETERMINISTIC_KEYS} == {k: a[k] for k in DETERMINISTIC_KEYS}
    assert (killed / "probes.csv").read_text() == (full / "probes.csv").read_text()
    assert (killed / "steps.csv").read_text() == (full / "steps.csv").read_text()
    entries = read_pvd(full)
    assert read_pvd(killed) == entries
    last = entries[-1][1]
    assert (killed / last).read_bytes() == (full / last).read_bytes(), "final snapshot differs"
    for _, name in entries:
        assert (killed / name).read_bytes() == (full / name).read_bytes(), name
    mesh = read_snapshot(killed / last)
    assert mesh.field_data["TIME"][0] == pytest.approx(a["simulated_seconds"])


def test_resume_without_checkpoint_is_refused(run_cli, tmp_path):
    r = run_cli("run", "--resume", tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "there is no checkpoint to resume from" in " ".join(r.stderr.split())
