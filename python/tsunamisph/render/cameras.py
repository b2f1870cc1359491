"""Named cameras, as typed configuration, and the poses they take in a scene.

A camera is placed relative to the scene (its bounds, the fluid, the ground), so the same names
work for a 3 m tank and a 3 km town; ``view = "custom"`` takes explicit model coordinates.
Pyvista and Blender both consume the resolved :class:`CameraPose`, so both show the same view.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from tsunamisph.errors import InputError
from tsunamisph.render.scene import StaticScene

Vec3 = tuple[float, float, float]
View = Literal["birds-eye", "oblique", "orbit", "street", "custom"]


class CameraSpec(BaseModel):
    """One camera. Angles in degrees, lengths in metres (model coordinates)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="used in output file names")
    view: View
    azimuth_deg: float = Field(
        -60.0,
        description="oblique/orbit: direction of the camera from the scene centre, "
        "counter-clockwise from +x",
    )
    elevation_deg: float = Field(35.0, ge=1.0, le=89.0, description="oblique/orbit: above horizon")
    zoom: float = Field(1.0, gt=0.05, le=20.0, description="> 1 moves closer")
    view_angle_deg: float = Field(40.0, gt=5.0, lt=150.0, description="vertical field of view")
    eye_height: float = Field(1.6, gt=0.0, description="street: eye above the ground (m)")
    stand_xy: tuple[float, float] | None = Field(
        None, description="street: where the pedestrian stands (default: landward of the water)"
    )
    position: Vec3 | None = Field(None, description="custom: camera position")
    focal_point: Vec3 | None = Field(None, description="custom (and street): point looked at")
    turns: float = Field(1.0, description="orbit: turns over the whole series")

    @model_validator(mode="after")
    def _custom_needs_points(self) -> CameraSpec:
        if self.view == "custom" and (self.position is None or self.focal_point is None):
            raise ValueError("a custom camera needs both position and focal_point")
        return self


BUILTIN_CAMERAS: dict[str, CameraSpec] = {
    "birds-eye": CameraSpec(name="birds-eye", view="birds-eye"),
    "oblique": CameraSpec(name="oblique", view="oblique"),
    "street": CameraSpec(name="street", view="street", view_angle_deg=60.0),
    "orbit": CameraSpec(name="orbit", view="orbit", elevation_deg=45.0),
}


@dataclass(frozen=True)
class CameraPose:
    """A resolved camera: position, the point looked at, the up direction, vertical view angle."""

    position: Vec3
    focal_point: Vec3
    view_up: Vec3
    view_angle_deg: float

    def to_json(self) -> dict[str, object]:
        return {
            "position": list(self.position),
            "focal_point": list(self.focal_point),
            "view_up": list(self.view_up),
            "view_angle_deg": self.view_angle_deg,
        }


def load_camera_file(path: Path) -> dict[str, CameraSpec]:
    """Cameras from a TOML file of ``[[camera]]`` tables (fields of :class:`CameraSpec`)."""
    if not Path(path).is_file():
        raise InputError("the camera file does not exist", file=path, field="--camera-file")
    try:
        raw = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML ({exc})", file=path) from exc
    extra = set(raw) - {"camera"}
    if extra:
        raise InputError(f"unknown table(s) {sorted(extra)}", file=path, fix="use [[camera]]")
    cameras: dict[str, CameraSpec] = {}
    for n, table in enumerate(raw.get("camera", [])):
        try:
            spec = CameraSpec.model_validate(table)
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise InputError(
                first["msg"], file=path, field=f"camera[{n}]" + (f".{where}" if where else "")
            ) from exc
        cameras[spec.name] = spec
    return cameras


def choose_cameras(
    names: list[str] | None, defaults: tuple[str, ...], extra: dict[str, CameraSpec]
) -> tuple[CameraSpec, ...]:
    """The cameras called ``names`` (built-in or from the camera file), else ``defaults``."""
    known = {**BUILTIN_CAMERAS, **extra}
    chosen = []
    for name in names or defaults:
        if name not in known:
            raise InputError(
                f"unknown camera {name!r}",
                field="--camera",
                fix=f"use one of: {', '.join(known)} (or define it in a --camera-file)",
            )
        chosen.append(known[name])
    return tuple(chosen)


def camera_pose(spec: CameraSpec, scene: StaticScene, aspect: float, phase: float) -> CameraPose:
    """The pose of ``spec`` in ``scene`` for a picture of width/height ``aspect``.

    ``phase`` in [0, 1] is the position in the series (it moves only the orbit camera).
    """
    low, high = scene.bounds
    centre = 0.5 * (low + high)
    fov = math.radians(spec.view_angle_deg)
    up = (0.0, 0.0, 1.0)
    if spec.view == "custom":
        assert spec.position is not None and spec.focal_point is not None
        return CameraPose(spec.position, spec.focal_point, up, spec.view_angle_deg)
    if high[1] - low[1] <= 1e-6 * float(np.linalg.norm(high - low)):
        # A 2D case (the x-z plane): every named view becomes the side view, looking along +y.
        half = 0.55 * max(high[2] - low[2], (high[0] - low[0]) / aspect)
        distance = half / math.tan(fov / 2) / spec.zoom
        position = (float(centre[0]), float(centre[1] - distance), float(centre[2]))
        return CameraPose(position, tuple(float(v) for v in centre), up, spec.view_angle_deg)
    if spec.view == "birds-eye":
        half = 0.55 * max(high[1] - low[1], (high[0] - low[0]) / aspect)
        height = half / math.tan(fov / 2) / spec.zoom
        focal = (float(centre[0]), float(centre[1]), float(low[2]))
        position = (float(centre[0]), float(centre[1]), float(high[2] + height))
        return CameraPose(position, focal, (0.0, 1.0, 0.0), spec.view_angle_deg)
    if spec.view in ("oblique", "orbit"):
        azimuth = spec.azimuth_deg + (360.0 * spec.turns * phase if spec.view == "orbit" else 0.0)
        direction = _direction(azimuth, spec.elevation_deg)
        radius = 0.5 * float(np.linalg.norm(high - low))
        # Fit the bounding sphere in the narrower of the two view angles; scenes are flat, so
        # 0.75 of the sphere-fitting distance still shows the whole scene.
        narrow = min(fov, 2 * math.atan(math.tan(fov / 2) * aspect))
        distance = 0.75 * radius / math.sin(narrow / 2) / spec.zoom
        position = tuple(float(v) for v in centre + distance * direction)
        return CameraPose(position, tuple(float(v) for v in centre), up, spec.view_angle_deg)
    return _street_pose(spec, scene)


def _direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _street_pose(spec: CameraSpec, scene: StaticScene) -> CameraPose:
    """A pedestrian at ``eye_height`` above the ground, looking at the water.

    Without ``stand_xy`` the pedestrian stands landward of the water: on the line from the
    fluid centroid through the scene centre, at the first point of open ground (not on a
    building) from 80 % of the way to the scene's edge back towards the centre.
    """
    low, high = scene.bounds
    target = scene.fluid_centre
    if spec.stand_xy is not None:
        x, y = spec.stand_xy
    else:
        centre = 0.5 * (low + high)
        landward = centre[:2] - target[:2]
        if np.linalg.norm(landward) < 1e-9 * (1 + np.linalg.norm(high - low)):
            landward = np.array([1.0, 0.0])
        landward /= np.linalg.norm(landward)
        reach = _distance_to_edge(centre[:2], landward, low[:2], high[:2])
        x, y = centre[:2] + 0.8 * reach * landward
        for fraction in np.linspace(0.8, -0.8, 33):
            x, y = centre[:2] + fraction * reach * landward
            if not scene.ground_height(float(x), float(y))[1]:
                break
    ground, _ = scene.ground_height(float(x), float(y))
    eye = (float(x), float(y), ground + spec.eye_height)
    if spec.focal_point is not None:
        focal = spec.focal_point
    else:
        focal = (float(target[0]), float(target[1]), eye[2] - 0.2 * spec.eye_height)
    return CameraPose(eye, focal, (0.0, 0.0, 1.0), spec.view_angle_deg)


def _distance_to_edge(
    start: np.ndarray, direction: np.ndarray, low: np.ndarray, high: np.ndarray
) -> float:
    """How far from ``start`` along ``direction`` the axis-aligned box [low, high] ends."""
    reach = np.inf
    for axis in range(2):
        if direction[axis] > 1e-12:
            reach = min(reach, (high[axis] - start[axis]) / direction[axis])
        elif direction[axis] < -1e-12:
            reach = min(reach, (low[axis] - start[axis]) / direction[axis])
    return float(reach if np.isfinite(reach) else 0.0)
