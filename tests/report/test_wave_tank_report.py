"""A wave-tank run on the page: the maximum run-up of summary.json among the facts and the
surface-elevation gauges in a plot of their own (not among "Other probes.csv columns")."""

from __future__ import annotations

from pathlib import Path

from tsunamisph.report.facts import run_facts
from tsunamisph.report.plots import _series
from tsunamisph.report.runfolder import RunFolder


def _run(root: Path, summary: dict) -> RunFolder:
    root.mkdir(parents=True, exist_ok=True)
    (root / "probes.csv").write_text("time,eta_toe,p_bed\n0.0,0.0,100.0\n0.1,0.02,120.0\n")
    case = {
        "probe": [
            {"type": "surface_elevation", "name": "eta_toe", "position": [2.9775]},
            {"type": "pressure", "name": "p_bed", "position": [2.9775, -0.15]},
        ]
    }
    return RunFolder(root=root, summary=summary, case=case, model_dir=None, model=None)


def test_the_run_up_is_a_fact_and_the_gauges_have_their_plot(tmp_path):
    run = _run(
        tmp_path / "a", {"dimension": 2, "max_runup": 0.0412, "max_runup_at": [-0.8, 0.0412]}
    )
    facts = {f.label: f.value for f in run_facts(run)}
    assert facts["maximum run-up"] == "0.0412 m above still water at (-0.800, 0.041) m"
    _, series = _series(run)
    by_title = {s.title: s for s in series}
    eta = by_title["Surface elevation at the surface-elevation gauges"]
    assert list(eta.lines) == ["eta_toe"]
    assert eta.lines["eta_toe"].tolist() == [0.0, 0.02]
    assert "Other probes.csv columns" not in by_title
    # Without a bed (max_runup null) there is no run-up fact.
    run = _run(tmp_path / "b", {"dimension": 2, "max_runup": None, "max_runup_at": None})
    assert "maximum run-up" not in {f.label for f in run_facts(run)}
