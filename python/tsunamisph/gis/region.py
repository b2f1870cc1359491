"""The modelled region and the analysis grid it defines in the model CRS.

The region polygon (any CRS) is transformed to the model CRS (edges densified first, so a
geographic box stays a faithful outline). The analysis grid covers its bounding box with square
cells of ``resolution`` metres; grid *nodes* are the terrain vertices. The model origin is the
grid's lower-left node (z origin 0), so model coordinates are ``easting - origin_x`` etc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from pyproj import CRS, Transformer
from shapely.geometry import Polygon, box

from tsunamisph.errors import InputError


@dataclass(frozen=True)
class Grid:
    """A regular grid of ``(ny + 1) x (nx + 1)`` nodes at ``origin + (i, j) * res`` (model CRS).

    Node ``[j, i]`` (row j from the south) is at ``x = x0 + i res``, ``y = y0 + j res``.
    """

    crs: CRS
    x0: float
    y0: float
    res: float
    nx: int  # cells along x
    ny: int  # cells along y

    @property
    def length(self) -> tuple[float, float]:
        return self.nx * self.res, self.ny * self.res

    def raster_transform(self):
        """The affine transform of a north-up raster whose pixel *centres* are the nodes."""
        from rasterio.transform import from_origin

        h = self.res
        return from_origin(self.x0 - h / 2, self.y0 + self.ny * h + h / 2, h, h)


def shape_polygon(bbox, polygon) -> Polygon:
    """A shapely polygon from a config ``bbox`` or ``polygon``."""
    if bbox is not None:
        return box(*bbox)
    return Polygon(polygon)


def to_model(poly: Polygon, src: CRS, dst: CRS, *, what: str, file=None) -> Polygon:
    """Transform a polygon to the model CRS, densifying its edges first."""
    if not poly.is_valid:
        raise InputError(
            f"the {what} polygon is not valid ({shapely.is_valid_reason(poly)})",
            file=file,
            field=what,
            fix="give a simple, non-self-intersecting outline",
        )
    if src.equals(dst):
        return poly
    t = Transformer.from_crs(src, dst, always_xy=True)
    minx, miny, maxx, maxy = poly.bounds
    step = max(maxx - minx, maxy - miny) / 64.0
    dense = shapely.segmentize(poly, step) if step > 0 else poly
    return shapely.transform(dense, lambda xy: np.column_stack(t.transform(xy[:, 0], xy[:, 1])))


def make_grid(region: Polygon, crs: CRS, res: float, *, file=None) -> Grid:
    """The analysis grid over the region's bounds (whole cells, at least 2 x 2)."""
    minx, miny, maxx, maxy = region.bounds
    nx = int(math.floor((maxx - minx) / res + 1e-9))
    ny = int(math.floor((maxy - miny) / res + 1e-9))
    if region.area <= 0 or nx < 2 or ny < 2:
        raise InputError(
            f"the region is empty at this resolution: {maxx - minx:.3g} m x {maxy - miny:.3g} m "
            f"with cells of {res:g} m",
            file=file,
            field="region",
            fix="enlarge the region or reduce terrain.resolution",
        )
    return Grid(crs=crs, x0=float(minx), y0=float(miny), res=float(res), nx=nx, ny=ny)
