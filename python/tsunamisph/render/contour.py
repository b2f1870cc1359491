"""Pressure-contour pictures, offscreen with pyvista/VTK.

The fluid (particles as shaded spheres of the particle size, or the reconstructed free surface
with the pressure interpolated on it) is coloured by pressure over the terrain and buildings,
with a colour bar and the simulated time. One plotter is kept per camera and only the water
actor changes between frames, so a series costs one window set-up.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Literal

import numpy as np
import pyvista as pv

from tsunamisph.render.atomic import atomic_path
from tsunamisph.render.cameras import CameraPose
from tsunamisph.render.quality import QualityPreset
from tsunamisph.render.runfolder import Snapshot
from tsunamisph.render.scene import StaticScene

TERRAIN_COLOUR = "#b9ab8c"
BUILDING_COLOUR = "#e3e1dc"
WALL_COLOUR = "#8c8c8c"
BACKGROUND = ("#ffffff", "#cfe3f5")  # bottom, top
PRESSURE_CMAP = "turbo"

Style = Literal["particles", "surface"]


@dataclass(frozen=True)
class ContourStyle:
    """What to colour and how: pressure range (Pa), colour map and water representation."""

    clim: tuple[float, float]
    style: Style = "particles"
    cmap: str = PRESSURE_CMAP


def pressure_range(snapshots: list[Snapshot]) -> tuple[float, float]:
    """A colour range for a series: 0 to the 99th percentile of fluid pressure (Pa).

    Percentiles, not extremes, so one spurious pressure spike does not wash out the picture;
    values beyond the range are drawn in the end colours.
    """
    values = [s.pressure[s.fluid] for s in snapshots if s.fluid.any()]
    if not values:
        return 0.0, 1.0
    high = float(np.percentile(np.concatenate(values), 99.0))
    low = min(0.0, float(np.percentile(np.concatenate(values), 1.0)))
    return low, max(high, low + 1.0)


def time_label(time: float) -> str:
    """The simulated time as printed on pictures and videos."""
    return f"t = {time:.2f} s" if time < 1000 else f"t = {time / 60:.1f} min"


class ContourRenderer:
    """An offscreen plotter for one camera: static scene once, then one call per snapshot."""

    def __init__(self, scene: StaticScene, quality: QualityPreset, style: ContourStyle) -> None:
        self._scene = scene
        self._style = style
        self._plotter = pv.Plotter(off_screen=True, window_size=(quality.width, quality.height))
        self._plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        self._water: pv.Actor | None = None
        self._font = max(8, quality.height // 36)
        self._add_static()

    def __enter__(self) -> ContourRenderer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        self._plotter.close()

    def _add_static(self) -> None:
        scene, plotter = self._scene, self._plotter
        if scene.terrain is not None:
            plotter.add_mesh(scene.terrain, color=TERRAIN_COLOUR, smooth_shading=False)
        if scene.buildings is not None:
            plotter.add_mesh(scene.buildings, color=BUILDING_COLOUR, show_edges=False)
        if not scene.has_geometry and len(scene.wall_points):
            walls = pv.PolyData(scene.wall_points)
            actor = plotter.add_mesh(
                walls,
                color=WALL_COLOUR,
                style="points_gaussian",
                emissive=False,
                render_points_as_spheres=True,
            )
            actor.mapper.scale_factor = 0.3 * scene.spacing

    def render(
        self, snapshot: Snapshot, pose: CameraPose, out: Path, surface: pv.PolyData | None = None
    ) -> Path:
        """Draw ``snapshot`` from ``pose`` and write the PNG ``out`` (atomically)."""
        plotter, style = self._plotter, self._style
        if self._water is not None:
            plotter.remove_actor(self._water)
            self._water = None
        bar = {
            "title": "pressure [kPa]",
            "vertical": True,
            "position_x": 0.88,
            "position_y": 0.1,
            "height": 0.8,
            "width": 0.05,
            "title_font_size": self._font,
            "label_font_size": self._font,
            "fmt": "%.1f",
            "color": "black",
            "n_labels": 5,
        }
        clim = (style.clim[0] / 1000.0, style.clim[1] / 1000.0)
        if style.style == "surface" and surface is not None and surface.n_cells:
            surface = surface.copy()
            surface["pressure_kPa"] = np.asarray(surface["pressure"]) / 1000.0
            self._water = plotter.add_mesh(
                surface,
                scalars="pressure_kPa",
                cmap=style.cmap,
                clim=clim,
                smooth_shading=True,
                scalar_bar_args=bar,
            )
        elif snapshot.fluid.any():
            cloud = pv.PolyData(snapshot.points[snapshot.fluid])
            cloud["pressure_kPa"] = snapshot.pressure[snapshot.fluid] / 1000.0
            self._water = plotter.add_mesh(
                cloud,
                scalars="pressure_kPa",
                cmap=style.cmap,
                clim=clim,
                style="points_gaussian",
                emissive=False,
                render_points_as_spheres=True,
                scalar_bar_args=bar,
            )
            self._water.mapper.scale_factor = 0.5 * self._scene.spacing
        plotter.add_text(
            time_label(snapshot.time),
            position="upper_left",
            font_size=self._font,
            color="black",
            name="time",
        )
        camera = plotter.camera
        camera.position = pose.position
        camera.focal_point = pose.focal_point
        camera.up = pose.view_up
        camera.view_angle = pose.view_angle_deg
        plotter.reset_camera_clipping_range()
        with atomic_path(out) as tmp:
            plotter.screenshot(tmp)
        return out
