"""``tsunamisph demo --tiny``: prepare -> run -> render on the bundled clip, checked for content."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("tsunamisph._core")
pytest.importorskip("rasterio")


def _fluid_x(vtu: Path) -> np.ndarray:
    import meshio

    m = meshio.read(vtu)
    kind = np.asarray(m.point_data["kind"]).ravel()
    return m.points[kind == 0, 0]


def test_demo_tiny(run_cli, tmp_path: Path) -> None:
    out = tmp_path / "demo"
    r = run_cli("demo", "--tiny", "--out", out, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert str(out / "run") in r.stdout.replace("\n", "")

    # prepare output
    model = json.loads((out / "prepare" / "model" / "model.json").read_text())
    assert model["n_boundary"] > 0 and model["n_fluid"] > 0

    # the run case references the prepared model, spacing from the prepare configuration
    case = tomllib.loads((out / "run" / "case.toml").read_text())
    assert Path(case["model"]["path"]) == (out / "prepare").resolve()
    assert case["spacing"] == model["spacing"]
    assert any(p["type"] == "pressure" for p in case.get("probe", []))

    summary = json.loads((out / "run" / "summary.json").read_text())
    assert summary["status"] == "completed", summary["message"]
    assert summary["n_fluid"] > 0 and summary["n_wall"] >= model["n_boundary"]
    assert summary["steps"] > 0

    # the water moved inland (the sea is on the east, +x, side; the block flows towards -x)
    snaps = sorted((out / "run" / "snapshots").glob("snap_*.vtu"))
    assert len(snaps) >= 2
    x0, x1 = _fluid_x(snaps[0]), _fluid_x(snaps[-1])
    assert x1.mean() < x0.mean() - 0.25 * model["spacing"], (x0.mean(), x1.mean())
    assert x1.min() < x0.min(), (x0.min(), x1.min())

    probes = (out / "run" / "probes.csv").read_text().splitlines()
    assert len(probes) > 2

    # one pressure-contour picture, not blank
    pictures = sorted((out / "run" / "render").rglob("*.png"))
    assert pictures, list((out / "run").rglob("*"))
    from PIL import Image

    img = np.asarray(Image.open(pictures[0]).convert("RGB"), dtype=float)
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 10.0  # not a single colour
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50
