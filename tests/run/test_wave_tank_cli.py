"""The wave-tank example through the CLI for a few steps: the run-up is printed and written,
the surface-elevation gauges are columns of probes.csv. The solver-side checks (bed walls, the
solitary wave, bad input, the run-up over a resume) are in crates/tsph-run/tests/wave_tank.rs."""

from __future__ import annotations

import csv
import json

from run_helpers import CASES


def test_a_few_steps_of_the_solitary_wave_case(run_cli, tmp_path):
    out = tmp_path / "out"
    r = run_cli("run", CASES / "solitary_runup_2d.toml", "--out", out, "--t-end", "0.003")
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    runup, at = summary["max_runup"], summary["max_runup_at"]
    # Still water at the shore (the wave is 3.7 m off): within a spacing below the shoreline.
    assert -summary["spacing"] < runup < 0 and len(at) == 2, summary
    assert f"maximum run-up {runup:.4f} m above still water" in " ".join(
        (r.stdout + r.stderr).split()
    )
    with (out / "probes.csv").open() as f:
        header = next(csv.reader(f))
    assert header == ["time", "eta_x0", "eta_toe", "eta_shore", "eta_beach"]
