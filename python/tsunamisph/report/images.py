"""Pictures embedded in the page as data URIs: the hazard maps of ``post/``, the maps draped on
the terrain and the last pressure-contour picture and photorealistic frame of each camera of
``render/`` (docs/post.md, docs/render.md)."""

from __future__ import annotations

import base64
from dataclasses import dataclass
from pathlib import Path

#: The render products shown as pictures, with their titles.
RENDER_PICTURES = {
    "contour": "Pressure on the water, last snapshot",
    "photoreal": "Photorealistic frame, last snapshot",
}


@dataclass(frozen=True)
class Picture:
    title: str
    source: str  # path relative to the run folder
    uri: str


def data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _picture(root: Path, path: Path, title: str) -> Picture:
    return Picture(title, str(path.relative_to(root)), data_uri(path.read_bytes(), "image/png"))


def hazard_maps(root: Path, post: Path) -> list[Picture]:
    """``post/<product>.png`` in the order of the post stage's products."""
    from tsunamisph.post.rasters import PRODUCTS

    maps = []
    for name, (description, unit) in PRODUCTS.items():
        path = post / f"{name}.png"
        if path.is_file():
            title = description[0].upper() + description[1:] + (f" ({unit})" if unit else "")
            maps.append(_picture(root, path, title))
    return maps


def draped_maps(root: Path, render: Path) -> list[Picture]:
    """``render/maps/*.png``: hazard maps laid on the terrain with the buildings."""
    return [
        _picture(root, p, f"{p.stem.replace('_', ' ').capitalize()} on the terrain")
        for p in sorted((render / "maps").glob("*.png"))
    ]


def render_pictures(root: Path, render: Path) -> list[Picture]:
    """The last picture of every camera of the contour and photoreal products."""
    pictures = []
    for kind, title in RENDER_PICTURES.items():
        for camera in sorted(p for p in (render / kind).glob("*") if p.is_dir()):
            frames = sorted(camera.glob("*.png"))
            if frames:
                pictures.append(_picture(root, frames[-1], f"{title} ({camera.name} camera)"))
    return pictures
