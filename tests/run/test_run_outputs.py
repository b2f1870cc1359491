"""`tsunamisph run` on a coarse dam break: exit status, summary, probes, snapshots, checkpoints,
and the Python API returning the same summary."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from run_helpers import (
    COARSE,
    DAM_BREAK,
    DETERMINISTIC_KEYS,
    POINT_ARRAYS,
    STILL_WATER,
    SUMMARY_KEYS,
    read_csv,
    read_pvd,
    read_snapshot,
    read_summary,
    write_case,
)

T_END = 0.1


@pytest.fixture(scope="module")
def dam_break_run(run_cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("dam_break") / "out"
    r = run_cli(
        "run", DAM_BREAK, "--out", out, "--spacing", COARSE, "--t-end", T_END, "--threads", "1"
    )
    return r, out


def test_cli_run_exits_0_and_writes_the_summary(dam_break_run):
    r, out = dam_break_run
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert "completed" in r.stderr
    summary = read_summary(out)
    assert summary.keys() >= SUMMARY_KEYS, f"missing: {SUMMARY_KEYS - summary.keys()}"
    assert summary["status"] == "completed"
    assert summary["dimension"] == 2
    assert summary["spacing"] == COARSE
    # 0.146 x 0.292 m column at 0.0146 m: 10 x 20 particles.
    assert summary["n_fluid"] == 200
    assert summary["n_wall"] > 0
    assert summary["steps"] > 0
    assert summary["simulated_seconds"] == pytest.approx(T_END, abs=0.01)
    assert summary["simulated_seconds"] >= T_END * (1 - 1e-9)
    assert summary["wall_clock_seconds"] > 0
    assert summary["particle_steps_per_second"] == pytest.approx(
        (summary["n_fluid"] + summary["n_wall"]) * summary["steps"] / summary["wall_clock_seconds"]
    )
    assert 1 <= summary["ppe_iterations_mean"] <= summary["ppe_iterations_max"]
    assert summary["peak_memory_bytes"] > 0
    assert abs(summary["volume_drift"]) < 0.05
    assert summary["threads"] == 1


def test_case_toml_has_the_overrides(dam_break_run):
    _, out = dam_break_run
    case = tomllib.loads((out / "case.toml").read_text())
    assert case["spacing"] == COARSE
    assert case["end_time"] == T_END
    assert case["name"] == "dam_break_2d"


def test_probes_csv_has_time_and_one_column_per_probe(dam_break_run):
    _, out = dam_break_run
    header, rows = read_csv(out / "probes.csv")
    assert header == ["time", "p_right_wall", "h_column"]
    summary = read_summary(out)
    # t = 0 and one row per step.
    assert len(rows) == summary["steps"] + 1
    time = rows[:, 0]
    assert time[0] == 0.0 and np.all(np.diff(time) > 0)
    assert time[-1] == pytest.approx(summary["simulated_seconds"])
    assert np.all(np.isfinite(rows))
    # The column (0.292 m high) starts near full height and falls as it collapses.
    assert rows[0, 2] == pytest.approx(0.292, abs=COARSE)
    assert rows[-1, 2] < rows[0, 2]


def test_pvd_lists_snapshots_with_their_times(dam_break_run):
    _, out = dam_break_run
    entries = read_pvd(out)
    times = [t for t, _ in entries]
    # output_interval 0.02 s over 0.1 s: t = 0 plus five snapshots.
    assert len(entries) == 6
    assert times[0] == 0.0 and all(b > a for a, b in zip(times, times[1:], strict=False))
    assert times[-1] == pytest.approx(read_summary(out)["simulated_seconds"])
    for k, (_, name) in enumerate(entries):
        assert name == f"snapshots/snap_{k:06d}.vtu"
        assert (out / name).is_file()


def test_snapshots_have_the_point_arrays_and_time(dam_break_run):
    _, out = dam_break_run
    summary = read_summary(out)
    for t, name in read_pvd(out):
        mesh = read_snapshot(out / name)
        n = len(mesh.points)
        assert n == summary["n_fluid"] + summary["n_wall"]
        assert np.all(mesh.points[:, 1] == 0.0), "2D cases live in the x-z plane"
        for array, (dtype, components) in POINT_ARRAYS.items():
            assert array in mesh.point_data, f"{name} lacks point array {array}"
            values = mesh.point_data[array]
            assert values.dtype == dtype, (array, values.dtype)
            assert values.reshape(n, -1).shape[1] == components, array
        assert mesh.field_data["TIME"][0] == pytest.approx(t, rel=1e-12, abs=1e-15)
        assert "STEP" in mesh.field_data
        kind = mesh.point_data["kind"].ravel()
        body = mesh.point_data["body"].ravel()
        assert np.count_nonzero(kind == 0) == summary["n_fluid"]
        assert np.all(body[kind == 0] == -1) and np.all(body[kind == 1] >= 0)
        ids = mesh.point_data["id"].ravel()
        assert len(np.unique(ids)) == n
        assert set(np.unique(mesh.point_data["free_surface"])) <= {0, 1}
        assert np.all(mesh.point_data["density"] > 0)
    last = read_snapshot(out / read_pvd(out)[-1][1])
    assert last.field_data["STEP"][0] == summary["steps"]


def test_checkpoint_and_steps_table_exist(dam_break_run):
    _, out = dam_break_run
    assert (out / "checkpoints" / "latest.ckpt").is_file()
    assert (out / "checkpoints" / "latest.ckpt").stat().st_size > 0
    header, rows = read_csv(out / "steps.csv")
    assert header[:4] == ["step", "time", "dt", "dt_limit"]
    assert len(rows) == read_summary(out)["steps"]
    # Adaptive steps: CFL, force, viscous, dt_max or the landing on the end time (codes 1-5).
    assert set(rows[:, 3]) <= {1.0, 2.0, 3.0, 4.0, 5.0}


def test_force_probe_columns(run_cli, tmp_path):
    text = DAM_BREAK.read_text() + (
        '\n[[obstacle]]\nname = "block"\nmin = [0.4, 0.0]\nmax = [0.45, 0.05]\n\n'
        '[[probe]]\ntype = "force"\nname = "f_block"\nbody = "block"\n'
    )
    case = write_case(tmp_path, text)
    out = tmp_path / "out"
    r = run_cli("run", case, "--out", out, "--spacing", COARSE, "--t-end", 0.01, "--threads", "1")
    assert r.returncode == 0, r.stderr
    header, _ = read_csv(out / "probes.csv")
    assert header == ["time", "p_right_wall", "h_column", "f_block_fx", "f_block_fy", "f_block_fz"]


def test_python_api_returns_the_same_summary(dam_break_run, tmp_path):
    from tsunamisph.run import run

    _, cli_out = dam_break_run
    out = tmp_path / "api"
    summary = run(DAM_BREAK, out, spacing=COARSE, t_end=T_END, threads=1)
    assert summary == read_summary(out)
    assert summary.keys() >= SUMMARY_KEYS
    cli = read_summary(cli_out)
    assert {k: summary[k] for k in DETERMINISTIC_KEYS} == {k: cli[k] for k in DETERMINISTIC_KEYS}
    assert (out / "probes.csv").read_bytes() == (cli_out / "probes.csv").read_bytes()


def test_python_api_progress_can_stop_the_run(tmp_path):
    from tsunamisph.run import run

    seen = []

    def progress(info: dict) -> bool:
        seen.append(info)
        return info["step"] < 3

    out = tmp_path / "stopped"
    summary = run(STILL_WATER, out, spacing=0.05, t_end=0.5, threads=1, progress=progress)
    assert summary["status"] == "interrupted"
    assert summary["steps"] == 3
    assert f"--resume {out}" in summary["message"]
    assert (out / "checkpoints" / "latest.ckpt").is_file()
    assert [info["step"] for info in seen] == [1, 2, 3]
    assert {"time", "end_time", "step", "dt", "ppe_iterations", "n_fluid"} <= seen[0].keys()
    assert seen[0]["end_time"] == 0.5
    assert json.loads((out / "summary.json").read_text()) == summary
