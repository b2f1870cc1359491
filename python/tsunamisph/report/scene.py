"""The interactive 3D view: the merged glTF scene of the last snapshot (``render/scene/*.glb``:
water surface, terrain, buildings) and the three.js bundle that shows it (``vendor/``, made by
scripts/vendor-js.sh from the npm registry)."""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path

VENDOR = Path(__file__).resolve().parent / "vendor"
BUNDLE = VENDOR / "three-viewer.js"
#: A larger scene is left out of the page (it would make the file too large to forward); the
#: page names the file instead.
MAX_SCENE_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class Scene:
    source: str  # path relative to the run folder
    size: int
    base64: str | None  # None: larger than MAX_SCENE_BYTES


@dataclass(frozen=True)
class Viewer:
    """The bundled three.js: the script, its licence text and version."""

    script: str
    licence: str
    version: str


def last_scene(root: Path, render: Path | None) -> Scene | None:
    if render is None:
        return None
    scenes = sorted((render / "scene").glob("*.glb"))
    if not scenes:
        return None
    path = scenes[-1]
    n = path.stat().st_size
    data = base64.b64encode(path.read_bytes()).decode("ascii") if n <= MAX_SCENE_BYTES else None
    return Scene(str(path.relative_to(root)), n, data)


def viewer() -> Viewer | None:
    """The vendored bundle, or None when the package was built without it."""
    if not BUNDLE.is_file():
        return None
    versions_path = VENDOR / "versions.json"
    versions = json.loads(versions_path.read_text()) if versions_path.is_file() else {}
    licence_path = VENDOR / "LICENSE-three.txt"
    return Viewer(
        # A bundle holding "</script" would end the inline <script> element early.
        script=BUNDLE.read_text(encoding="utf-8").replace("</script", "<\\/script"),
        licence=licence_path.read_text(encoding="utf-8") if licence_path.is_file() else "",
        version=str(versions.get("three", "?")),
    )
