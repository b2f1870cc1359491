"""``tsunamisph bench`` on a tiny 3D dam break: one JSON line with positive, consistent figures,
the same record in the ``--json`` file."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tsunamisph.bench import estimate_particles, parse_size, spacing_for, write_records

KEYS = {
    "particles",
    "n_fluid",
    "particle_steps_per_second",
    "ppe_iterations_mean",
    "dt_seconds",
    "bytes_per_particle",
    "threads",
    "time_split",
}
PHASES = {"neighbours", "operators", "assembly", "ppe"}


def test_parse_size() -> None:
    assert parse_size("2k") == 2000
    assert parse_size("1M") == 1_000_000
    assert parse_size("1.5m") == 1_500_000
    assert parse_size("250000") == 250_000


def test_spacing_matches_count() -> None:
    for n in (100_000, 1_000_000):
        got = sum(estimate_particles(spacing_for(n)))
        assert abs(got - n) < 0.05 * n


def test_write_records_is_one_json_line_per_record(tmp_path) -> None:
    path = tmp_path / "new" / "b.jsonl"
    write_records([{"a": 1}, {"a": 2.5, "b": [1, 2]}], path)
    assert [json.loads(x) for x in path.read_text().splitlines()] == [
        {"a": 1},
        {"a": 2.5, "b": [1, 2]},
    ]
    write_records([{"c": 3}], path)
    assert path.read_text() == '{"c": 3}\n'


def test_bench_tiny_case(tmp_path) -> None:
    out = tmp_path / "bench" / "2k.jsonl"
    cmd = [sys.executable, "-m", "tsunamisph", "bench", "--sizes", "2k", "--steps", "3"]
    done = subprocess.run([*cmd, "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    assert len(lines) == 1
    rec = json.loads(lines[0])
    assert [json.loads(x) for x in out.read_text().splitlines()] == [rec]
    assert (rec["size"], rec["steps"], rec["warmup"]) == ("2k", 3, 3)
    assert len(rec["solver_build"]["sha256"]) == 16
    assert rec.keys() >= KEYS
    assert rec["particles"] > rec["n_fluid"] > 0
    assert rec["particles"] == rec["n_fluid"] + rec["n_wall"]
    assert rec["threads"] == 2
    assert rec["steps_timed"] == 3
    for key in ("particle_steps_per_second", "ppe_iterations_mean", "dt_seconds"):
        assert rec[key] > 0, key
    assert rec["particle_steps_per_second"] == pytest.approx(
        rec["particles"] / rec["seconds_per_step"]
    )
    # Peak RSS includes the Python interpreter, so it is well above the solver's own arrays.
    assert rec["bytes_per_particle"] >= rec["bytes_per_particle_stepping"] > 100
    assert set(rec["time_split"]) == PHASES
    assert all(v >= 0 for v in rec["time_split"].values())
    assert sum(rec["time_split"].values()) == pytest.approx(1.0)
    assert 1e-5 < rec["dt_seconds"] < 1e-2
    assert "bench 2k" in done.stderr
