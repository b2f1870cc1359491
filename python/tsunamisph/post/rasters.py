"""The hazard grids as GeoTIFFs in the model CRS (they open in QGIS).

Georeferencing: model coordinates + the model.json origin = CRS coordinates; the rasters are
north-up, pixel (row r, column i) is land cell (i, ny - 1 - r), so the transform is
``from_origin(ox + E0, oy + ny s + N0, s, s)`` with (ox, oy) the land grid's lower-left corner.
A model in the laboratory frame (``crs = "local"``) gets rasters without a CRS, the same
transform in its plain metres, and the tag ``frame`` = :data:`LOCAL_FRAME` saying so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from rasterio.transform import from_origin

from tsunamisph.post.runfolder import LOCAL_FRAME, RunInputs

#: Band descriptions and units of the products.
PRODUCTS = {
    "max_depth": ("maximum inundation depth (window mean of the standing water)", "m"),
    "max_speed": ("maximum flow speed", "m/s"),
    "max_momentum_flux": ("maximum momentum flux h u^2 (window mean)", "m^3/s^2"),
    "arrival_time": ("first time the depth exceeds the arrival threshold", "s"),
    "inundated": ("1 = maximum depth above the arrival threshold, 0 = dry", ""),
    "max_depth_raw": ("maximum column depth of single steps (splashes included)", "m"),
    "max_momentum_flux_raw": ("maximum momentum flux h u^2 of single steps", "m^3/s^2"),
}
NODATA_U8 = 255


def transform(inp: RunInputs):
    g = inp.land
    e0, n0, _ = inp.origin
    return from_origin(
        g.origin[0] + e0, g.origin[1] + g.ny * g.cell_size + n0, g.cell_size, g.cell_size
    )


def inundated(inp: RunInputs) -> np.ndarray:
    """uint8 (ny, nx): 1 inundated, 0 dry, 255 outside the data."""
    d = inp.grids["max_depth"]
    out = np.where(d > inp.threshold, 1, 0).astype(np.uint8)
    out[np.isnan(d)] = NODATA_U8
    return out


def write_geotiff(path: Path, inp: RunInputs, name: str, data: np.ndarray) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    is_u8 = data.dtype == np.uint8
    with rasterio.open(
        tmp,
        "w",
        driver="GTiff",
        width=inp.land.nx,
        height=inp.land.ny,
        count=1,
        dtype="uint8" if is_u8 else "float32",
        crs=None if inp.local else inp.crs,
        transform=transform(inp),
        nodata=NODATA_U8 if is_u8 else float("nan"),
        compress="deflate",
    ) as ds:
        ds.write(np.flipud(data if is_u8 else data.astype(np.float32)), 1)
        desc, unit = PRODUCTS[name]
        ds.set_band_description(1, desc)
        if unit:
            ds.set_band_unit(1, unit)
        ds.update_tags(threshold_m=str(inp.threshold))
        if inp.local:
            ds.update_tags(frame=LOCAL_FRAME)
    tmp.replace(path)


def products(inp: RunInputs) -> list[str]:
    """The products of this run: all of :data:`PRODUCTS` whose grids it has."""
    return [p for p in PRODUCTS if p == "inundated" or p in inp.grids]


def write_rasters(inp: RunInputs, out: Path) -> dict[str, Path]:
    paths = {}
    for name in products(inp):
        if name == "inundated":
            continue
        paths[name] = out / f"{name}.tif"
        write_geotiff(paths[name], inp, name, inp.grids[name])
    paths["inundated"] = out / "inundated.tif"
    write_geotiff(paths["inundated"], inp, "inundated", inundated(inp))
    return paths
