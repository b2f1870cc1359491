"""The terrain on the analysis grid: DEM files read, mosaicked, reprojected and resampled.

Readers: any raster GDAL reads (rasterio: GeoTIFF, ESRI ASCII grid with its ``.prj`` ...), GSI
FG-GML DEM XML (:mod:`gsi_dem`) and PLATEAU TIN CityGML (:mod:`plateau_dem`).

Mosaic: rasters are grouped by CRS and pixel size and merged in their own CRS
(``rasterio.merge``, first file wins), so adjacent tiles join without a seam; each group is then
warped once onto the grid nodes (``rasterio.warp.reproject``, the chosen resampling). Earlier groups
win where groups overlap. TIN sources are interpolated linearly on their own triangles.

In the local frame (``crs = "local"``) the rasters carry no CRS and are read as they are: the
same merge and resampling onto the grid nodes, with no reprojection (GDAL is given the same
engineering CRS on both sides, which it does not transform). A file that states a CRS there,
and every GSI or PLATEAU file (they always do), is refused.

Raster edges: a pixel's value holds over its cell, so grid nodes between a raster's outermost
pixel centres and its boundary are inside the data (a region that is the raster's whole extent,
the usual laboratory case). GDAL's warper gives such nodes on the west and north sides values
from the edge pixels but leaves those exactly on the east and south boundary empty; these take
the value of the pixel they lie on (rasters in the model CRS only).

No data (NaN after warping) is refused, filled by GDAL's inverse-distance ``fillnodata`` with a
warning, or set to a constant, as configured; a region with no data at all is always an error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rasterio
import rasterio.merge
from matplotlib.tri import LinearTriInterpolator, Triangulation
from pyproj import CRS, Transformer
from rasterio.errors import RasterioIOError
from rasterio.fill import fillnodata
from rasterio.io import MemoryFile
from rasterio.warp import Resampling as GdalResampling
from rasterio.warp import reproject, transform_bounds

from tsunamisph.errors import InputError
from tsunamisph.gis.crs import is_local, parse_crs
from tsunamisph.gis.gsi_dem import is_gsi_dem, read_gsi_dem
from tsunamisph.gis.plateau_dem import Tin, is_plateau_tin, read_plateau_tin
from tsunamisph.gis.region import Grid
from tsunamisph.prepare.config import DemFormat, NodataPolicy, TerrainConfig, TerrainSource


@dataclass
class Terrain:
    """Terrain heights at the grid nodes, ``z[j, i]`` with row ``j`` from the south (m)."""

    grid: Grid
    z: np.ndarray
    sources: list[str] = field(default_factory=list)
    filled_nodes: int = 0


@dataclass
class _Raster:
    path: Path
    open: Callable[[], rasterio.DatasetReader]
    crs: CRS
    bounds: tuple[float, float, float, float]
    res: tuple[float, float]


def _check_file(path: Path) -> None:
    if not path.is_file():
        raise InputError("file not found", file=path, fix="check terrain.files")


def _not_local(crs: CRS, path: Path) -> InputError:
    return InputError(
        f'the DEM states the CRS {crs.name!r} but the model is local (crs = "local": plain '
        "laboratory metres, no reprojection)",
        file=path,
        field="terrain.crs",
        fix="use a raster without a CRS (e.g. an ESRI ASCII grid without its .prj), or give crs, "
        "region.crs and terrain.crs as map CRSs",
    )


def _raster_crs(ds_crs, cfg: TerrainConfig, path: Path) -> CRS:
    stated = parse_crs(cfg.crs, field="terrain.crs") if cfg.crs else None
    if ds_crs is None:
        if stated is None:
            raise InputError(
                "the DEM has no CRS",
                file=path,
                field="terrain.crs",
                fix='add a .prj/CRS to the file or state terrain.crs (crs = "local" for a '
                "laboratory DEM in plain metres)",
            )
        return stated
    crs = CRS.from_user_input(ds_crs)
    if stated is not None and is_local(stated):
        raise _not_local(crs, path)
    if stated is not None and not stated.equals(crs):
        raise InputError(
            f"terrain.crs = {cfg.crs!r} contradicts the file's CRS {crs.name!r}",
            file=path,
            field="terrain.crs",
            fix="remove terrain.crs or fix the file",
        )
    return crs


def _open_raster(path: Path, cfg: TerrainConfig) -> _Raster:
    try:
        with rasterio.open(path) as ds:
            crs = _raster_crs(ds.crs, cfg, path)
            bounds, res = tuple(ds.bounds), ds.res
    except RasterioIOError as exc:
        raise InputError(f"cannot read the DEM: {exc}", file=path) from None
    return _Raster(path, lambda: rasterio.open(path), crs, bounds, res)


def _gsi_raster(path: Path) -> _Raster:
    tile = read_gsi_dem(path)
    h, w = tile.values.shape
    profile = dict(
        driver="GTiff",
        width=w,
        height=h,
        count=1,
        dtype="float64",
        crs=tile.crs,
        transform=tile.transform,
        nodata=np.nan,
    )
    mem = MemoryFile()
    with mem.open(**profile) as ds:
        ds.write(tile.values, 1)
    bounds = rasterio.transform.array_bounds(h, w, tile.transform)
    west, south, east, north = bounds[0], bounds[1], bounds[2], bounds[3]
    return _Raster(
        path,
        mem.open,
        CRS.from_user_input(tile.crs),
        (west, south, east, north),
        (abs(tile.transform.a), abs(tile.transform.e)),
    )


def _detect(path: Path, fmt: DemFormat) -> DemFormat:
    if fmt != DemFormat.auto:
        return fmt
    if path.suffix.lower() in (".xml", ".gml"):
        if is_gsi_dem(path):
            return DemFormat.gsi_xml
        if is_plateau_tin(path):
            return DemFormat.plateau_tin
        raise InputError(
            "XML file is neither a GSI DEM nor a PLATEAU TIN",
            file=path,
            fix="set terrain.format or give a raster",
        )
    return DemFormat.raster


def _grid_bounds_in(crs: CRS, grid: Grid) -> tuple[float, float, float, float]:
    """The grid's box in ``crs`` (transformed unless it is the grid's own CRS)."""
    gx0, gy0 = grid.x0, grid.y0
    gx1, gy1 = gx0 + grid.length[0], gy0 + grid.length[1]
    if crs.equals(grid.crs):
        return gx0, gy0, gx1, gy1
    return transform_bounds(grid.crs, crs, gx0, gy0, gx1, gy1, densify_pts=21)


def _intersects(bounds, crs: CRS, grid: Grid) -> bool:
    w, s, e, n = _grid_bounds_in(crs, grid)
    return not (bounds[2] <= w or bounds[0] >= e or bounds[3] <= s or bounds[1] >= n)


def _warp_group(group: list[_Raster], grid: Grid, resampling: str) -> np.ndarray:
    """Merge rasters of one CRS/pixel size, then warp onto the grid nodes (north-up, NaN holes)."""
    crs = group[0].crs
    w, s, e, n = _grid_bounds_in(crs, grid)
    datasets = [r.open() for r in group]
    # snap the window to the sources' pixel lattice: merge() then copies pixels, no resampling
    t = datasets[0].transform
    pxx, pxy = abs(t.a), abs(t.e)
    left = t.c + (np.floor((w - t.c) / pxx) - 3) * pxx
    right = t.c + (np.ceil((e - t.c) / pxx) + 3) * pxx
    top = t.f - (np.floor((t.f - n) / pxy) - 3) * pxy
    bottom = t.f - (np.ceil((t.f - s) / pxy) + 3) * pxy
    bounds = (left, bottom, right, top)
    try:
        data, transform = rasterio.merge.merge(
            datasets, bounds=bounds, nodata=np.nan, dtype="float64", masked=False
        )
        src = data[0]
        for ds in datasets:  # a float nodata like -1.7e308 survives as a huge negative value
            if ds.nodata is not None and np.isfinite(ds.nodata):
                src[src == ds.nodata] = np.nan
    finally:
        for ds in datasets:
            ds.close()
    src[np.abs(src) > 1e5] = np.nan
    dst = np.full((grid.ny + 1, grid.nx + 1), np.nan)
    reproject(
        src,
        dst,
        src_transform=transform,
        src_crs=crs,
        src_nodata=np.nan,
        dst_transform=grid.raster_transform(),
        dst_crs=grid.crs,
        dst_nodata=np.nan,
        resampling=getattr(GdalResampling, resampling),
    )
    if crs.equals(grid.crs):
        _outer_edge(dst, src, transform, group, grid)
    return dst


def _outer_edge(dst: np.ndarray, src: np.ndarray, transform, group: list[_Raster], grid: Grid):
    """Give empty grid nodes on a raster's outer edge the value of the pixel they lie on (in place).

    A pixel's value holds over its cell, so a node between the outermost pixel centres and the
    raster's boundary (within half a pixel of it) is inside the data. GDAL's warper leaves the
    nodes exactly on the east and south boundary empty (it samples one past the last pixel).
    Only for rasters in the grid's own CRS, where node and pixel coordinates compare directly;
    ``src`` and ``transform`` are the merged rasters of the group.
    """
    rows, cols = np.nonzero(~np.isfinite(dst))
    if rows.size == 0:
        return
    x = grid.x0 + cols * grid.res
    y = grid.y0 + (grid.ny - rows) * grid.res  # dst is north-up
    for r in group:
        left, bottom, right, top = r.bounds
        px, py = r.res
        tol = 1e-9 * max(px, py)
        inside = (x >= left - tol) & (x <= right + tol) & (y >= bottom - tol) & (y <= top + tol)
        edge = (x < left + px / 2) | (x > right - px / 2) | (y < bottom + py / 2)
        edge |= y > top - py / 2
        sel = inside & edge & ~np.isfinite(dst[rows, cols])
        if not sel.any():
            continue
        ncol, nrow = round((right - left) / px), round((top - bottom) / py)
        ci = np.clip(np.floor((x[sel] - left) / px), 0, ncol - 1)
        ri = np.clip(np.floor((top - y[sel]) / py), 0, nrow - 1)
        xc, yc = left + (ci + 0.5) * px, top - (ri + 0.5) * py  # that pixel's centre
        mc = np.floor((xc - transform.c) / abs(transform.a)).astype(np.int64)
        mr = np.floor((transform.f - yc) / abs(transform.e)).astype(np.int64)
        dst[rows[sel], cols[sel]] = src[mr, mc]


def _tin_on_grid(tin: Tin, grid: Grid) -> np.ndarray:
    """Linear interpolation on the TIN's own triangles (zero-area ones dropped).

    matplotlib refuses some published TINs (duplicate or overlapping triangles); those are then
    interpolated on the Delaunay triangulation of the same vertices (scipy), which is the same
    surface wherever the TIN itself is Delaunay.
    """
    t = Transformer.from_crs(tin.crs, grid.crs, always_xy=True)
    x, y = t.transform(tin.vertices[:, 0], tin.vertices[:, 1])
    x, y = np.asarray(x), np.asarray(y)
    tri = tin.triangles
    area = (x[tri[:, 1]] - x[tri[:, 0]]) * (y[tri[:, 2]] - y[tri[:, 0]]) - (
        x[tri[:, 2]] - x[tri[:, 0]]
    ) * (y[tri[:, 1]] - y[tri[:, 0]])
    tri = tri[np.abs(area) > 1e-6]
    xs = grid.x0 + grid.res * np.arange(grid.nx + 1)
    ys = grid.y0 + grid.res * np.arange(grid.ny + 1)
    gx, gy = np.meshgrid(xs, ys)
    try:
        interp = LinearTriInterpolator(Triangulation(x, y, tri), tin.vertices[:, 2])
        z = np.ma.filled(interp(gx, gy).astype(np.float64), np.nan)
    except (RuntimeError, ValueError):
        from scipy.interpolate import LinearNDInterpolator

        z = LinearNDInterpolator(np.column_stack([x, y]), tin.vertices[:, 2])(gx, gy)
    return np.flipud(z)  # north-up like rasters


def _apply_nodata(z: np.ndarray, cfg: TerrainConfig, warnings: list[str]) -> int:
    missing = ~np.isfinite(z)
    count = int(missing.sum())
    if count == 0:
        return 0
    frac = count / z.size
    what = f"{count} of {z.size} terrain grid nodes ({100 * frac:.1f} %) have no DEM data"
    if cfg.nodata == NodataPolicy.error:
        raise InputError(
            what,
            field="terrain.nodata",
            fix='shrink the region to the data, add DEM tiles, or set nodata = "fill"/"constant"',
        )
    if cfg.nodata == NodataPolicy.constant:
        z[missing] = cfg.nodata_value
        warnings.append(f"{what}: set to nodata_value = {cfg.nodata_value} m")
        return count
    if frac > cfg.max_nodata_fraction:
        raise InputError(
            f"{what}, more than max_nodata_fraction = {cfg.max_nodata_fraction}",
            field="terrain.nodata",
            fix="shrink the region to the data or add DEM tiles",
        )
    valid = (~missing).astype(np.uint8)
    filled = fillnodata(np.where(missing, 0.0, z), mask=valid, max_search_distance=max(z.shape))
    z[missing] = filled[missing]
    if not np.isfinite(z).all():
        raise InputError(f"{what} and could not be filled", field="terrain.nodata")
    warnings.append(f"{what}: filled by inverse-distance interpolation (GDAL fillnodata)")
    return count


def read_terrain(cfg: TerrainConfig, grid: Grid, warnings: list[str]) -> Terrain:
    """The terrain on ``grid`` from the configuration (raises :class:`InputError` early)."""
    if cfg.source == TerrainSource.flat:
        z = np.full((grid.ny + 1, grid.nx + 1), float(cfg.elevation))
        return Terrain(grid, z, ["flat"])
    rasters: list[_Raster] = []
    tins: list[Tin] = []
    for path in cfg.files:
        _check_file(path)
        fmt = _detect(path, cfg.format)
        if fmt == DemFormat.gsi_xml:
            rasters.append(_gsi_raster(path))
        elif fmt == DemFormat.plateau_tin:
            tins.append(read_plateau_tin(path))
        else:
            rasters.append(_open_raster(path, cfg))
        read = rasters[-1] if fmt != DemFormat.plateau_tin else tins[-1]
        if is_local(grid.crs) and not is_local(read.crs):  # GSI and PLATEAU state their CRS
            raise _not_local(read.crs, path)
    inside = [r for r in rasters if _intersects(r.bounds, r.crs, grid)]
    tins_in = [t for t in tins if _intersects(_tin_bounds(t), t.crs, grid)]
    if not inside and not tins_in:
        g = grid
        raise InputError(
            f"the region [{g.x0:.1f}, {g.y0:.1f}, {g.x0 + g.length[0]:.1f}, "
            f"{g.y0 + g.length[1]:.1f}] ({g.crs.name}) lies outside all DEM data: "
            + "; ".join(f"{r.path.name}: {_fmt_bounds(r.bounds)}" for r in rasters),
            field="region",
            fix="move the region onto the data or add DEM tiles",
        )
    z = np.full((grid.ny + 1, grid.nx + 1), np.nan)
    groups: dict[tuple, list[_Raster]] = {}
    for r in inside:
        key = (r.crs.to_wkt(), f"{r.res[0]:.6g}", f"{r.res[1]:.6g}")  # tiles of one product
        groups.setdefault(key, []).append(r)
    for group in groups.values():
        part = _warp_group(group, grid, cfg.resampling.value)
        z = np.where(np.isfinite(z), z, part)
    for tin in tins_in:
        z = np.where(np.isfinite(z), z, _tin_on_grid(tin, grid))
    if not np.isfinite(z).any():
        raise InputError(
            "the DEM has no valid value inside the region",
            field="region",
            fix="move the region onto the data",
        )
    z = np.flipud(z).copy()  # row j from the south
    filled = _apply_nodata(z, cfg, warnings)
    return Terrain(grid, z, [str(p) for p in cfg.files], filled)


def _tin_bounds(t: Tin) -> tuple[float, float, float, float]:
    v = t.vertices
    return float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max())


def _fmt_bounds(b) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in b) + "]"


def write_geotiff(terrain: Terrain, grid: Grid, path: Path) -> None:
    """The analysis-grid DEM as a GeoTIFF in the model CRS (pixel centres = grid nodes), without
    a CRS in the local frame.

    ``grid`` is the terrain's grid in absolute model-CRS coordinates (not shifted by the origin).
    """
    g = grid
    crs = None if is_local(g.crs) else g.crs  # local: plain metres, like the input rasters
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=g.nx + 1,
        height=g.ny + 1,
        count=1,
        dtype="float32",
        crs=crs,
        transform=g.raster_transform(),
        nodata=-9999.0,
        compress="deflate",
    ) as ds:
        ds.write(np.flipud(terrain.z).astype(np.float32), 1)
