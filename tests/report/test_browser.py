"""The report in a real headless browser: Debian's Chromium (scripts/setup-browser.sh) driven by
Playwright. The page loads without a console error, its pictures decode, its tables sort and its
3D view draws the scene. scripts/test.sh sets TSUNAMISPH_REQUIRE_BROWSER=1, so there a missing
browser fails instead of skipping."""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from report_helpers import run_copy

from tsunamisph.report import write_report

#: Software WebGL (SwiftShader through ANGLE): the test machines have no GPU.
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
SETUP = "bash scripts/setup-browser.sh (Chromium from apt) and pip install -e '.[dev]'"


def _unavailable(reason: str) -> None:
    if os.environ.get("TSUNAMISPH_REQUIRE_BROWSER"):
        pytest.fail(f"{reason}: run {SETUP}")
    pytest.skip(f"{reason} ({SETUP})")


@pytest.fixture(scope="module")
def browser():
    chromium = shutil.which("chromium")
    if chromium is None:
        _unavailable("no chromium on the PATH")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _open(browser, path: Path):
    """A page on ``path`` with its console errors and uncaught exceptions collected."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.resolve().as_uri(), wait_until="load")
    return page, errors


def _column(page, table: str, index: int) -> list[str]:
    return page.eval_on_selector_all(
        f"#{table} tbody tr", f"rows => rows.map(r => r.cells[{index}].dataset.sort)"
    )


def test_demo_report_in_chromium(browser, tiny_demo):
    _, result = tiny_demo
    page, errors = _open(browser, Path(result["report"]))
    # The 3D view: a WebGL canvas on which the embedded glTF scene was drawn.
    page.wait_for_function("document.getElementById('scene-view').dataset.loaded === 'true'")
    assert page.locator("#scene-view canvas").count() == 1
    assert page.locator("#scene-status").is_hidden()
    assert page.locator("#scene-parts input").count() == 3  # water, terrain, buildings
    from PIL import Image

    shot = Image.open(io.BytesIO(page.locator("#scene-view").screenshot())).convert("RGB")
    pixels = np.asarray(shot, dtype=float).reshape(-1, 3)
    assert len(np.unique(pixels, axis=0)) > 100, "the scene is drawn, not an empty canvas"

    # Every picture decoded by the browser.
    sizes = page.eval_on_selector_all(
        "img", "imgs => imgs.map(i => [i.complete, i.naturalWidth, i.naturalHeight])"
    )
    assert len(sizes) >= 12, sizes  # 7 maps, 1 draped, 3 probe plots, 1 contour picture
    assert all(ok and w > 100 and h > 100 for ok, w, h in sizes), sizes

    # The tables: one row per building and per site; a click on a heading sorts by it.
    assert page.locator("#buildings-table tbody tr").count() == 3
    assert page.locator("#sites-table tbody tr").count() == 2
    assert page.locator("#facts tr").count() >= 10
    force = page.locator("#buildings-table th", has_text="force").first
    for descending in (False, True):
        force.click()
        values = [float(v) for v in _column(page, "buildings-table", 3) if v]
        assert values and values == sorted(values, reverse=descending)
        blanks = _column(page, "buildings-table", 3)
        assert blanks[: len(values)] == [v for v in blanks if v], "empty cells last"
    assert errors == [], errors
    page.close()


def test_page_without_post_and_render_in_chromium(browser, tiny_demo, tmp_path):
    out, _ = tiny_demo
    run = run_copy(out / "run", tmp_path / "run", ("post", "render"))
    page, errors = _open(browser, write_report(run))
    assert page.locator("[data-missing]").count() == 5
    assert page.locator("canvas").count() == 0
    assert page.locator("img").count() == 3  # the probe plots
    assert errors == [], errors
    page.close()
