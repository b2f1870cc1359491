"""Videos (frame count, time overlay) and hazard maps draped on the terrain."""

from __future__ import annotations

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
from render_fixtures import write_depth_geotiff
from render_helpers import read_rgb, run_cli

from tsunamisph.render.video import write_video


def _decode(path) -> list[np.ndarray]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]


def test_contour_video_has_one_frame_per_snapshot(town_run, monkeypatch):
    argv = f"{town_run} --what contour,video --camera oblique --size 320x180 --fps 5"
    assert run_cli(argv, monkeypatch) == 0
    video = town_run / "render" / "video" / "contour_oblique.mp4"
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames == 3 and abs(seconds - 0.6) < 0.05
    decoded = _decode(video)
    picture = read_rgb(town_run / "render" / "contour" / "oblique" / "snap_000002.png")
    assert np.abs(decoded[-1].astype(float) - picture).mean() < 6.0  # H.264 is lossy


def test_time_overlay_and_odd_sizes(tmp_path):
    frames = []
    for k in range(4):
        path = tmp_path / f"f{k}.png"
        iio.imwrite(path, np.full((61, 101, 3), 128 + 20 * k, np.uint8))
        frames.append(path)
    out = write_video(tmp_path / "v.mp4", frames, [0.0, 0.5, 1.0, 1.5], fps=4)
    decoded = _decode(out)
    assert len(decoded) == 4 and decoded[0].shape == (62, 102, 3)
    corner, rest = decoded[0][:8, :20].astype(float), decoded[0][40:, 60:].astype(float)
    assert corner.mean() < rest.mean() - 30, "no dark time box"
    assert decoded[0][:12, :60].max() > 200, "no white time text"
    assert abs(rest.mean() - 128) < 6


def _blue(image: np.ndarray) -> np.ndarray:
    return (image[..., 2] > image[..., 0] + 40) & (image[..., 2] > 120)


def test_default_map_is_draped_with_origin_shift(town_run, monkeypatch):
    write_depth_geotiff(town_run / "post" / "max_depth.tif", absolute=True)
    assert run_cli(f"{town_run} --what drape --size 320x180", monkeypatch) == 0
    image = read_rgb(town_run / "render" / "maps" / "max_depth.png")
    blue = _blue(image)
    assert blue.sum() > 4000
    deep = blue & (image[..., 0] < 60)
    shallow = blue & (image[..., 0] > 120)
    assert deep.sum() > 500 and shallow.sum() > 200, "depth colours do not vary"
    # The dry (nodata) cells show the bare terrain colour (#b9ab8c) beside the water.
    terrain = (np.abs(image - [185, 171, 140]).max(axis=2) < 40).sum()
    assert terrain > 1000


def test_map_in_model_coordinates_and_png(town_run, tmp_path, monkeypatch):
    tif = write_depth_geotiff(tmp_path / "depth_model.tif", absolute=False)
    assert run_cli(f"{town_run} --what drape --map {tif} --size 320x180", monkeypatch) == 0
    assert _blue(read_rgb(town_run / "render" / "maps" / "depth_model.png")).sum() > 4000
    png = tmp_path / "hazard.png"
    picture = np.zeros((30, 60, 3), np.uint8)
    picture[:, :30] = (220, 20, 20)
    picture[:, 30:] = (20, 200, 20)
    iio.imwrite(png, picture)
    assert run_cli(f"{town_run} --what drape --map {png} --size 320x180", monkeypatch) == 0
    image = read_rgb(town_run / "render" / "maps" / "hazard.png")
    red = (image[..., 0] > 150) & (image[..., 1] < 80)
    green = (image[..., 1] > 130) & (image[..., 0] < 80)
    assert red.sum() > 2000 and green.sum() > 1000


def test_drape_without_a_map(town_run, monkeypatch, capsys):
    """Asked for, a missing map is an error; by default it is a note and no map is drawn."""
    assert run_cli(f"{town_run} --what drape --size 64x48", monkeypatch) == 2
    assert "run `tsunamisph post` first" in capsys.readouterr().err
    monkeypatch.setattr("tsunamisph.render.blender_env.find_blender_python", lambda _=None: None)
    argv = f"{town_run} --camera oblique --snapshots last --size 64x48"
    assert run_cli(argv, monkeypatch) == 0
    err = capsys.readouterr().err
    assert "no draped map" in err and "--install-blender" in err
    assert not (town_run / "render" / "maps").exists()
    assert (town_run / "render" / "contour" / "oblique" / "snap_000002.png").is_file()
    assert (town_run / "render" / "scene" / "snap_000002.glb").is_file()
