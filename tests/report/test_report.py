"""``tsunamisph report DIR``: the tiny demo's page (every part there, nothing from outside), a
run folder with parts missing (stated on the page), bad folders (one clear error)."""

from __future__ import annotations

import base64
import csv
import json
from pathlib import Path

import pytest
from report_helpers import bare_run, parse, run_copy

from tsunamisph.report import write_report


def test_demo_ends_with_the_report(tiny_demo):
    out, result = tiny_demo
    page_path = Path(result["report"])
    assert page_path == out / "run" / "report.html"
    page = parse(page_path)
    # Self-contained: every src/href is a data URI or an anchor of the page.
    assert page.urls()
    assert all(u.startswith(("data:", "#")) for u in page.urls()), page.urls()
    assert not page.find("link")
    text = page_path.read_text(encoding="utf-8")
    assert "demo-merewether" in text

    # The hazard maps of post/ and the draped map of render/, the three probe kinds.
    images = [a["alt"] for a in page.find("img")]
    for name in ("Maximum inundation depth", "Maximum flow speed", "First time the depth"):
        assert any(alt.startswith(name) for alt in images), images
    assert any("on the terrain" in alt for alt in images), images
    for kind in ("Pressure at the", "Water depth at the", "Horizontal force"):
        assert any(alt.startswith(kind) for alt in images), images
    assert all(a["src"].startswith("data:image/png;base64,") for a in page.find("img"))

    # One table row per building and per site, the facts, the embedded scene.
    with (out / "run" / "post" / "buildings.csv").open() as f:
        n_buildings = len(list(csv.DictReader(f)))
    assert text.count("<tr>") >= n_buildings + 2 + 10
    assert page.find("table", id="buildings-table") and page.find("table", id="sites-table")
    assert "shore" in text and "inland" in text
    glb = (out / "run" / "render" / "scene").glob("*.glb")
    assert base64.b64encode(next(glb).read_bytes()).decode() in text
    assert page.find("script", id="scene-data")
    assert not page.missing(), "every part is there"


def test_missing_parts_are_stated(tiny_demo, tmp_path, run_cli):
    out, _ = tiny_demo
    run = run_copy(out / "run", tmp_path / "run", ("post", "render"))
    r = run_cli("report", run)
    assert r.returncode == 0, r.stderr
    assert str(run / "report.html") in r.stdout
    page = parse(run / "report.html")
    assert page.missing() == {"maps", "buildings", "sites", "scene", "pictures"}
    text = (run / "report.html").read_text()
    assert f"tsunamisph post {run}" in text
    assert f"tsunamisph render {run}" in text
    assert "TSPH_THREE" not in text, "no 3D viewer without a scene"
    assert "Pressure at the pressure probes" in text, "probes.csv is still there"


def test_a_bare_run_folder(tmp_path):
    run = bare_run(tmp_path / "bare", status="stalled")
    page_path = write_report(run, tmp_path / "elsewhere" / "bare.html")
    assert page_path.is_file() and not (run / "report.html").exists()
    assert not list(page_path.parent.glob(".*tmp*")), "written atomically"
    text = page_path.read_text()
    assert "the run ended with status &#39;stalled&#39;: the time step collapsed" in text
    assert "The case has no [model]" in text
    assert "The case has no probes" in text
    assert "1 min 15 s" in text


def _one_line_error(r) -> str:
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    return lines[0]


def test_not_a_run_folder(tmp_path, run_cli, tiny_demo):
    msg = _one_line_error(run_cli("report", tmp_path))
    assert str(tmp_path) in msg and "no summary.json" in msg and "tsunamisph run" in msg
    # The demo's output folder: the fix names the run folder inside it.
    out, _ = tiny_demo
    msg = _one_line_error(run_cli("report", out))
    assert f"(fix: tsunamisph report {out / 'run'})" in msg
    msg = _one_line_error(run_cli("report", tmp_path / "nope"))
    assert "does not exist" in msg


@pytest.mark.parametrize("content", ["{not json", json.dumps({"case": "x"})])
def test_broken_summary(tmp_path, run_cli, content):
    (tmp_path / "summary.json").write_text(content)
    msg = _one_line_error(run_cli("report", tmp_path))
    assert str(tmp_path / "summary.json") in msg
