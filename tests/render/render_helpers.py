"""Shared helpers of the render tests: run the CLI in-process, read pictures, project points."""

from __future__ import annotations

import math

import numpy as np


def run_cli(argv: str | list[str], monkeypatch) -> int:
    """``tsunamisph render ARGV`` through the real top-level CLI (only the render stage wired).

    A string is split like a shell command line.
    """
    import shlex

    import tsunamisph.cli as top

    if isinstance(argv, str):
        argv = shlex.split(argv)
    monkeypatch.setattr(top, "COMMANDS", [("render", "tsunamisph.render.cli")])
    monkeypatch.setenv("COLUMNS", "400")  # rich wraps stderr at 80 columns otherwise
    return top.main(["render", *argv])


def read_rgb(path) -> np.ndarray:
    import imageio.v3 as iio

    image = np.asarray(iio.imread(path))
    return image[..., :3].astype(np.float64)


def project_down(points: np.ndarray, pose, size: tuple[int, int]) -> np.ndarray:
    """Pixel (column, row) of ``points`` seen by a camera looking straight down, up = +y."""
    width, height = size
    focal = 0.5 * height / math.tan(math.radians(pose.view_angle_deg) / 2)
    depth = pose.position[2] - points[:, 2]
    col = 0.5 * width + (points[:, 0] - pose.position[0]) * focal / depth
    row = 0.5 * height - (points[:, 1] - pose.position[1]) * focal / depth
    return np.column_stack([col, row]).round().astype(int)


def chroma_distance(pixels: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """Angle (rad) from each RGB pixel to the nearest palette colour, ignoring brightness.

    Shading scales a colour; the direction of the RGB vector (its chromaticity) survives it.
    """
    a = pixels / np.maximum(np.linalg.norm(pixels, axis=1, keepdims=True), 1e-9)
    b = palette / np.maximum(np.linalg.norm(palette, axis=1, keepdims=True), 1e-9)
    return np.arccos(np.clip(a @ b.T, -1.0, 1.0)).min(axis=1)
