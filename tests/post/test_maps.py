"""The PNG hazard maps lie over a hillshade of the terrain: dry land shows the ground, not white."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.image import imread

from tsunamisph.post.maps import hillshade, write_map
from tsunamisph.post.runfolder import LandGrid, RunInputs


def _inputs(tmp_path: Path) -> RunInputs:
    ny, nx = 40, 60
    y, x = np.mgrid[0:ny, 0:nx].astype(float)
    ground = 5.0 + 0.3 * x + 2.0 * np.sin(y / 4.0)  # a slope with ridges across it
    depth = np.where(x < 15, 1.5, 0.0)  # only the western quarter was wet
    return RunInputs(
        run=tmp_path,
        case={},
        model_dir=tmp_path,
        model={"crs": "EPSG:32756", "origin": [0.0, 0.0, 0.0]},
        land=LandGrid((0.0, 0.0), 1.0, nx, ny),
        ground=ground,
        grids={"max_depth": depth},
        threshold=0.1,
    )


def test_hillshade_is_bounded_and_follows_the_light():
    y, x = np.mgrid[0:20, 0:20].astype(float)
    # A slope facing the north-west light is brighter than one facing away from it.
    # Row 0 is the south edge: x - y rises to the east and the south, so it faces north-west.
    toward = hillshade(x - y, 1.0)
    away = hillshade(y - x, 1.0)
    assert np.all((toward >= 0) & (toward <= 1)) and np.all((away >= 0) & (away <= 1))
    assert np.nanmean(toward) > np.nanmean(away) + 0.2
    holes = hillshade(np.where(x > 10, np.nan, x), 1.0)
    assert np.isnan(holes[:, 11:]).all() and np.isfinite(holes[:, :10]).all()


def test_dry_land_shows_the_terrain(tmp_path):
    inp = _inputs(tmp_path)
    png = tmp_path / "max_depth.png"
    write_map(png, inp, "max_depth", [])
    rgb = imread(png)[..., :3]
    grey = (np.ptp(rgb, axis=2) < 0.02) & (rgb.mean(axis=2) > 0.5) & (rgb.mean(axis=2) < 0.97)
    # Three quarters of the map area are dry land: at least a fifth of the whole picture
    # (axes, colour bar and margins included) is hillshade grey; without the underlay those
    # cells are white and only anti-aliased text is grey.
    assert grey.mean() > 0.2, grey.mean()
