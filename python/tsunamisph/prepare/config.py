"""The typed configuration of ``tsunamisph prepare`` (a TOML file).

Every table rejects unknown keys (``extra="forbid"``), every quantity states its unit in its
description, options are string enums. ``docs/prepare-config.md`` is generated from these types
(``python -m tsunamisph.prepare.schema``) and checked for drift by the tests.

Relative paths are relative to the folder of the configuration file.
"""

from __future__ import annotations

import tomllib
from enum import StrEnum
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from tsunamisph.errors import InputError
from tsunamisph.gis.crs import LOCAL, is_local


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", use_enum_values=False)


# --- enums -------------------------------------------------------------------------------------


class TerrainSource(StrEnum):
    dem = "dem"
    flat = "flat"


class DemFormat(StrEnum):
    auto = "auto"
    raster = "raster"
    gsi_xml = "gsi_xml"
    plateau_tin = "plateau_tin"


class Resampling(StrEnum):
    bilinear = "bilinear"
    average = "average"
    nearest = "nearest"
    cubic = "cubic"


class NodataPolicy(StrEnum):
    error = "error"
    fill = "fill"
    constant = "constant"


class BuildingFormat(StrEnum):
    auto = "auto"
    vector = "vector"
    csv_rings = "csv_rings"
    gsi_xml = "gsi_xml"
    plateau = "plateau"


class GroundReference(StrEnum):
    min = "min"
    mean = "mean"
    max = "max"


class InvalidPolicy(StrEnum):
    repair = "repair"
    error = "error"


class OverlapPolicy(StrEnum):
    merge = "merge"
    report = "report"
    error = "error"


class HeightPolicy(StrEnum):
    error = "error"
    fallback = "fallback"


class BuildingFill(StrEnum):
    shell = "shell"
    solid = "solid"


class WaterKind(StrEnum):
    block = "block"
    still = "still"


class SideFace(StrEnum):
    """A side of the region's bounding box (model axes)."""

    x_min = "x_min"
    x_max = "x_max"
    y_min = "y_min"
    y_max = "y_max"


# --- tables ------------------------------------------------------------------------------------


class RegionConfig(_Strict):
    """The area to model: a box or a polygon, in any CRS."""

    crs: str = Field(
        description="CRS of `bbox`/`polygon` coordinates, e.g. `EPSG:4326`; `local` (plain "
        'metres of a laboratory frame) when the top-level `crs = "local"`.'
    )
    bbox: tuple[float, float, float, float] | None = Field(
        None, description="`[xmin, ymin, xmax, ymax]` in `crs` units (m or degrees)."
    )
    polygon: list[tuple[float, float]] | None = Field(
        None, description="Outline `[[x, y], ...]` in `crs` units (at least 3 points)."
    )

    @model_validator(mode="after")
    def _one_shape(self) -> RegionConfig:
        _check_shape(self.bbox, self.polygon, required=True)
        return self


class TerrainConfig(_Strict):
    """The ground: a DEM (one or several tiles, mosaicked) or a flat plane."""

    source: TerrainSource = Field(
        TerrainSource.dem, description="`dem`: read `files`; `flat`: a plane at `elevation`."
    )
    files: list[Path] = Field(
        default_factory=list,
        description="DEM files: GeoTIFF or any GDAL raster, ESRI ASCII grid, GSI FG-GML DEM XML, "
        "PLATEAU TIN CityGML. Several tiles are mosaicked (earlier files win where they overlap).",
    )
    format: DemFormat = Field(DemFormat.auto, description="Reader; `auto` decides per file.")
    crs: str | None = Field(
        None,
        description="CRS of DEM files that carry none (an error if a file states another); "
        'with `crs = "local"` it is `local`: the files must carry no CRS.',
    )
    resolution: float | None = Field(
        None, gt=0, description="Analysis grid cell size (m); default: the particle spacing."
    )
    resampling: Resampling = Field(
        Resampling.bilinear, description="How the DEM is resampled to the analysis grid."
    )
    nodata: NodataPolicy = Field(
        NodataPolicy.fill,
        description="No-data cells inside the region: `error` refuses; `fill` interpolates from "
        "the neighbours (GDAL fillnodata) with a warning; `constant` sets `nodata_value`.",
    )
    nodata_value: float | None = Field(
        None, description='Elevation (m) given to no-data cells when `nodata = "constant"`.'
    )
    max_nodata_fraction: float = Field(
        0.1, ge=0, le=1, description="`fill` refuses when more than this fraction is missing (-)."
    )
    elevation: float = Field(0.0, description="Elevation of the `flat` terrain (m).")

    @model_validator(mode="after")
    def _consistent(self) -> TerrainConfig:
        if self.source == TerrainSource.dem and not self.files:
            raise ValueError('terrain.files is empty (give DEM files or source = "flat")')
        if self.nodata == NodataPolicy.constant and self.nodata_value is None:
            raise ValueError('nodata = "constant" needs nodata_value (m)')
        return self


class BuildingsConfig(_Strict):
    """Building footprints and heights, extruded from the ground."""

    files: list[Path] = Field(
        description="Footprint files: Shapefile/GeoJSON/GeoPackage (any OGR vector), CSV rings "
        "(one `x,y` ring per file, globs allowed), GSI FG-GML `BldA`, PLATEAU CityGML `bldg`."
    )
    format: BuildingFormat = Field(BuildingFormat.auto, description="Reader; `auto` per file.")
    crs: str | None = Field(
        None,
        description="CRS of files that carry none (CSV rings always need it); with "
        '`crs = "local"` it is `local`: the files must carry no CRS.',
    )
    layer: str | None = Field(None, description="Layer name in multi-layer vector files.")
    id_attribute: str | None = Field(None, description="Attribute used as the building id.")
    height_attribute: str = Field("height", description="Attribute holding the height (m).")
    storeys_attribute: str | None = Field(
        "storeys", description="Attribute holding the storey count, used when height is missing."
    )
    storey_height: float = Field(3.0, gt=0, description="Height of one storey (m).")
    default_height: float | None = Field(
        None, gt=0, description="Height (m) of buildings with neither height nor storeys."
    )
    bad_height: HeightPolicy = Field(
        HeightPolicy.error,
        description="A zero/negative height: `error` refuses, `fallback` uses storeys/default.",
    )
    burial_depth: float = Field(
        5.0, ge=0, description="How far the base is pushed below the lowest ground (m)."
    )
    ground: GroundReference = Field(
        GroundReference.min,
        description="Ground level the height is measured from: min/mean/max of the terrain "
        "under the footprint.",
    )
    invalid: InvalidPolicy = Field(
        InvalidPolicy.repair,
        description="Self-intersecting footprints: `repair` (shapely make_valid, warning) or "
        "`error`.",
    )
    overlaps: OverlapPolicy = Field(
        OverlapPolicy.merge,
        description="Overlapping footprints: `merge` (union, tallest height, warning), `report` "
        "(keep, the first one owns the shared particles) or `error`.",
    )
    min_area: float = Field(
        1.0, ge=0, description="Footprints smaller than this are dropped with a warning (m^2)."
    )


class BoundaryConfig(_Strict):
    """Wall (boundary) particles: terrain, buildings and the side walls of a tank."""

    layers: int = Field(
        3,
        ge=1,
        le=20,
        description="Wall thickness in particle layers (-): at least the kernel "
        "support radius divided by the spacing.",
    )
    building_fill: BuildingFill = Field(
        BuildingFill.shell,
        description="`shell`: `layers` layers inside walls and roof; `solid`: the whole building.",
    )
    side_walls: list[SideFace] = Field(
        default_factory=list,
        description="Sides of the region's bounding box closed by a vertical wall (a wave "
        'tank), e.g. `["y_min", "y_max"]`; `layers` layers outside the region, from below '
        "the terrain up to `side_wall_top`. The region must fill its bounding box.",
    )
    side_wall_top: float | None = Field(
        None,
        description="Elevation of the top of the side walls (m, vertical datum of the DEM); "
        "needed with `side_walls`, above the ground along every chosen side.",
    )

    @model_validator(mode="after")
    def _walls(self) -> BoundaryConfig:
        if len(set(self.side_walls)) != len(self.side_walls):
            raise ValueError("side_walls names a side twice")
        if self.side_walls and self.side_wall_top is None:
            raise ValueError("side_walls need side_wall_top (m)")
        if self.side_wall_top is not None and not self.side_walls:
            raise ValueError("side_wall_top is given but side_walls is empty")
        return self


class WaterBodyConfig(_Strict):
    """One body of initial water."""

    name: str = Field("water", description="Name used in the report.")
    kind: WaterKind = Field(
        description="`block`: a tsunami block with an initial velocity; `still`: water at rest "
        "below `surface_elevation` (sea, river)."
    )
    crs: str | None = Field(
        None, description="CRS of `bbox`/`polygon`; default: region.crs (`local` in a local model)."
    )
    bbox: tuple[float, float, float, float] | None = Field(
        None, description="`[xmin, ymin, xmax, ymax]`; default (still water only): the region."
    )
    polygon: list[tuple[float, float]] | None = Field(None, description="Outline `[[x, y], ...]`.")
    surface_elevation: float | None = Field(
        None, description="Water-surface elevation (m, vertical datum of the DEM)."
    )
    depth: float | None = Field(
        None, gt=0, description="Block only: water thickness above the local ground (m)."
    )
    velocity: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="Initial velocity `[u, v, w]` (m/s), block only."
    )
    long_wave_direction: tuple[float, float] | None = Field(
        None,
        description="Block only: horizontal direction `[dx, dy]` (model CRS axes); the speed is "
        "the long-wave celerity sqrt(g h), h = depth (or the mean water height of the block).",
    )

    @model_validator(mode="after")
    def _consistent(self) -> WaterBodyConfig:
        _check_shape(self.bbox, self.polygon, required=self.kind == WaterKind.block)
        if self.kind == WaterKind.still:
            if self.surface_elevation is None:
                raise ValueError("still water needs surface_elevation (m)")
            if self.depth is not None or self.long_wave_direction is not None:
                raise ValueError("still water takes neither depth nor long_wave_direction")
            if any(self.velocity):
                raise ValueError("still water has no velocity")
        else:
            if (self.surface_elevation is None) == (self.depth is None):
                raise ValueError("a block needs exactly one of surface_elevation or depth (m)")
            if self.long_wave_direction is not None:
                if any(self.velocity):
                    raise ValueError("give velocity or long_wave_direction, not both")
                if self.long_wave_direction[0] == 0 and self.long_wave_direction[1] == 0:
                    raise ValueError("long_wave_direction is the zero vector")
        return self


class WaterConfig(_Strict):
    """Initial water (fluid particles)."""

    clearance: float = Field(
        0.5,
        ge=0,
        le=2,
        description="Minimum distance of a water particle from building and side-wall surfaces, in "
        "spacings (-); the ground cuts the lattice columns instead (sites above it are water).",
    )
    gravity: float = Field(9.81, gt=0, description="g for the long-wave celerity (m/s^2).")
    bodies: list[WaterBodyConfig] = Field(default_factory=list, description="The water bodies.")


class OutputConfig(_Strict):
    """What is written besides the model."""

    preview: bool = Field(True, description="Render preview.png offscreen.")
    preview_size: tuple[int, int] = Field((1600, 1000), description="Preview size (pixels).")
    building_files: bool = Field(True, description="Write one STL per building as well.")


class PrepareConfig(_Strict):
    """``tsunamisph prepare`` configuration (GIS -> geometry -> analysis model)."""

    spacing: float = Field(gt=0, description="Particle spacing dx (m).")
    crs: str = Field(
        "auto",
        description="Model CRS (metric, projected), e.g. `EPSG:6677`; `auto`: the JGD2011 plane "
        "rectangular zone in Japan, else the WGS 84 UTM zone, of the region's centre; `local`: "
        "plain metres of a laboratory frame, no reprojection (then every CRS of the "
        "configuration is `local` and input files carry no CRS).",
    )
    region: RegionConfig
    terrain: TerrainConfig
    buildings: BuildingsConfig | None = None
    boundary: BoundaryConfig = Field(default_factory=BoundaryConfig)
    water: WaterConfig = Field(default_factory=WaterConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)

    @property
    def resolution(self) -> float:
        return self.terrain.resolution or self.spacing


def _check_shape(bbox, polygon, *, required: bool) -> None:
    if bbox is not None and polygon is not None:
        raise ValueError("give bbox or polygon, not both")
    if bbox is None and polygon is None:
        if required:
            raise ValueError("give bbox = [xmin, ymin, xmax, ymax] or polygon = [[x, y], ...]")
        return
    if bbox is not None and not (bbox[0] < bbox[2] and bbox[1] < bbox[3]):
        raise ValueError(f"empty bbox {list(bbox)}: need xmin < xmax and ymin < ymax")
    if polygon is not None and len(polygon) < 3:
        raise ValueError("a polygon needs at least 3 points")


# --- loading -----------------------------------------------------------------------------------


def _stated_crs(cfg: PrepareConfig) -> list[tuple[str, str]]:
    """(field, value) of every CRS the configuration states, the top-level one first."""
    out = [("crs", cfg.crs), ("region.crs", cfg.region.crs)]
    if cfg.terrain.crs is not None:
        out.append(("terrain.crs", cfg.terrain.crs))
    if cfg.buildings is not None and cfg.buildings.crs is not None:
        out.append(("buildings.crs", cfg.buildings.crs))
    for n, body in enumerate(cfg.water.bodies):
        if body.crs is not None:
            out.append((f"water.bodies.{n}.crs", body.crs))
    return out


def check_frames(cfg: PrepareConfig, source: str | Path | None = None) -> None:
    """A local model takes only local CRSs, a map model none; in a local model the terrain's and
    the buildings' CRS are local (their files must carry none). Raises :class:`InputError`."""
    stated = _stated_crs(cfg)
    if is_local(cfg.crs):
        for name, value in stated[1:]:
            if not is_local(value):
                raise InputError(
                    f'{name} = {value!r} in a model with crs = "local" (plain laboratory metres, '
                    "no reprojection)",
                    file=source,
                    field=name,
                    fix=f'set {name} = "local", or give crs as a projected CRS or "auto"',
                )
        cfg.terrain.crs = LOCAL
        if cfg.buildings is not None:
            cfg.buildings.crs = LOCAL
        return
    for name, value in stated[1:]:
        if is_local(value):
            raise InputError(
                f'{name} = "local" but crs = {cfg.crs!r}: local (laboratory) coordinates are not '
                "on the Earth and cannot be reprojected",
                file=source,
                field=name,
                fix='set crs = "local" for a laboratory model, or give a real CRS here',
            )


def _resolve(paths: list[Path], base: Path) -> list[Path]:
    out: list[Path] = []
    for p in paths:
        p = Path(p).expanduser()
        p = p if p.is_absolute() else base / p
        if any(ch in p.name for ch in "*?["):
            matches = sorted(p.parent.glob(p.name))
            if not matches:
                raise InputError(f"no file matches {p}", fix="check the path or the pattern")
            out.extend(matches)
        else:
            out.append(p)
    return out


def parse_config(data: dict, *, source: str | Path | None = None, base: Path | None = None):
    """Validate a configuration dictionary; relative paths are taken relative to ``base``."""
    try:
        cfg = PrepareConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"]) or None
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
            fix = "remove it or check its spelling (see docs/prepare-config.md)"
        elif err["type"] == "missing":
            msg = "required key is missing"
            fix = "add it (see docs/prepare-config.md)"
        else:
            fix = "see docs/prepare-config.md"
        raise InputError(msg, file=source, field=loc, fix=fix) from None
    check_frames(cfg, source)
    base = base or Path.cwd()
    cfg.terrain.files = _resolve(cfg.terrain.files, base)
    if cfg.buildings is not None:
        cfg.buildings.files = _resolve(cfg.buildings.files, base)
    return cfg


def load_config(path: str | Path) -> PrepareConfig:
    """Read and validate a TOML configuration file (raises :class:`InputError`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the configuration: {exc.strerror}", file=path) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", file=path) from None
    return parse_config(data, source=path, base=path.resolve().parent)
