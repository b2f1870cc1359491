"""Bad input: each case one clear InputError (file/field/fix), nothing written."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from prepare_helpers import REPO, flat_config, run

from tsunamisph.errors import InputError

E0, N0 = 500000.0, 6300000.0


def _geojson(path, polys, heights, crs=True):
    feats = [
        {
            "type": "Feature",
            "properties": {"height": h},
            "geometry": {"type": "Polygon", "coordinates": [[[E0 + x, N0 + y] for x, y in p]]},
        }
        for p, h in zip(polys, heights, strict=True)
    ]
    doc = {"type": "FeatureCollection", "features": feats}
    if crs:
        doc["crs"] = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32756"}}
    path.write_text(json.dumps(doc))
    return path


SQUARE = [(5, 5), (15, 5), (15, 15), (5, 15), (5, 5)]
BOWTIE = [(20, 5), (30, 15), (30, 5), (20, 15), (20, 5)]


def _fails(cfg, tmp_path, match, **kw):
    out = tmp_path / "out"
    with pytest.raises(InputError, match=match) as exc:
        run(cfg, out, **kw)
    assert not out.exists(), "nothing may be written on bad input"
    assert not list(tmp_path.glob(".out.tmp-*")), "no temporary folder left behind"
    return exc.value


def test_unknown_key_is_rejected(tmp_path):
    cfg = flat_config()
    cfg["terrain"]["elevaton"] = 3.0
    err = _fails(cfg, tmp_path, "unknown key")
    assert err.field == "terrain.elevaton"


def test_dem_without_crs(tmp_path, gis):
    asc = tmp_path / "dem.asc"
    shutil.copy(gis / "merewether" / "topography1.asc", asc)  # without its .prj
    cfg = flat_config(
        region={"crs": "EPSG:32756", "bbox": [382260, 6354280, 382300, 6354320]},
        terrain={"files": [str(asc)]},
    )
    err = _fails(cfg, tmp_path, "has no CRS")
    assert err.field == "terrain.crs" and "terrain.crs" in err.fix
    cfg["terrain"]["crs"] = "EPSG:32756"  # stating it makes the same input work
    assert run(cfg, tmp_path / "ok")["crs"] == "EPSG:32756"


def test_csv_rings_without_crs(tmp_path, gis):
    cfg = flat_config(
        buildings={
            "files": [str(gis / "merewether" / "houses" / "house000.csv")],
            "default_height": 5.0,
        }
    )
    err = _fails(cfg, tmp_path, "has no CRS")
    assert err.field == "buildings.crs"


def test_nodata_holes_refused_or_filled(tmp_path, gis):
    region = {"crs": "EPSG:32756", "bbox": [382245.0, 6354270.0, 382300.0, 6354320.0]}
    dem = str(gis / "merewether" / "topography1.asc")  # first column no data, region beyond it
    cfg = flat_config(region=region, terrain={"files": [dem], "nodata": "error"})
    err = _fails(cfg, tmp_path, "no DEM data")
    assert err.field == "terrain.nodata"
    cfg["terrain"] = {"files": [dem], "nodata": "fill"}
    report = run(cfg, tmp_path / "filled")
    assert report["terrain"]["filled_nodes"] > 0
    assert any("filled" in w for w in report["warnings"])
    cfg["terrain"] = {"files": [dem], "nodata": "fill", "max_nodata_fraction": 0.01}
    _fails(cfg, tmp_path, "max_nodata_fraction")


def test_self_intersecting_footprint_repaired_or_refused(tmp_path):
    f = _geojson(tmp_path / "b.geojson", [SQUARE, BOWTIE], [6.0, 6.0])
    cfg = flat_config(buildings={"files": [str(f)], "invalid": "error"})
    err = _fails(cfg, tmp_path, "invalid footprint")
    assert "Self-intersection" in err.detail
    cfg["buildings"]["invalid"] = "repair"
    report = run(cfg, tmp_path / "ok")
    assert any("repaired" in w for w in report["warnings"])
    assert report["mesh_checks"]["buildings"]["not_watertight"] == 0


@pytest.mark.parametrize("height", [0.0, -3.0])
def test_zero_or_negative_height(tmp_path, height):
    f = _geojson(tmp_path / "b.geojson", [SQUARE], [height])
    cfg = flat_config(buildings={"files": [str(f)]})
    err = _fails(cfg, tmp_path, "must be > 0")
    assert "bad_height" in err.fix


def test_missing_heights_need_a_default(tmp_path):
    f = _geojson(tmp_path / "b.geojson", [SQUARE], [None])
    cfg = flat_config(buildings={"files": [str(f)]})
    err = _fails(cfg, tmp_path, "no height")
    assert err.field == "buildings.default_height"


def test_region_outside_the_data(tmp_path, gis):
    cfg = flat_config(
        region={"crs": "EPSG:32756", "bbox": [390000, 6360000, 390100, 6360100]},
        terrain={"files": [str(gis / "merewether" / "topography1.asc")]},
    )
    err = _fails(cfg, tmp_path, "outside all DEM data")
    assert err.field == "region"


def test_empty_region(tmp_path):
    cfg = flat_config(region={"crs": "EPSG:32756", "bbox": [500000, 6300000, 500000, 6300010]})
    err = _fails(cfg, tmp_path, "empty bbox")
    assert err.field == "region"
    cfg = flat_config(region={"crs": "EPSG:32756", "bbox": [500000, 6300000, 500001, 6300001]})
    _fails(cfg, tmp_path, "region is empty")


def test_unreadable_and_missing_files(tmp_path):
    bad = tmp_path / "dem.tif"
    bad.write_bytes(b"this is not a GeoTIFF")
    cfg = flat_config(terrain={"files": [str(bad)]})
    err = _fails(cfg, tmp_path, "cannot read the DEM")
    assert err.file == str(bad)
    cfg = flat_config(terrain={"files": [str(tmp_path / "nope.tif")]})
    _fails(cfg, tmp_path, "file not found")
    broken = tmp_path / "b.gml"
    broken.write_text("<core:CityModel xmlns:bldg='http://www.opengis.net/citygml/building/2.0'>")
    cfg = flat_config(buildings={"files": [str(broken)]})
    _fails(cfg, tmp_path, "cannot read the PLATEAU CityGML")


def test_water_outside_the_region(tmp_path):
    cfg = flat_config(
        water={
            "bodies": [{"kind": "block", "depth": 2.0, "crs": "EPSG:32756", "bbox": [0, 0, 10, 10]}]
        }
    )
    err = _fails(cfg, tmp_path, "outside the region")
    assert err.field == "water.bodies.0"


def test_existing_output_is_kept(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    with pytest.raises(InputError, match="not empty"):
        run(flat_config(), out)
    assert (out / "keep.txt").read_text() == "x"
    run(flat_config(), out, overwrite=True)
    assert (out / "model" / "model.json").is_file() and not (out / "keep.txt").exists()


def test_cli_prints_one_line_and_exits_2(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        'spacing = 1.0\n[region]\ncrs = "EPSG:32756"\nbbox = [0, 0, 10, 10]\n'
        '[terrain]\nfiles = ["missing.tif"]\n'
    )
    proc = subprocess.run(
        [sys.executable, "-m", "tsunamisph.prepare", str(cfg), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO / "python"), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in proc.stderr
    assert lines[0].startswith("error:") and "missing.tif" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_spacing_too_small_for_the_memory_is_refused_first(tmp_path):
    # 40 m x 30 m at 0.1 mm: ~3.6e11 ground particles, more than any machine holds.
    cfg = flat_config(spacing=1e-4)
    err = _fails(cfg, tmp_path, "memory available")
    assert err.field == "spacing"
    assert "at least" in (err.fix or "")


def test_the_size_check_scales_with_the_memory():
    from tsunamisph.prepare.budget import check_size

    # 1,200 m^2 at 1 m with 3 layers: 3,600 particles (~4.3 MB) and 1,271 nodes.
    check_size(1200.0, 1271, 1.0, 1.0, 3, available=1e7)
    with pytest.raises(InputError) as exc:
        check_size(1200.0, 1271, 1.0, 1.0, 3, available=1e6)
    # The spacing it proposes fits the same memory.
    fits = float(exc.value.fix.split("at least ")[1].split(" m")[0])
    check_size(1200.0, int(1271 / fits**2), fits, fits, 3, available=1e6)
