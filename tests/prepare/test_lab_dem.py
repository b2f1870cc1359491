"""Laboratory DEMs: crs = "local" (plain metres, no CRS), still water and the side walls of a tank.

The synthetic DEM is an ESRI ASCII grid without a .prj, like the Monai Valley bathymetry: 30 x 20
cells of 0.014 m from (0, 0), elevation z = -0.1 + 0.5 x + 0.1 y (negative offshore, x < ~0.2 m).
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
import rasterio
from prepare_helpers import REPO, run, shared_data

from tsunamisph.errors import InputError
from tsunamisph.prepare.pipeline import prepare

H, NX, NY = 0.014, 30, 20
X, Y = NX * H, NY * H  # the raster's extent (m)
TOP = 0.2  # side_wall_top (m)


def lab_z(x, y):
    return -0.1 + 0.5 * np.asarray(x) + 0.1 * np.asarray(y)


def write_lab_asc(path, prj: str | None = None):
    """The synthetic lab DEM (values at the pixel centres), optionally with a .prj beside it."""
    xc = (np.arange(NX) + 0.5) * H
    yc = (np.arange(NY) + 0.5) * H
    rows = lab_z(xc[None, :], yc[::-1, None])  # first row is the northernmost
    head = f"ncols {NX}\nnrows {NY}\nxllcorner 0.0\nyllcorner 0.0\ncellsize {H}\n"
    head += "NODATA_value -9999\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.8f}" for v in r) for r in rows) + "\n")
    if prj is not None:
        path.with_suffix(".prj").write_text(prj)
    return path


def lab_config(asc, **over) -> dict:
    cfg = {
        "spacing": H,
        "crs": "local",
        "region": {"crs": "local", "bbox": [0.0, 0.0, X, Y]},
        "terrain": {"files": [str(asc)]},
        "water": {"bodies": [{"kind": "still", "surface_elevation": 0.0}]},
        "boundary": {"side_walls": ["x_max", "y_min", "y_max"], "side_wall_top": TOP},
        "output": {"preview": False, "building_files": False},
    }
    cfg.update(over)
    return cfg


@pytest.fixture(scope="module")
def lab(tmp_path_factory, load):
    tmp = tmp_path_factory.mktemp("lab")
    out = tmp / "out"
    report = run(lab_config(write_lab_asc(tmp / "lab.asc")), out)
    return out, report, *load(out)


def test_lab_model_is_in_the_dems_own_metres(lab):
    out, report, doc, b, fl = lab
    assert doc["crs"] == "local" and doc["origin"] == [0.0, 0.0, 0.0]
    assert report["extent"]["lonlat_bbox"] is None and report["warnings"] == []
    assert report["particles"]["duplicate_sites"] == 0
    assert report["particles"]["buildings"] == 0  # DEM only, no [buildings]
    with rasterio.open(out / "model" / "terrain.tif") as ds:
        assert ds.crs is None  # plain metres, as the input
    # every node of the analysis grid, edges included, is the DEM at that point (exact where
    # four pixel centres surround it, within half a cell of slope on the outer edge)
    ground = np.load(out / "model" / "ground.npy")
    assert ground.shape == (NY + 1, NX + 1)
    jj, ii = np.mgrid[0 : NY + 1, 0 : NX + 1]
    err = ground - lab_z(ii * H, jj * H)
    assert np.abs(err[1:-1, 1:-1]).max() < 1e-7
    assert np.abs(err).max() <= (0.5 + 0.1) * H / 2 + 1e-7
    # terrain particles: their nearest surface points lie on the DEM's surface, where it is
    terrain = b.body == 0
    q = b.surface_point[terrain]
    assert q[:, 0].min() >= 0 and q[:, 0].max() <= X and q[:, 1].min() >= 0 and q[:, 1].max() <= Y
    inner = (q[:, 0] > H) & (q[:, 0] < X - H) & (q[:, 1] > H) & (q[:, 1] < Y - H)
    np.testing.assert_allclose(q[inner, 2], lab_z(q[inner, 0], q[inner, 1]), atol=1e-7)
    assert (b.normal[terrain, 2] > 0).all()


def test_still_water_fills_below_the_level_only(lab):
    out, report, doc, b, fl = lab
    dx = doc["spacing"]
    p = fl.position
    assert len(p) > 500 and np.all(fl.velocity == 0)
    assert (p[:, 2] + dx / 2 <= 1e-12).all()  # each particle's cube is below the level 0
    above = p[:, 2] - lab_z(p[:, 0], p[:, 1])
    assert (above > 0).all()  # above the ground
    # and down to it: the lowest particle of every column within a spacing of the ground (the
    # terrain's sites are those at or below it), so no water falls at t = 0; the ground the fill
    # cuts with is the triangulated DEM, which at the outermost columns (half a cell from the
    # DEM's edge) lies up to 0.05 dx off this plane
    cols = np.round(p[:, :2] / dx - 0.5).astype(int)
    _, first = np.unique(cols, axis=0, return_inverse=True)
    lowest = np.full(first.max() + 1, np.inf)
    np.minimum.at(lowest, first.ravel(), above)
    bad = lowest > 1.05 * dx
    assert not bad.any(), (dx, lowest[bad][:5], np.unique(cols, axis=0)[bad][:5])
    assert lowest.max() > 0.5 * dx
    # offshore (ground below -2 dx) every column holds water up to the top layer z = -dx/2
    top = p[np.isclose(p[:, 2], -dx / 2)]
    cols = {(round(x / dx - 0.5), round(y / dx - 0.5)) for x, y, _ in top}
    ic, jc = np.meshgrid(np.arange(NX), np.arange(NY))
    deep = lab_z((ic + 0.5) * dx, (jc + 0.5) * dx) < -2 * dx
    assert deep.sum() > 50
    assert {(i, j) for i, j in zip(ic[deep], jc[deep], strict=True)} <= cols
    # onshore (ground above the level) no water at all
    assert (lab_z(p[:, 0], p[:, 1]) < 0).all()
    # the side walls keep the clearance (0.5 dx: the first layer stays), the open side x_min too
    assert p[:, 1].min() == pytest.approx(dx / 2) and p[:, 1].max() == pytest.approx(Y - dx / 2)
    assert p[:, 0].min() == pytest.approx(dx / 2)


def test_side_walls_on_the_requested_sides_with_outward_normals(lab):
    out, report, doc, b, fl = lab
    dx, layers = doc["spacing"], doc["layers"]
    walls = {e["name"]: e for e in doc["bodies"] if e["kind"] == "side_wall"}
    assert sorted(walls) == ["side_wall_x_max", "side_wall_y_max", "side_wall_y_min"]
    assert report["particles"]["side_walls"] == int(
        np.isin(b.body, [w["id"] for w in walls.values()]).sum()
    )
    assert (b.position[:, 0] > 0).all()  # x_min is open: nothing beyond x = 0
    expect = {  # side: (plane axis, plane coordinate, normal into the tank)
        "x_max": (0, X, np.array([-1.0, 0.0, 0.0])),
        "y_min": (1, 0.0, np.array([0.0, 1.0, 0.0])),
        "y_max": (1, Y, np.array([0.0, -1.0, 0.0])),
    }
    for side, (axis, plane, normal) in expect.items():
        sel = b.body == walls[f"side_wall_{side}"]["id"]
        p, q, n = b.position[sel], b.surface_point[sel], b.normal[sel]
        assert len(p) > 0
        depth = np.abs(p[:, axis] - plane)  # outside the plane, `layers` layers thick
        np.testing.assert_allclose(np.unique(np.round(depth / dx, 6)), np.arange(layers) + 0.5)
        along = 1 - axis  # columns beside the tank (not the corners)
        mid = (p[:, along] > 0) & (p[:, along] < (X, Y)[along])
        np.testing.assert_allclose(n[mid], np.tile(normal, (mid.sum(), 1)), atol=1e-12)
        np.testing.assert_allclose(q[mid, axis], plane, atol=1e-12)
        np.testing.assert_allclose(q[:, 2], p[:, 2])  # nearest point at the same height
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
        # from below the ground layers up to side_wall_top
        assert TOP - dx < p[:, 2].max() <= TOP
        foot = lab_z(np.clip(p[:, 0], 0, X), np.clip(p[:, 1], 0, Y))
        for key in np.unique(np.round(p[:, :2] / dx, 3), axis=0)[::7]:
            col = np.all(np.isclose(p[:, :2] / dx, key), axis=1)
            assert p[col, 2].min() < foot[col].min() - (layers - 1) * dx
    # the corners x_max/y_min and x_max/y_max are closed by the x_max wall, normals inwards
    xw = b.body == walls["side_wall_x_max"]["id"]
    corner = xw & (b.position[:, 1] < 0)
    assert corner.sum() >= layers * layers
    n = b.normal[corner]
    assert (n[:, 0] < 0).all() and (n[:, 1] > 0).all() and np.allclose(n[:, 2], 0)
    assert ((b.position[xw, 1] > Y).sum()) >= layers * layers


def test_side_walls_widen_with_the_water_clearance(tmp_path):
    cfg = lab_config(write_lab_asc(tmp_path / "lab.asc"))
    cfg["water"]["clearance"] = 1.0
    report = run(cfg, tmp_path / "out")
    fl = np.load(tmp_path / "out" / "model" / "fluid" / "position.npy")
    assert report["particles"]["fluid"] == len(fl) > 0
    assert fl[:, 1].min() == pytest.approx(1.5 * H) and fl[:, 1].max() == pytest.approx(Y - 1.5 * H)


def test_lab_buildings_are_read_in_the_same_metres(tmp_path, load):
    ring = tmp_path / "block.csv"  # a 6 cm x 6 cm block, no CRS (buildings.crs is local)
    ring.write_text("x,y\n0.30,0.10\n0.36,0.10\n0.36,0.16\n0.30,0.16\n")
    buildings = {"files": [str(ring)], "default_height": 0.05, "min_area": 0.0}
    buildings["burial_depth"] = 0.05
    cfg = lab_config(write_lab_asc(tmp_path / "lab.asc"), buildings=buildings)
    report = run(cfg, tmp_path / "out")
    doc, b, _ = load(tmp_path / "out")
    block = [e for e in doc["bodies"] if e["kind"] == "building"]
    assert len(block) == 1 and report["particles"]["buildings"] > 0
    gj = json.loads((tmp_path / "out" / "model" / "buildings.geojson").read_text())
    assert gj["crs"]["properties"]["name"] == "local"
    xy = np.array(gj["features"][0]["geometry"]["coordinates"][0])
    assert xy[:, 0].min() == pytest.approx(0.30) and xy[:, 0].max() == pytest.approx(0.36)
    assert xy[:, 1].min() == pytest.approx(0.10) and xy[:, 1].max() == pytest.approx(0.16)
    q = b.surface_point[b.body == block[0]["id"]]
    assert q[:, 0].min() >= 0.30 - 1e-9 and q[:, 0].max() <= 0.36 + 1e-9
    assert block[0]["ground"] == pytest.approx(lab_z(0.30, 0.10), abs=1e-6)  # min under it


def _fails(cfg_path, tmp_path):
    out = tmp_path / "out"
    with pytest.raises(InputError) as exc:
        prepare(cfg_path, out)
    assert not out.exists(), "nothing may be written on bad input"
    return exc.value


def _toml(path, text):
    path.write_text(text)
    return path


LAB_TOML = """spacing = 0.014
crs = {crs}
[region]
crs = {region_crs}
bbox = [0.0, 0.0, 0.42, 0.28]
[terrain]
files = ["lab.asc"]
{terrain_crs}
[output]
preview = false
"""


def test_a_dem_stating_a_crs_in_a_local_model_is_refused(tmp_path):
    from pyproj import CRS

    asc = write_lab_asc(tmp_path / "lab.asc", prj=CRS.from_epsg(32756).to_wkt("WKT1_ESRI"))
    cfg = _toml(
        tmp_path / "lab.toml",
        LAB_TOML.format(crs='"local"', region_crs='"local"', terrain_crs=""),
    )
    err = _fails(cfg, tmp_path)
    assert err.file == str(asc) and err.field == "terrain.crs"
    assert str(asc) in str(err) and "terrain.crs" in str(err) and "local" in str(err)
    assert ".prj" in err.fix


@pytest.mark.parametrize(
    ("crs", "region_crs", "terrain_crs", "field"),
    [
        ('"local"', '"EPSG:32756"', "", "region.crs"),
        ('"local"', '"local"', 'crs = "EPSG:32756"', "terrain.crs"),
        ('"EPSG:32756"', '"EPSG:32756"', 'crs = "local"', "terrain.crs"),
        ('"auto"', '"local"', "", "region.crs"),
    ],
)
def test_local_mixed_with_a_map_crs_is_refused(tmp_path, crs, region_crs, terrain_crs, field):
    write_lab_asc(tmp_path / "lab.asc")
    cfg = _toml(
        tmp_path / "lab.toml",
        LAB_TOML.format(crs=crs, region_crs=region_crs, terrain_crs=terrain_crs),
    )
    err = _fails(cfg, tmp_path)
    assert err.file == str(cfg) and err.field == field
    assert str(cfg) in str(err) and field in str(err) and "local" in str(err)


def test_a_dem_without_crs_in_a_map_model_still_needs_terrain_crs(tmp_path):
    asc = write_lab_asc(tmp_path / "lab.asc")
    e0, n0 = 500000.0, 6300000.0
    cfg = lab_config(
        asc,
        crs="EPSG:32756",
        region={"crs": "EPSG:32756", "bbox": [e0, n0, e0 + X, n0 + Y]},
        boundary={},
    )
    with pytest.raises(InputError, match="has no CRS") as exc:
        run(cfg, tmp_path / "out")
    assert exc.value.field == "terrain.crs" and exc.value.file == str(asc)
    assert "local" in exc.value.fix


@pytest.mark.parametrize(
    ("boundary", "region", "field", "match"),
    [
        ({"side_walls": ["x_min"]}, None, "boundary", "side_wall_top"),
        ({"side_walls": ["x_min", "x_min"], "side_wall_top": TOP}, None, "boundary", "twice"),
        ({"side_wall_top": TOP}, None, "boundary", "side_walls is empty"),
        ({"side_walls": ["x_max"], "side_wall_top": 0.05}, None, "boundary.side_wall_top", "x_max"),
        (
            {"side_walls": ["y_min"], "side_wall_top": TOP},
            {"crs": "local", "polygon": [[0, 0], [X, 0], [X, Y], [0.1, Y]]},
            "boundary.side_walls",
            "does not fill",
        ),
    ],
)
def test_bad_side_walls(tmp_path, boundary, region, field, match):
    cfg = lab_config(write_lab_asc(tmp_path / "lab.asc"), boundary=boundary)
    if region is not None:
        cfg["region"] = region
    with pytest.raises(InputError, match=match) as exc:
        run(cfg, tmp_path / "out")
    assert exc.value.field == field
    assert not (tmp_path / "out").exists()


def test_monai_valley_bathymetry(tmp_path, load):
    """cases/prepare_monai.toml (the Monai Valley benchmark bathymetry, an ESRI ASCII grid
    without .prj) at a coarse spacing, without the preview."""
    asc = shared_data() / "sites" / "monai_valley" / "Benchmark_2_Bathymetry.asc"
    if not asc.is_file():
        pytest.skip(f"Monai Valley bathymetry not found at {asc} (set TSUNAMISPH_SHARED_DATA)")
    with rasterio.open(asc) as ds:
        assert ds.crs is None and (ds.width, ds.height) == (393, 244) and ds.res == (H, H)
        left, bottom, right, top = ds.bounds
        dem = ds.read(1)
    assert (left, bottom) == (0.0, 0.0)
    assert right == pytest.approx(5.502) and top == pytest.approx(3.416)
    case = REPO / "cases" / "prepare_monai.toml"
    data = tomllib.loads(case.read_text())
    assert data["region"]["bbox"] == [left, bottom, pytest.approx(right), pytest.approx(top)]
    dx = 0.05
    data["spacing"] = dx
    data["output"] = {"preview": False, "building_files": False}
    report = run(data, tmp_path / "out", base=case.parent)
    doc, b, fl = load(tmp_path / "out")
    assert doc["crs"] == "local" and doc["origin"] == [0.0, 0.0, 0.0]
    assert asc.samefile(report["terrain"]["sources"][0])
    assert report["warnings"] == []
    # the model's terrain grid is the raster's extent, within a spacing
    x0, y0, x1, y1 = report["extent"]["crs_bbox"]
    assert (x0, y0) == (0.0, 0.0)
    assert right - dx < x1 <= right and top - dx < y1 <= top
    grid = json.loads((tmp_path / "out" / "model" / "land_grid.json").read_text())
    assert grid["origin"] == [-dx / 2, -dx / 2] and (grid["nx"], grid["ny"]) == (111, 69)
    ground = np.load(tmp_path / "out" / "model" / "ground.npy")
    assert dem.min() - 1e-6 <= ground.min() and ground.max() <= dem.max() + 1e-6
    # terrain and water inside it; the side walls outside x_max, y_min and y_max only
    walls = np.isin(b.body, [e["id"] for e in doc["bodies"] if e["kind"] == "side_wall"])
    inner = np.vstack([b.position[~walls], fl.position])
    assert inner[:, 0].min() > 0 and inner[:, 0].max() < x1
    assert inner[:, 1].min() > 0 and inner[:, 1].max() < y1
    (mx0, my0, _), (mx1, my1, _) = report["extent"]["model"]
    layers = doc["layers"]
    assert mx0 == 0.0 and mx1 == pytest.approx(x1 + (layers - 0.5) * dx)
    assert my0 == pytest.approx(-(layers - 0.5) * dx) and my1 == pytest.approx(
        y1 + (layers - 0.5) * dx
    )
    assert len(fl) > 1000 and (fl.position[:, 2] + dx / 2 <= 1e-12).all()
    assert report["particles"]["duplicate_sites"] == 0
