"""Stage ``gis``: read and check every input before any long computation.

Produces :class:`Inputs`: the model CRS and origin, the analysis grid, the terrain on it, the
buildings (levels set), the water outlines, all in model coordinates, and the warnings so far.
Everything that can be wrong with the user's data raises :class:`InputError` here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pyproj import CRS
from shapely.affinity import translate
from shapely.geometry import Polygon

from tsunamisph.errors import InputError
from tsunamisph.geometry.extrude import set_levels
from tsunamisph.gis.building_readers import read_footprints
from tsunamisph.gis.crs import choose_model_crs, is_local, lonlat_of, parse_crs
from tsunamisph.gis.dem import Terrain, read_terrain
from tsunamisph.gis.footprints import Building, make_buildings
from tsunamisph.gis.region import Grid, make_grid, shape_polygon, to_model
from tsunamisph.model.side_walls import check_side_walls
from tsunamisph.prepare.budget import check_size
from tsunamisph.prepare.config import PrepareConfig, WaterBodyConfig


@dataclass
class Inputs:
    config: PrepareConfig
    crs: CRS
    origin: tuple[float, float, float]
    grid: Grid  # the analysis grid in absolute model-CRS coordinates
    region: Polygon  # model coordinates (shifted by origin)
    terrain: Terrain
    buildings: list[Building]
    water: list[tuple[WaterBodyConfig, Polygon]]
    centre_lonlat: tuple[float, float] | None  # None in the local frame
    warnings: list[str] = field(default_factory=list)


def _shift(poly, origin) -> Polygon:
    return translate(poly, -origin[0], -origin[1])


def _water_outlines(cfg: PrepareConfig, crs: CRS, origin, region: Polygon, source):
    out = []
    for n, body in enumerate(cfg.water.bodies):
        where = f"water.bodies.{n}"
        if body.bbox is None and body.polygon is None:
            out.append((body, region))
            continue
        src = parse_crs(body.crs or cfg.region.crs, file=source, field=f"{where}.crs")
        poly = to_model(shape_polygon(body.bbox, body.polygon), src, crs, what=where, file=source)
        poly = _shift(poly, origin)
        if not poly.intersects(region) or poly.intersection(region).area <= 0:
            raise InputError(
                f"water body {body.name!r} lies outside the region",
                file=source,
                field=where,
                fix="move its bbox/polygon into the region (check its crs)",
            )
        out.append((body, poly))
    return out


def _centre_lonlat(region: Polygon, cfg: PrepareConfig, source) -> tuple[float, float]:
    c = region.centroid
    lon, lat = lonlat_of(parse_crs(cfg.region.crs), c.x, c.y)
    if not (-180 <= lon <= 180 and -90 <= lat <= 90):
        raise InputError(
            f"the region centre ({c.x}, {c.y}) is not on Earth in {cfg.region.crs}",
            file=source,
            field="region",
            fix="check region.crs",
        )
    return lon, lat


def load_inputs(cfg: PrepareConfig, source: str | Path | None = None) -> Inputs:
    """Read and check all inputs (raises :class:`InputError`)."""
    warnings: list[str] = []
    region_crs = parse_crs(cfg.region.crs, file=source, field="region.crs")
    region_src = shape_polygon(cfg.region.bbox, cfg.region.polygon)
    centre = None if is_local(region_crs) else _centre_lonlat(region_src, cfg, source)
    crs = choose_model_crs(cfg.crs, *(centre or (0.0, 0.0)), file=source)
    region_abs = to_model(region_src, region_crs, crs, what="region", file=source)
    grid = make_grid(region_abs, crs, cfg.resolution, file=source)
    check_size(
        region_abs.area,
        (grid.nx + 1) * (grid.ny + 1),
        cfg.spacing,
        cfg.resolution,
        cfg.boundary.layers,
        file=source,
    )
    origin = (grid.x0, grid.y0, 0.0)
    region = _shift(region_abs, origin)
    local = Grid(crs=crs, x0=0.0, y0=0.0, res=grid.res, nx=grid.nx, ny=grid.ny)
    terrain = read_terrain(cfg.terrain, grid, warnings)
    terrain = Terrain(local, terrain.z, terrain.sources, terrain.filled_nodes)
    buildings: list[Building] = []
    if cfg.buildings is not None:
        files = read_footprints(cfg.buildings)
        buildings = make_buildings(files, cfg.buildings, crs, origin[:2], region, warnings)
        set_levels(buildings, terrain, cfg.buildings)
    check_side_walls(cfg.boundary, region, terrain, cfg.spacing, source)
    water = _water_outlines(cfg, crs, origin, region, source)
    return Inputs(cfg, crs, origin, grid, region, terrain, buildings, water, centre, warnings)
