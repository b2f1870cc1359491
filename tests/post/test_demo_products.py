"""Hazard products of the tiny demo (`tsunamisph demo --tiny`): GeoTIFFs georeferenced in the
model CRS, maxima never below a snapshot, one building row per building."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import rasterio
from post_helpers import snapshot_depths

from tsunamisph.demo import run_demo

PRODUCTS = ("max_depth", "max_speed", "max_momentum_flux", "arrival_time", "inundated")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    result = run_demo(out, tiny=True, threads=2)
    assert result["status"] == "completed"
    return out, result


def test_geotiffs_have_the_model_crs_and_transform(demo):
    out, _ = demo
    info = json.loads((out / "prepare" / "model" / "model.json").read_text())
    land = json.loads((out / "prepare" / "model" / "land_grid.json").read_text())
    e0, n0 = info["origin"][:2]
    s = land["cell_size"]
    md = np.load(out / "run" / "hazard" / "max_depth.npy")
    for name in PRODUCTS:
        with rasterio.open(out / "run" / "post" / f"{name}.tif") as ds:
            assert ds.crs.to_string() == info["crs"]
            assert (ds.width, ds.height) == (land["nx"], land["ny"])
            t = ds.transform
            assert t.a == s and t.e == -s
            assert t.c == pytest.approx(land["origin"][0] + e0)
            assert t.f == pytest.approx(land["origin"][1] + land["ny"] * s + n0)
            band = ds.read(1)
        if name == "max_depth":
            np.testing.assert_allclose(np.flipud(band), md.astype(np.float32))
    # The land grid is terrain.tif's pixel grid.
    with (
        rasterio.open(out / "prepare" / "model" / "terrain.tif") as t,
        rasterio.open(out / "run" / "post" / "max_depth.tif") as m,
    ):
        assert t.transform.almost_equals(m.transform)
        assert (t.width, t.height) == (m.width, m.height)
    for name in PRODUCTS:
        assert (out / "run" / "post" / f"{name}.png").stat().st_size > 10_000


def test_max_depth_is_never_below_a_snapshot(demo):
    out, _ = demo
    model = out / "prepare" / "model"
    land = json.loads((model / "land_grid.json").read_text())
    ground = np.load(model / "ground.npy")
    dx = json.loads((model / "model.json").read_text())["spacing"]
    md = np.load(out / "run" / "hazard" / "max_depth.npy")
    snaps = sorted((out / "run" / "snapshots").glob("*.vtu"))
    assert len(snaps) >= 3
    wet = 0
    for s in snaps:
        d = snapshot_depths(s, ground, land["origin"], land["cell_size"], dx)
        assert np.all(md >= d - 1e-9), s.name
        wet = max(wet, int((d > 0.1).sum()))
    assert wet > 50


def test_one_building_row_per_building(demo):
    out, result = demo
    info = json.loads((out / "prepare" / "model" / "model.json").read_text())
    names = [b["name"] for b in info["bodies"] if b["kind"] == "building"]
    rows = list(csv.DictReader((out / "run" / "post" / "buildings.csv").open()))
    assert [r["name"] for r in rows] == names
    hit = [r for r in rows if r["max_horizontal_force_n"]]
    assert hit, "the demo's water reaches at least the seaward building"
    for r in hit:
        for c in ("max_pressure_pa", "t_max_pressure_s", "max_horizontal_force_n", "t_max_force_s"):
            assert math.isfinite(float(r[c]))
        assert float(r["max_horizontal_force_n"]) > 0
    gj = json.loads((out / "run" / "post" / "buildings.geojson").read_text())
    assert len(gj["features"]) == len(names)
    props = {f["properties"]["name"]: f["properties"] for f in gj["features"]}
    for r in hit:
        assert props[r["name"]]["max_horizontal_force_n"] == pytest.approx(
            float(r["max_horizontal_force_n"])
        )
    assert result["hazard_maps"] and result["buildings"]
