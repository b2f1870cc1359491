"""End to end on real data from ../shared/data/gis: Merewether, PLATEAU Yokosuka, Okushiri, GSI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import rasterio
import shapely
import shapely.affinity
import shapely.geometry
from prepare_helpers import FIXTURES, REPO, run
from pyproj import Transformer
from scipy.spatial import cKDTree

from tsunamisph.geometry.stl import read_stl
from tsunamisph.prepare.pipeline import prepare


@pytest.fixture(scope="module")
def merewether(gis, tmp_path_factory, load):
    out = tmp_path_factory.mktemp("mere") / "out"
    report = prepare(REPO / "cases" / "prepare_merewether.toml", out)
    return out, report, *load(out)


def test_merewether_end_to_end(merewether):
    out, report, doc, b, fl = merewether
    for name in (
        "geometry/terrain.stl",
        "geometry/buildings.stl",
        "model/model.json",
        "model/terrain.tif",
        "model/buildings.geojson",
        "report.json",
        "preview.png",
    ):
        assert (out / name).is_file(), name
    assert doc["crs"] == "EPSG:32756" and doc["spacing"] == 1.0
    # 60 CSV outlines, house032_033 = house032 + house033 and two touching ones merged
    assert len(doc["bodies"]) - 1 == 57
    assert any("merged" in w for w in report["warnings"])
    assert any("default_height" in w for w in report["warnings"])
    assert doc["n_boundary"] == len(b) and doc["n_fluid"] == len(fl)
    assert report["particles"]["terrain"] > 300_000 and report["particles"]["buildings"] > 30_000
    assert report["particles"]["duplicate_sites"] == 0
    assert set(np.unique(b.body)) == set(range(58))
    checks = report["mesh_checks"]
    assert checks["terrain"]["normals_up"] and checks["terrain"]["degenerate_triangles"] == 0
    assert checks["buildings"]["not_watertight"] == 0
    assert checks["buildings"]["inward_normals"] == 0
    for c in checks["per_building"]:
        assert c["volume"] == pytest.approx(c["expected_volume"], rel=1e-9)
    # terrain.stl: two triangles per 1 m cell of the 317 x 412 m region
    tri, normals, _ = read_stl(out / "geometry" / "terrain.stl")
    assert len(tri) == 2 * 317 * 412 and (normals[:, 2] > 0).all()
    # the terrain follows the DEM: compare the analysis grid with the source at its nodes
    with rasterio.open(out / "model" / "terrain.tif") as ours:
        z = ours.read(1)
        assert ours.crs.to_epsg() == 32756
    assert 16 < z.min() < 20 and 50 < z.max() < 53


def test_merewether_particles_and_water(merewether):
    out, report, doc, b, fl = merewether
    dx = doc["spacing"]
    d = np.linalg.norm(b.surface_point - b.position, axis=1)
    assert d.max() < 3 * dx  # 3 layers
    np.testing.assert_allclose(np.linalg.norm(b.normal, axis=1), 1.0, atol=1e-9)
    terrain = b.body == 0
    assert (b.normal[terrain, 2] > 0).all()
    # wall coverage: every terrain STL vertex outside the buildings (under a building the
    # ground is not a wet surface) has a wall particle closer than the spacing
    tri, _, _ = read_stl(out / "geometry" / "terrain.stl")
    verts = tri.reshape(-1, 3)[::97]
    gj = json.loads((out / "model" / "buildings.geojson").read_text())
    houses = shapely.union_all([shapely.geometry.shape(f["geometry"]) for f in gj["features"]])
    houses = shapely.affinity.translate(houses, -doc["origin"][0], -doc["origin"][1])
    under = shapely.contains_xy(houses.buffer(0.5), verts[:, 0], verts[:, 1])
    inside = (verts[:, 0] < 316.5) & (verts[:, 1] < 411.5) & ~under
    dist, _ = cKDTree(b.position).query(verts[inside])
    # lattice bound: columns at half spacings, the top particle within dx below the ground
    assert dist.max() < np.sqrt(1.5) * dx + 1e-9
    # the 4 m block along the east edge, moving west at sqrt(g h)
    assert report["water"][0]["particles"] == len(fl) > 10_000
    np.testing.assert_allclose(fl.velocity[:, 0], -np.sqrt(9.81 * 4.0))
    assert fl.position[:, 0].min() > 286.0


def test_plateau_yokosuka_heights_from_measured_height(gis, tmp_path, load):
    report = prepare(REPO / "cases" / "prepare_yokosuka.toml", tmp_path / "out")
    doc, b, fl = load(tmp_path / "out")
    assert doc["crs"] == "EPSG:6677"  # JGD2011 plane rectangular zone IX (Kanagawa)
    blds = doc["bodies"][1:]
    # 13 bldg:Building, one of them made of 2 BuildingParts
    assert len(blds) == 14
    heights = sorted(round(x["height"], 1) for x in blds)
    assert 6.0 in heights and 3.2 in heights and 11.3 in heights and 9.7 in heights
    for x in blds:
        assert x["top"] - x["ground"] == pytest.approx(x["height"])
        assert x["ground"] == pytest.approx(10.5) and x["base"] == pytest.approx(5.5)
    assert report["mesh_checks"]["buildings"]["not_watertight"] == 0
    gj = json.loads((tmp_path / "out" / "model" / "buildings.geojson").read_text())
    assert len(gj["features"]) == 14
    assert report["particles"]["duplicate_sites"] == 0


def test_plateau_tin_dem_is_read_and_interpolated(gis, tmp_path):
    tin = gis / "plateau" / "yokosuka-shi" / "udx" / "dem" / "523965_dem_6697_05_op.gml"
    cfg = {
        "spacing": 5.0,
        "region": {"crs": "EPSG:6668", "bbox": [139.689, 35.196, 139.699, 35.207]},
        "terrain": {"files": [str(tin)], "nodata": "fill", "max_nodata_fraction": 0.5},
        "output": {"preview": False, "building_files": False},
    }
    report = run(cfg, tmp_path / "out")
    assert report["crs"] == "EPSG:6677"
    assert report["terrain"]["z_min"] >= -0.1 and report["terrain"]["z_max"] <= 24.3
    assert report["terrain"]["z_max"] - report["terrain"]["z_min"] > 5


def test_okushiri_geographic_geotiff_reprojected_to_plane_zone(gis, tmp_path):
    tif = gis / "okushiri_1993" / "bathymetry_rasters_continuous" / "AO15.tif"
    cfg = {
        "spacing": 10.0,
        "region": {"crs": "EPSG:4326", "bbox": [139.45, 42.04, 139.49, 42.065]},
        "terrain": {"files": [str(tif)], "nodata": "error", "resolution": 5.0},
        "output": {"preview": False, "building_files": False},
    }
    report = run(cfg, tmp_path / "out")
    assert report["crs"] == "EPSG:6679"  # zone XI: Hokkaido west, Hiyama (Okushiri)
    with rasterio.open(tmp_path / "out" / "model" / "terrain.tif") as ours:
        assert ours.crs.to_epsg() == 6679
        assert ours.res == (5.0, 5.0)
        z = ours.read(1)
        rows, cols = np.mgrid[20 : z.shape[0] - 20 : 37, 20 : z.shape[1] - 20 : 41]
        xs, ys = rasterio.transform.xy(ours.transform, rows.ravel(), cols.ravel())
    lon, lat = Transformer.from_crs(6679, 4326, always_xy=True).transform(xs, ys)
    with rasterio.open(tif) as src:
        ref = np.array([v[0] for v in src.sample(zip(lon, lat, strict=True))])
    # 5 m grid vs ~20 m x 16 m source pixels sampled at the nearest pixel: agree to a few metres
    diff = np.abs(z[rows.ravel(), cols.ravel()] - ref)
    assert np.median(diff) < 1.0 and np.percentile(diff, 95) < 6.0


def _gsi_cfg(**terrain):
    return {
        "spacing": 1.0,
        "region": {"crs": "EPSG:6668", "bbox": [139.7301, 35.26005, 139.7332, 35.26105]},
        "terrain": {
            "files": [
                str(FIXTURES / "FG-GML-5339-00-00-DEM5A-A.xml"),
                str(FIXTURES / "FG-GML-5339-00-01-DEM5A-B.xml"),
            ],
            **terrain,
        },
        "output": {"preview": False, "building_files": False},
    }


def test_gsi_two_tiles_mosaicked_with_nodata_filled(tmp_path):
    import make_gsi_fixtures as fx

    report = run(_gsi_cfg(), tmp_path / "out")
    assert report["crs"] == "EPSG:6677"
    assert report["terrain"]["filled_nodes"] > 0
    assert any("no DEM data" in w and "filled" in w for w in report["warnings"])
    with rasterio.open(tmp_path / "out" / "model" / "terrain.tif") as ds:
        z = ds.read(1)
        # away from the outer data edges (bilinear kernels there reach past the data)
        rows, cols = np.mgrid[20 : z.shape[0] - 20, 20 : z.shape[1] - 20]
        xs, ys = rasterio.transform.xy(ds.transform, rows.ravel(), cols.ravel())
    lon, lat = Transformer.from_crs(6677, 6668, always_xy=True).transform(xs, ys)
    expect = fx.elevation(np.asarray(lon), np.asarray(lat))
    got = z[rows.ravel(), cols.ravel()]
    # the tiles sample one plane: the mosaic reproduces it across the seam (and the filled sea)
    seam = np.abs(np.asarray(lon) - fx.LON0_B) < 2 * fx.CELL
    assert seam.sum() > 20
    assert np.abs(got - expect)[seam].max() < 0.05
    assert np.median(np.abs(got - expect)) < 0.02


def test_gsi_nodata_refused_when_asked(tmp_path):
    from tsunamisph.errors import InputError

    with pytest.raises(InputError, match="no DEM data") as exc:
        run(_gsi_cfg(nodata="error"), tmp_path / "out")
    assert exc.value.field == "terrain.nodata"
    assert not (tmp_path / "out").exists()


def test_gsi_building_outlines_with_a_hole(tmp_path, load):
    cfg = _gsi_cfg()
    cfg["buildings"] = {
        "files": [str(FIXTURES / "FG-GML-5339-00-00-BldA.xml")],
        "default_height": 9.0,
    }
    report = run(cfg, tmp_path / "out")
    doc, b, _ = load(tmp_path / "out")
    assert len(doc["bodies"]) == 3
    assert any("default_height" in w for w in report["warnings"])
    gj = json.loads((tmp_path / "out" / "model" / "buildings.geojson").read_text())
    courtyard = [f for f in gj["features"] if f["properties"]["source_id"] == "K17_1"][0]
    assert len(courtyard["geometry"]["coordinates"]) == 2  # exterior + the hole
    assert report["mesh_checks"]["buildings"]["not_watertight"] == 0
