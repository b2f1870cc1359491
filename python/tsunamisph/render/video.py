"""MP4 videos from picture series (imageio-ffmpeg, H.264), optionally with the time overlaid."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tsunamisph.render.atomic import atomic_path
from tsunamisph.render.contour import time_label


def stamp_time(frame: np.ndarray, time: float) -> np.ndarray:
    """``frame`` (H, W, 3) with the simulated time in a dark box at its top-left corner."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(frame)
    size = max(10, image.height // 24)
    font = ImageFont.load_default(size=size)
    draw = ImageDraw.Draw(image, "RGBA")
    text = time_label(time)
    left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
    pad = size // 3
    draw.rectangle((0, 0, right - left + 2 * pad, bottom - top + 2 * pad), fill=(0, 0, 0, 150))
    draw.text((pad - left, pad - top), text, font=font, fill=(255, 255, 255, 255))
    return np.asarray(image)


def _even(frame: np.ndarray) -> np.ndarray:
    """Pad to even width and height: H.264 in yuv420p needs them (edge pixels repeated)."""
    pad_h, pad_w = frame.shape[0] % 2, frame.shape[1] % 2
    if pad_h or pad_w:
        frame = np.pad(frame, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
    return frame


def write_video(
    path: Path,
    frames: Sequence[Path],
    times: Sequence[float],
    *,
    fps: int,
    overlay_time: bool = True,
) -> Path:
    """Encode the PNG ``frames`` (one per entry of ``times``) as an H.264 MP4 (atomically)."""
    import imageio.v3 as iio
    import imageio_ffmpeg

    if len(frames) != len(times):
        raise ValueError("one time per frame is needed")
    first = _even(np.asarray(iio.imread(frames[0]))[..., :3])
    height, width = first.shape[:2]
    with atomic_path(path) as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (width, height),
            fps=fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            macro_block_size=2,
            quality=8,
        )
        writer.send(None)
        for frame_path, time in zip(frames, times, strict=True):
            frame = _even(np.asarray(iio.imread(frame_path))[..., :3].astype(np.uint8))
            if frame.shape[:2] != (height, width):
                raise ValueError(
                    f"{frame_path} is {frame.shape[1]}x{frame.shape[0]}, not {width}x{height}"
                )
            if overlay_time:
                frame = stamp_time(frame, time)
            writer.send(np.ascontiguousarray(frame))
        writer.close()
    return path
