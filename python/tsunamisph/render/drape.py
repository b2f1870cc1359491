"""Hazard maps (post stage: ``post/max_depth.tif`` ...) draped on the terrain as a picture.

A GeoTIFF is data: its first band (metres of depth, say) is coloured with a colour map, dry
or no-data cells left clear, and the result is laid on the terrain as a texture with a colour
bar. A PNG is already a picture and is laid on as it is. Either is placed by its
georeferencing (GeoTIFF transform, or a ``.pgw``/``.pngw`` world file), shifted by the model
origin when that is what puts it on the terrain; a PNG without a world file spans the terrain.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv

from tsunamisph.errors import InputError
from tsunamisph.render.atomic import atomic_path
from tsunamisph.render.cameras import CameraSpec, camera_pose
from tsunamisph.render.contour import BACKGROUND, BUILDING_COLOUR, TERRAIN_COLOUR
from tsunamisph.render.quality import QualityPreset
from tsunamisph.render.scene import StaticScene

MAP_CMAP = "Blues"
DRY = 0.01  # m: cells at or below this are left clear
MAP_CAMERA = CameraSpec(name="map", view="oblique", elevation_deg=60.0, azimuth_deg=-90.0)


@dataclass(frozen=True)
class HazardMap:
    """An RGBA picture (rows from north to south) and its extent in model coordinates."""

    rgba: np.ndarray
    extent: tuple[float, float, float, float]  # xmin, xmax, ymin, ymax
    values: tuple[float, float] | None  # colour range of a data map, None for a picture
    title: str


def read_map(path: Path, scene: StaticScene) -> HazardMap:
    """Read a GeoTIFF (data) or PNG (picture) and place it in model coordinates."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".tif", ".tiff"):
        return _read_geotiff(path, scene)
    if suffix == ".png":
        return _read_png(path, scene)
    raise InputError("the map must be a GeoTIFF (.tif) or a PNG", file=path, field="--map")


def _read_geotiff(path: Path, scene: StaticScene) -> HazardMap:
    import matplotlib
    import rasterio

    try:
        with rasterio.open(path) as src:
            band = src.read(1, masked=True).astype(np.float64).filled(np.nan)
            bounds = src.bounds
    except rasterio.errors.RasterioError as exc:
        raise InputError(f"cannot read the GeoTIFF ({exc})", file=path, field="--map") from exc
    extent = _place((bounds.left, bounds.right, bounds.bottom, bounds.top), scene)
    wet = np.isfinite(band) & (band > DRY)
    high = float(np.nanpercentile(band[wet], 99.5)) if wet.any() else 1.0
    norm = np.clip(np.nan_to_num(band) / max(high, DRY), 0.0, 1.0)
    # Start the colour map at its 30 % point so shallow water is still visibly blue.
    rgba = matplotlib.colormaps[MAP_CMAP](0.3 + 0.7 * norm)
    rgba[..., 3] = np.where(wet, 0.85, 0.0)
    title = f"{path.stem.replace('_', ' ')} [m]"
    return HazardMap((255 * rgba).astype(np.uint8), extent, (0.0, high), title)


def _read_png(path: Path, scene: StaticScene) -> HazardMap:
    import imageio.v3 as iio

    try:
        image = np.asarray(iio.imread(path))
    except Exception as exc:  # imageio raises plugin-specific types
        raise InputError(f"cannot read the PNG ({exc})", file=path, field="--map") from exc
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    if image.shape[2] == 3:
        image = np.concatenate([image, np.full(image.shape[:2] + (1,), 255, image.dtype)], 2)
    image = image.astype(np.uint8)
    world = next(
        (w for w in (path.with_suffix(".pgw"), path.with_suffix(".pngw")) if w.is_file()), None
    )
    if world is not None:
        try:
            a, _, _, e, c, f = (float(v) for v in world.read_text().split()[:6])
        except ValueError as exc:
            raise InputError("cannot read the world file", file=world) from exc
        rows, cols = image.shape[:2]
        # World files give the centre of the top-left pixel; extents are outer edges.
        left, top = c - a / 2, f - e / 2
        box = (left, left + a * cols, top + e * rows, top)
        extent = _place(box, scene)
    else:
        low, high = scene.bounds
        extent = (float(low[0]), float(high[0]), float(low[1]), float(high[1]))
    return HazardMap(image, extent, None, path.stem.replace("_", " "))


def _place(box: tuple[float, float, float, float], scene: StaticScene):
    """The map's box in model coordinates: as given, or shifted by the model origin.

    Maps in the model CRS carry absolute eastings/northings; the shift is applied when it
    makes the map overlap the scene more (maps already in model coordinates stay put).
    """
    origin = scene.model.origin if scene.model else (0.0, 0.0, 0.0)
    shifted = (box[0] - origin[0], box[1] - origin[0], box[2] - origin[1], box[3] - origin[1])
    low, high = scene.bounds

    def overlap(b: tuple[float, float, float, float]) -> float:
        dx = min(b[1], high[0]) - max(b[0], low[0])
        dy = min(b[3], high[1]) - max(b[2], low[1])
        return max(dx, 0.0) * max(dy, 0.0)

    return shifted if overlap(shifted) > overlap(box) else box


def drape_texture(hazard: HazardMap) -> np.ndarray:
    """The map composited over the terrain colour (RGB), so clear cells show the ground."""
    ground = np.array([int(TERRAIN_COLOUR[i : i + 2], 16) for i in (1, 3, 5)], dtype=np.float64)
    alpha = hazard.rgba[..., 3:4] / 255.0
    rgb = alpha * hazard.rgba[..., :3] + (1 - alpha) * ground
    # A one-pixel ground-coloured border: the texture is clamped at its edges, so the ground
    # colour continues outside the map's box.
    padded = np.empty((rgb.shape[0] + 2, rgb.shape[1] + 2, 3), dtype=np.uint8)
    padded[:] = ground.astype(np.uint8)
    padded[1:-1, 1:-1] = rgb.astype(np.uint8)
    return padded


def render_draped_map(path: Path, scene: StaticScene, quality: QualityPreset, out: Path) -> Path:
    """Draw the map of ``path`` on the terrain (with the buildings) and write the PNG ``out``."""
    hazard = read_map(path, scene)
    xmin, xmax, ymin, ymax = hazard.extent
    if scene.terrain is not None:
        ground = scene.terrain.copy()
    else:
        low = scene.bounds[0]
        ground = pv.Plane(
            center=(0.5 * (xmin + xmax), 0.5 * (ymin + ymax), float(low[2])),
            i_size=xmax - xmin,
            j_size=ymax - ymin,
            i_resolution=1,
            j_resolution=1,
        )
    texture = drape_texture(hazard)
    rows, cols = texture.shape[:2]
    # Texture coordinates of the padded picture: the map's box maps to pixels 1 .. n-1.
    u = (1 + (ground.points[:, 0] - xmin) / (xmax - xmin) * (cols - 2)) / cols
    v = (1 + (ground.points[:, 1] - ymin) / (ymax - ymin) * (rows - 2)) / rows
    ground.active_texture_coordinates = np.column_stack([u, v]).astype(np.float32)
    tex = pv.Texture(np.flipud(texture))  # picture rows run north to south, v runs south-north
    tex.repeat = False
    tex.interpolate = False
    plotter = pv.Plotter(off_screen=True, window_size=(quality.width, quality.height))
    try:
        plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        plotter.add_mesh(ground, texture=tex, lighting=True)
        if scene.buildings is not None:
            plotter.add_mesh(scene.buildings, color=BUILDING_COLOUR)
        font = max(8, quality.height // 36)
        if hazard.values is not None:
            # The colour bar belongs to an invisible actor that carries the map's colour range.
            low, high = hazard.values
            probe = pv.PolyData(np.zeros((2, 3)))
            probe["value"] = np.array([low, high])
            plotter.add_mesh(
                probe,
                scalars="value",
                cmap=_bar_cmap(),
                clim=(low, high),
                opacity=0.0,
                scalar_bar_args={
                    "title": hazard.title,
                    "vertical": True,
                    "position_x": 0.88,
                    "position_y": 0.1,
                    "height": 0.8,
                    "width": 0.05,
                    "color": "black",
                    "title_font_size": font,
                    "label_font_size": font,
                    "fmt": "%.2f",
                },
            )
        plotter.add_text(hazard.title, position="upper_left", font_size=font, color="black")
        pose = camera_pose(MAP_CAMERA, scene, quality.width / quality.height, 0.0)
        plotter.camera.position = pose.position
        plotter.camera.focal_point = pose.focal_point
        plotter.camera.up = pose.view_up
        plotter.camera.view_angle = pose.view_angle_deg
        plotter.reset_camera_clipping_range()
        with atomic_path(out) as tmp:
            plotter.screenshot(tmp)
    finally:
        plotter.close()
    return out


def _bar_cmap():
    """The colour bar's map: the part of ``MAP_CMAP`` used for wet cells (30 % .. 100 %)."""
    import matplotlib
    from matplotlib.colors import ListedColormap

    return ListedColormap(matplotlib.colormaps[MAP_CMAP](np.linspace(0.3, 1.0, 256)))
