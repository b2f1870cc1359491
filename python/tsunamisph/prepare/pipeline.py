"""``prepare``: GIS -> geometry -> model, in one call (reference system, tool chain steps 1-5).

1. ``gis``: read and check every input (:mod:`tsunamisph.prepare.inputs`); bad input stops here
   with :class:`~tsunamisph.errors.InputError`, before any long computation and before anything
   is written;
2. ``geometry``: terrain and building meshes and their checks;
3. ``model``: terrain, building, side wall and water particles on one lattice;
4. write everything into a temporary sibling of ``out`` and rename it into place.
"""

from __future__ import annotations

import json
from pathlib import Path

from tsunamisph.gis.crs import crs_label
from tsunamisph.gis.dem import write_geotiff
from tsunamisph.model.building_fill import fill_buildings
from tsunamisph.model.fluid_fill import fill_water
from tsunamisph.model.lattice import make_lattice
from tsunamisph.model.particles import Boundary
from tsunamisph.model.side_walls import fill_side_walls
from tsunamisph.model.terrain_fill import fill_terrain
from tsunamisph.model.writer import write_land_grid, write_model
from tsunamisph.prepare.config import PrepareConfig, load_config
from tsunamisph.prepare.inputs import load_inputs
from tsunamisph.prepare.output import atomic_folder, check_target
from tsunamisph.prepare.preview import render_preview
from tsunamisph.prepare.products import build_meshes, write_footprints, write_meshes
from tsunamisph.prepare.progress import Steps
from tsunamisph.prepare.report import bodies, bounds, make_report


def prepare(
    config: PrepareConfig | str | Path,
    out: str | Path,
    *,
    overwrite: bool = False,
    progress: bool = False,
) -> dict:
    """Build the analysis model in ``out``; returns the report (also ``out/report.json``).

    ``config`` is a :class:`PrepareConfig` or the path of a TOML file. Raises
    :class:`~tsunamisph.errors.InputError` on bad input, leaving ``out`` untouched.
    """
    source = None
    if not isinstance(config, PrepareConfig):
        source = Path(config)
        config = load_config(source)
    out = Path(out)
    check_target(out, overwrite)
    steps = Steps(progress)
    with steps.step("read and check inputs"):  # before the display: errors print alone
        inp = load_inputs(config, source)
    with steps:
        with steps.step("terrain and building meshes"):
            meshes = build_meshes(inp.terrain, inp.buildings)
        lat = make_lattice(inp.region, inp.grid.length, config.spacing, inp.buildings)
        layers = config.boundary.layers
        with steps.step("terrain particles", total=lat.ny) as advance:
            terrain_p = fill_terrain(inp.terrain, lat, inp.buildings, layers, advance)
        with steps.step("building particles", total=len(inp.buildings)) as advance:
            building_p = fill_buildings(
                inp.buildings, inp.terrain, lat, layers, config.boundary.building_fill, advance
            )
        walls = Boundary.empty()
        if config.boundary.side_walls:
            with steps.step("side wall particles"):
                walls = fill_side_walls(config.boundary, inp.terrain, lat, len(inp.buildings) + 1)
        boundary = Boundary.concat([terrain_p, building_p, walls])
        with steps.step("water particles"):
            fluid, water_info = fill_water(
                inp.water, inp.terrain, lat, inp.buildings, config.water, config.boundary.side_walls
            )
        if not inp.water:
            inp.warnings.append("no water body configured: the model has no fluid particles")
        with atomic_folder(out) as tmp, steps.step("write outputs"):
            write_meshes(tmp, meshes, inp.buildings, config.output.building_files)
            model_bounds = bounds(boundary, fluid, inp)
            description = {
                "crs": crs_label(inp.crs),
                "origin": list(inp.origin),
                "spacing": config.spacing,
                "dimension": 3,
                "bounds": model_bounds,
                "layers": layers,
                "bodies": bodies(inp),
            }
            model = write_model(tmp, description, boundary, fluid)
            write_geotiff(inp.terrain, inp.grid, model / "terrain.tif")
            t = inp.terrain
            write_land_grid(model, t.z, t.grid.x0, t.grid.y0, t.grid.res)
            write_footprints(model / "buildings.geojson", inp.buildings, inp.crs, inp.origin)
            renderer = None
            if config.output.preview:
                renderer = render_preview(
                    tmp / "preview.png",
                    meshes.terrain,
                    meshes.buildings,
                    fluid.position,
                    config.output.preview_size,
                    inp.warnings,
                )
            report = make_report(
                inp,
                boundary,
                fluid,
                water_info,
                meshes.checks,
                steps.timings,
                renderer,
                model_bounds,
            )
            if source is not None:
                report["config"] = str(source)
            (tmp / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    report["timings_s"] = steps.timings
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    return report
