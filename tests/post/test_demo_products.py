"""Hazard products of the tiny demo (`tsunamisph demo --tiny`): GeoTIFFs georeferenced in the
model CRS, raw maxima never below a snapshot and the filtered ones never above the raw, one
building row per building with the filtered, raw and FEMA P-646 loads."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import rasterio
from post_helpers import snapshot_depths

from tsunamisph.post.buildings import COLUMNS

PRODUCTS = (
    "max_depth",
    "max_speed",
    "max_momentum_flux",
    "arrival_time",
    "inundated",
    "max_depth_raw",
    "max_momentum_flux_raw",
)


@pytest.fixture(scope="module")
def demo(tiny_demo):
    return tiny_demo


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
    raw = np.load(out / "run" / "hazard" / "max_depth_raw.npy")
    md = np.load(out / "run" / "hazard" / "max_depth.npy")
    snaps = sorted((out / "run" / "snapshots").glob("*.vtu"))
    assert len(snaps) >= 3
    wet = 0
    for s in snaps:
        d = snapshot_depths(s, ground, land["origin"], land["cell_size"], dx)
        assert np.all(raw >= d - 1e-9), s.name
        wet = max(wet, int((d > 0.1).sum()))
    assert wet > 50
    assert np.all(md <= raw + 1e-12)
    assert (md > 0.1).sum() > 50


def _num(v: str) -> float:
    return float(v) if v != "" else math.nan


def test_one_building_row_per_building(demo):
    out, result = demo
    info = json.loads((out / "prepare" / "model" / "model.json").read_text())
    names = [b["name"] for b in info["bodies"] if b["kind"] == "building"]
    with (out / "run" / "post" / "buildings.csv").open() as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == ["body", "name", *COLUMNS]
        rows = list(reader)
    assert [r["name"] for r in rows] == names
    hit = [r for r in rows if r["max_force_kn"]]
    assert hit, "the demo's water reaches at least the seaward building"
    for r in hit:
        v = {c: _num(r[c]) for c in COLUMNS}
        for c in (
            "max_pressure_kpa",
            "t_max_pressure_s",
            "max_force_kn",
            "t_max_force_s",
            "max_pressure_raw_kpa",
            "t_max_pressure_raw_s",
            "max_force_raw_kn",
            "t_max_force_raw_s",
            "max_pressure_patch_kpa",
        ):
            assert math.isfinite(v[c]), (r["name"], c)
        # Filtered loads: positive, never above the raw single-step maxima; the patch mean of
        # single steps lies between them.
        assert 0 < v["max_force_kn"] <= v["max_force_raw_kn"]
        assert 0 < v["max_pressure_kpa"] <= v["max_pressure_patch_kpa"] <= v["max_pressure_raw_kpa"]
        assert v["patch_side_m"] >= 2 * info["spacing"] - 1e-12
        # Where the estimate exists, it is the larger of 1.5 F_d and F_h of its face.
        if math.isfinite(v["fema_force_kn"]):
            assert v["fema_impulsive_kn"] == pytest.approx(1.5 * v["fema_hydrodynamic_kn"])
            assert v["fema_force_kn"] == pytest.approx(
                max(v["fema_impulsive_kn"], v["fema_hydrostatic_kn"])
            )
            assert v["force_over_fema"] == pytest.approx(v["max_force_kn"] / v["fema_force_kn"])
            assert v["fema_width_m"] > 0 and v["fema_depth_m"] > 0
    assert any(r["fema_force_kn"] for r in hit), "the water in front of a hit building"
    gj = json.loads((out / "run" / "post" / "buildings.geojson").read_text())
    assert len(gj["features"]) == len(names)
    props = {f["properties"]["name"]: f["properties"] for f in gj["features"]}
    for r in hit:
        for c in ("max_force_kn", "max_pressure_kpa", "max_force_raw_kn", "fema_force_kn"):
            want = _num(r[c])
            if math.isfinite(want):
                assert props[r["name"]][c] == pytest.approx(want)
    assert result["hazard_maps"] and result["buildings"]
