"""Inflow boundaries through the CLI: a bad hydrograph is refused with one message naming the
inlet, the field and the fix (exit 2, nothing run). The solver-side checks (steady channel, mass
balance, every bad-input message) are in crates/tsph-run/tests/inflow.rs."""

from __future__ import annotations

from run_helpers import CASES, write_case

CHANNEL = (CASES / "channel_2d.toml").read_text()


def one_line(text: str) -> str:
    return " ".join(text.split())


def test_unsorted_hydrograph_is_refused_with_one_clear_message(run_cli, tmp_path):
    (tmp_path / "channel_2d_hydrograph.csv").write_text(
        "time,eta,u\n0,0.1,1.5\n1.0,0.1,1.5\n0.5,0.1,1.5\n2.0,0.1,1.5\n"
    )
    case = write_case(tmp_path, CHANNEL)
    out = tmp_path / "out"
    r = run_cli("run", case, "--out", out)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr, r.stderr
    assert not (out / "summary.json").exists()
    text = one_line(r.stderr)
    assert text.count("error:") == 1, text
    expected = (
        f"error: {case}: inlet[0] (upstream).hydrograph: hydrograph times must increase "
        "strictly: row 3 has time 0.5 after 1"
    )
    assert expected in text, text
    assert "sort the rows by time" in text, text
