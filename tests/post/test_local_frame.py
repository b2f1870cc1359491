"""Post products of a model in the laboratory frame (model.json "crs": "local"): GeoTIFFs without
a CRS and a `frame` tag, a buildings GeoJSON without a `crs` member, maps labelled x/y in metres.

The run folder is made by hand: a 12 x 8 land grid of 0.05 m from (0, 0), water over its western
half, one building footprint whose solver row says it was never wet.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import rasterio

from tsunamisph.post.buildings import SOLVER_COLUMNS, write_buildings
from tsunamisph.post.maps import axis_labels, write_maps
from tsunamisph.post.rasters import write_rasters
from tsunamisph.post.runfolder import LOCAL_FRAME, LandGrid, RunInputs

S, NX, NY = 0.05, 12, 8
FOOTPRINT = [[0.4, 0.1], [0.5, 0.1], [0.5, 0.2], [0.4, 0.2], [0.4, 0.1]]


def _inputs(tmp_path, crs: str) -> RunInputs:
    run, model = tmp_path / "run", tmp_path / "prepare"
    (run / "hazard").mkdir(parents=True)
    (model / "model").mkdir(parents=True)
    with (run / "hazard" / "buildings.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(("body", "name", *SOLVER_COLUMNS))
        w.writerow((1, "bldg-000001", *["nan"] * len(SOLVER_COLUMNS)))
    feature = {
        "type": "Feature",
        "geometry": {"type": "Polygon", "coordinates": [FOOTPRINT]},
        "properties": {"body_id": 1, "name": "bldg-000001"},
    }
    doc = {"type": "FeatureCollection", "features": [feature]}
    (model / "model" / "buildings.geojson").write_text(json.dumps(doc))
    x = (np.arange(NX) + 0.5) * S
    depth = np.repeat(np.where(x < 0.3, 0.04, 0.0)[None, :], NY, axis=0)
    grids = {
        "max_depth": depth,
        "max_speed": 2 * depth,
        "max_momentum_flux": 0.1 * depth,
        "arrival_time": np.where(depth > 0, 0.5, np.nan),
    }
    return RunInputs(
        run=run,
        case={},
        model_dir=model,
        model={"crs": crs, "origin": [0.0, 0.0, 0.0], "spacing": S},
        land=LandGrid((0.0, 0.0), S, NX, NY),
        ground=np.repeat((-0.05 + 0.2 * x)[None, :], NY, axis=0),
        grids=grids,
        threshold=0.01,
    )


@pytest.fixture
def local(tmp_path):
    inp = _inputs(tmp_path, "local")
    out = inp.run / "post"
    out.mkdir()
    return inp, out


def test_rasters_of_a_local_model_have_no_crs_and_say_so(local):
    inp, out = local
    paths = write_rasters(inp, out)
    assert {"max_depth", "inundated", "arrival_time"} <= set(paths)
    for name, path in paths.items():
        with rasterio.open(path) as ds:
            assert ds.crs is None, name
            assert ds.tags()["frame"] == LOCAL_FRAME
            # The plain metres of the model: the upper-left corner at (0, NY s), cells of s.
            assert ds.transform.c == 0.0 and ds.transform.f == pytest.approx(NY * S)
            assert ds.transform.a == pytest.approx(S)
    with rasterio.open(paths["max_depth"]) as ds:
        band = ds.read(1)
    np.testing.assert_allclose(np.flipud(band), inp.grids["max_depth"], rtol=1e-6)


def test_buildings_geojson_of_a_local_model_has_a_frame_not_a_crs(local):
    inp, out = local
    _, gj, rows = write_buildings(inp, out)
    doc = json.loads(gj.read_text())
    assert "crs" not in doc and doc["frame"] == LOCAL_FRAME
    assert doc["features"][0]["geometry"]["coordinates"] == [FOOTPRINT]
    assert [r["name"] for r in rows] == ["bldg-000001"] and rows[0]["max_force_kn"] is None


def test_maps_of_a_local_model_are_drawn_in_its_metres(local):
    inp, out = local
    assert axis_labels(inp) == ("x (m, local frame)", "y (m, local frame)")
    paths = write_maps(inp, out)
    assert paths["max_depth"].stat().st_size > 0


def test_a_map_crs_model_keeps_its_crs(tmp_path):
    inp = _inputs(tmp_path, "EPSG:32756")
    out = inp.run / "post"
    out.mkdir()
    with rasterio.open(write_rasters(inp, out)["max_depth"]) as ds:
        assert ds.crs.to_epsg() == 32756 and "frame" not in ds.tags()
    doc = json.loads(write_buildings(inp, out)[1].read_text())
    assert doc["crs"]["properties"]["name"] == "EPSG:32756" and "frame" not in doc
    assert axis_labels(inp) == ("easting (EPSG:32756) (m)", "northing (m)")
