"""``tsunamisph bench`` on a tiny 3D dam break: one JSON line with positive, consistent figures,
the same record in the ``--json`` file; ``--case column`` at a coarse spacing, a few steps."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tsunamisph.bench import (
    COLUMN_REFERENCE,
    COLUMN_TARGET,
    DT_LIMITS,
    case_report,
    estimate_particles,
    parse_size,
    parse_spacings,
    spacing_for,
    write_records,
)
from tsunamisph.errors import InputError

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
    assert rec["fluid_particle_steps_per_second"] == pytest.approx(
        rec["n_fluid"] / rec["seconds_per_step"]
    )
    assert set(rec["dt_limit_share"]) == set(DT_LIMITS.values())
    assert sum(rec["dt_limit_share"].values()) == pytest.approx(1.0)
    # Peak RSS includes the Python interpreter, so it is well above the solver's own arrays.
    assert rec["bytes_per_particle"] >= rec["bytes_per_particle_stepping"] > 100
    assert set(rec["time_split"]) == PHASES
    assert all(v >= 0 for v in rec["time_split"].values())
    assert sum(rec["time_split"].values()) == pytest.approx(1.0)
    assert 1e-5 < rec["dt_seconds"] < 1e-2
    assert "bench 2k" in done.stderr
    fluid = f"{rec['fluid_particle_steps_per_second'] / 1e6:.3f} M fluid"
    assert any(fluid in line and "particle-steps/s" in line for line in done.stderr.splitlines())


def test_parse_spacings() -> None:
    assert parse_spacings("0.015, 0.010") == [0.015, 0.01]
    for bad in ("0.015,x", "-0.01", "", "nan"):
        with pytest.raises(InputError, match="--spacings"):
            parse_spacings(bad)


def test_case_options_are_checked(run_cli) -> None:
    for args, field in [
        (["--case", "no_such_case"], "--case"),
        (["--case", "column", "--spacings", "0"], "--spacings"),
        (["--case", "column", "--spacings", ""], "--spacings"),
        (["--case", "column", "--t-end", "-1"], "--t-end"),
        (["--case", "column", "--steps", "3"], "--steps"),
        (["--spacings", "0.05"], "--spacings"),
    ]:
        done = run_cli("bench", *args)
        assert done.returncode == 2, args
        assert field in done.stderr, (args, done.stderr)


def test_bench_column_case(run_cli, tmp_path) -> None:
    out = tmp_path / "column.jsonl"
    spacing, t_end = 0.05, 0.02
    done = run_cli(
        "bench", "--case", "column", "--spacings", spacing, "--t-end", t_end, "--json", out
    )
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    assert len(lines) == 1
    rec = json.loads(lines[0])
    assert [json.loads(x) for x in out.read_text().splitlines()] == [rec]
    assert (rec["case"], rec["spacing"], rec["threads"]) == ("column", spacing, 2)
    assert rec["case_file"].endswith("cases/dam_break_column_3d.toml")
    assert rec["t_end"] == pytest.approx(t_end)
    assert rec["n_fluid"] > 0 and rec["n_wall"] > 0
    assert rec["steps"] >= 2
    assert rec["dt_mean"] == pytest.approx(t_end / rec["steps"])
    assert rec["ppe_iterations_mean"] > 0
    assert 0 < rec["stepping_seconds"] < rec["whole_run_seconds"]
    assert rec["wall_seconds_per_simulated_second"] == pytest.approx(
        rec["whole_run_seconds"] / t_end
    )
    assert rec["stepping_seconds_per_simulated_second"] == pytest.approx(
        rec["stepping_seconds"] / t_end
    )
    # No fluid particle leaves in a few steps, so every step has n_fluid fluid particles.
    assert rec["n_fluid_end"] == rec["n_fluid"]
    steps_per_s = rec["steps"] / rec["stepping_seconds"]
    assert rec["fluid_particle_steps_per_second"] == pytest.approx(rec["n_fluid"] * steps_per_s)
    assert rec["particle_steps_per_second"] == pytest.approx(
        (rec["n_fluid"] + rec["n_wall"]) * steps_per_s
    )
    share = rec["dt_limit_share"]
    assert set(share) == set(DT_LIMITS.values())
    assert sum(share.values()) == pytest.approx(1.0)
    assert share["fixed"] == 0.0
    text = done.stderr
    assert f"{rec['n_fluid']:,} fluid + {rec['n_wall']:,} wall particles" in text
    assert f"{rec['steps']} steps" in text
    assert f"PPE {rec['ppe_iterations_mean']:.1f} it" in text
    assert f"{rec['wall_seconds_per_simulated_second']:.1f} whole run" in text
    assert f"{rec['stepping_seconds_per_simulated_second']:.1f} stepping" in text
    assert f"{rec['fluid_particle_steps_per_second'] / 1e6:.3f} M fluid" in text
    assert f"{rec['particle_steps_per_second'] / 1e6:.3f} M total" in text
    assert "dt set by:" in text
    # No reference figures at this spacing.
    assert "reference" not in text


def test_case_report_shows_the_reference_figures() -> None:
    rec = {
        "case": "column",
        "spacing": 0.015,
        "t_end": 0.5,
        "n_fluid": 24_300,
        "n_wall": 44_517,
        "steps": 600,
        "dt_mean": 0.5 / 600,
        "ppe_iterations_mean": 6.5,
        "wall_seconds_per_simulated_second": 171.0,
        "stepping_seconds_per_simulated_second": 165.0,
        "set_up_seconds": 3.0,
        "fluid_particle_steps_per_second": 1.7e5,
        "particle_steps_per_second": 5.0e5,
        "dt_limit_share": {**dict.fromkeys(DT_LIMITS.values(), 0.0), "cfl": 0.25, "force": 0.75},
    }
    for spacing in COLUMN_REFERENCE:
        text = case_report({**rec, "spacing": spacing})
        for solver, lo, hi, _ in COLUMN_REFERENCE[spacing]:
            figure = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
            assert f"{solver}: {figure}" in text
        assert f"target: <= {COLUMN_TARGET[spacing]:g}" in text
        assert "dt set by: CFL 25 %, force 75 %" in text
    assert "reference" not in case_report({**rec, "case": "other"})
