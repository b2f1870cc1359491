"""Photorealistic frames: the Blender job, facade coordinates, and (with bpy) a tiny render."""

from __future__ import annotations

import json

import imageio_ffmpeg
import numpy as np
import pytest
import pyvista as pv
from render_helpers import read_rgb, run_cli

from tsunamisph.render.blender_env import find_blender_python
from tsunamisph.render.facades import facade_arrays


def test_facades_follow_storeys_and_building_heights():
    low = pv.Box((0, 8, 0, 6, 0, 9)).triangulate()
    high = pv.Box((20, 26, 0, 10, 2, 8)).triangulate()
    arrays = facade_arrays(low.merge(high).extract_surface(algorithm="dataset_surface"))
    positions, uv = arrays["positions"], arrays["uv"]
    assert len(positions) == 3 * 24
    first = positions[:, 0] < 10
    assert set(np.round(arrays["height"][first], 3)) == {9.0}
    assert set(np.round(arrays["height"][~first], 3)) == {6.0}
    walls = arrays["roof"] == 0
    # v is the height above each building's own base (the second stands 2 m up).
    assert uv[walls & first, 1].min() == pytest.approx(0) and uv[walls & first, 1].max() == 9
    assert uv[walls & ~first, 1].min() == pytest.approx(0) and uv[walls & ~first, 1].max() == 6
    # u runs along each wall: a wall of the 8 m side spans 8 m of u.
    spans = np.ptp(uv[walls].reshape(-1, 3, 2)[..., 0], axis=1)
    assert set(np.round(spans, 3)) <= {6.0, 8.0, 10.0}
    assert np.all(arrays["roof"][~walls] == 1) and (~walls).sum() == 3 * 8


def test_job_describes_frames_water_and_cameras(town_run, monkeypatch, tmp_path):
    """Without running Blender: the JSON job the Blender script reads."""
    captured = {}

    def fake_run(python, job, on_frame):
        captured["job"] = json.loads(job.description.read_text())
        for frame in job.frames:
            frame.parent.mkdir(parents=True, exist_ok=True)
            frame.write_bytes(b"")
            on_frame()
        return job.frames

    monkeypatch.setattr("tsunamisph.render.photoreal.run_blender", fake_run)
    fake_python = tmp_path / "python"
    fake_python.write_text("")
    monkeypatch.setattr("tsunamisph.render.blender_env.has_bpy", lambda p: p == fake_python)
    argv = f"{town_run} --what photoreal --camera street --blender-python {fake_python}"
    assert run_cli(argv + " --quality final --samples 8", monkeypatch) == 0
    job = captured["job"]
    assert job["quality"]["width"] == 1920 and job["quality"]["samples"] == 8
    assert job["look"]["water"]["ior"] == 1.33
    assert job["geometry"]["terrain"].endswith("terrain.stl")
    assert job["geometry"]["buildings"].endswith("facades.npz")
    assert len(job["frames"]) == 3
    eye = [f["camera"]["position"] for f in job["frames"]]
    ground = np.maximum(0.0, (eye[0][0] - 20.0) * 0.05)
    assert eye[0][2] == pytest.approx(ground + 1.6, abs=1e-6), "not at pedestrian eye level"
    for frame in job["frames"]:
        assert frame["water"].endswith(".ply") and frame["output"].endswith(".png")


BLENDER = find_blender_python()
needs_bpy = pytest.mark.skipif(
    BLENDER is None, reason="bpy not installed (tsunamisph render --install-blender)"
)


@needs_bpy
def test_tiny_photoreal_frames_and_video(town_run, monkeypatch):
    argv = (
        f"{town_run} --what surface,photoreal,video --camera oblique --size 96x54 --samples 4 "
        f"--blender-python {BLENDER}"
    )
    assert run_cli(argv, monkeypatch) == 0
    folder = town_run / "render" / "photoreal" / "oblique"
    frames = sorted(folder.glob("*.png"))
    assert len(frames) == 3
    image = read_rgb(frames[-1])
    assert image.shape == (54, 96, 3)
    assert image.std() > 10, "blank frame"
    sky = image[:6].reshape(-1, 3)
    assert np.median(sky[:, 2] - sky[:, 0]) >= 0, "sky is not blue-grey"
    count, _ = imageio_ffmpeg.count_frames_and_secs(
        str(town_run / "render" / "video" / "photoreal_oblique.mp4")
    )
    assert count == 3
