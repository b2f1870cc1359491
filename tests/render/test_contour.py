"""Pressure-contour pictures: not blank, water in colour-map colours where the water is."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import chroma_distance, project_down, read_rgb, run_cli

from tsunamisph.render.cameras import BUILTIN_CAMERAS, camera_pose
from tsunamisph.render.contour import PRESSURE_CMAP, TERRAIN_COLOUR
from tsunamisph.render.runfolder import load_snapshot, open_run_folder
from tsunamisph.render.scene import find_model_files, load_static_scene

SIZE = (320, 180)


def _palette() -> np.ndarray:
    import matplotlib

    return 255.0 * np.asarray(matplotlib.colormaps[PRESSURE_CMAP](np.linspace(0, 1, 256)))[:, :3]


def test_contour_pictures_show_water_in_colormap_colours(town_run, town_model, monkeypatch):
    code = run_cli(
        f"{town_run} --what contour --camera birds-eye --camera oblique --size 320x180",
        monkeypatch,
    )
    assert code == 0
    frames = sorted((town_run / "render" / "contour" / "birds-eye").glob("*.png"))
    assert [f.name for f in frames] == [f"snap_{k:06d}.png" for k in range(3)]
    assert len(list((town_run / "render" / "contour" / "oblique").glob("*.png"))) == 3

    image = read_rgb(frames[0])
    assert image.shape == (SIZE[1], SIZE[0], 3)
    assert image.std() > 20 and len(np.unique(image.reshape(-1, 3), axis=0)) > 100, "blank"

    # Where the water is, the pixels are colour-map colours (blue at the low surface
    # pressure); where only terrain is, they are the terrain colour.
    run = open_run_folder(town_run)
    first = load_snapshot(run.snapshots[0])
    scene = load_static_scene(find_model_files(town_model), first, 1.0)
    pose = camera_pose(BUILTIN_CAMERAS["birds-eye"], scene, SIZE[0] / SIZE[1], 0.0)
    water = first.points[first.fluid]
    top = water[water[:, 2] > water[:, 2].max() - 0.1]
    inner = top[(top[:, 0] > 2) & (top[:, 0] < 13) & (top[:, 1] > 2) & (top[:, 1] < 28)]
    cols, rows = project_down(inner, pose, SIZE).T
    pixels = image[rows, cols]
    assert np.median(chroma_distance(pixels, _palette())) < 0.12
    assert np.median(pixels[:, 2] - pixels[:, 0]) > 40, "water is not blue-ish"

    land = np.array([[x, y, 1.0] for x in (25.0, 28.0, 31.0) for y in (2.0, 15.0, 28.0)])
    cols, rows = project_down(land, pose, SIZE).T
    terrain = np.array([int(TERRAIN_COLOUR[i : i + 2], 16) for i in (1, 3, 5)], dtype=float)
    assert np.median(chroma_distance(image[rows, cols], terrain[None, :])) < 0.08
    assert np.median(chroma_distance(image[rows, cols], _palette())) > 0.1


def test_pressure_colours_vary_with_depth(town_run, monkeypatch):
    """Oblique view sees the side of the block: deep (high-pressure) particles are red."""
    argv = f"{town_run} --what contour --camera oblique --snapshots first --size 320x180"
    assert run_cli(argv, monkeypatch) == 0
    image = read_rgb(town_run / "render" / "contour" / "oblique" / "snap_000000.png")
    red = (image[..., 0] > 150) & (image[..., 1] < 90) & (image[..., 2] < 90)
    blue = (image[..., 2] > 150) & (image[..., 0] < 120)
    assert red.sum() > 20 and blue.sum() > 200


def test_tank_without_stl_draws_wall_particles(tank_run, monkeypatch):
    argv = f"{tank_run} --what contour --camera oblique --size 320x180"
    assert run_cli(argv, monkeypatch) == 0
    image = read_rgb(tank_run / "render" / "contour" / "oblique" / "snap_000000.png")
    grey = (np.ptp(image, axis=2) < 12) & (image.mean(axis=2) > 40) & (image.mean(axis=2) < 200)
    assert grey.sum() > 300, "wall particles missing"
    assert image.std() > 20


@pytest.mark.parametrize("style", ["surface"])
def test_surface_style_colours_the_mesh(town_run, monkeypatch, style):
    argv = f"{town_run} --what contour --style {style} --camera birds-eye --snapshots last"
    assert run_cli(argv + " --size 320x180", monkeypatch) == 0
    image = read_rgb(town_run / "render" / "contour" / "birds-eye" / "snap_000002.png")
    assert np.median(chroma_distance(image.reshape(-1, 3), _palette())) < 0.5
    assert (chroma_distance(image.reshape(-1, 3), _palette()) < 0.05).sum() > 2000


def test_2d_case_is_seen_from_the_side(tmp_path, monkeypatch):
    from render_fixtures import build_dam_break_2d

    run = build_dam_break_2d(tmp_path / "dam")
    assert run_cli(f"{run} --what contour --camera birds-eye --size 320x180", monkeypatch) == 0
    image = read_rgb(run / "render" / "contour" / "birds-eye" / "snap_000000.png")
    coloured = chroma_distance(image.reshape(-1, 3), _palette()) < 0.05
    saturated = np.ptp(image.reshape(-1, 3), axis=1) > 80
    assert (coloured & saturated).sum() > 1500, "the water column is not visible side-on"
