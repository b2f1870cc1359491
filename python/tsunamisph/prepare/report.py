"""``report.json`` and the ``bodies`` list of ``model.json``."""

from __future__ import annotations

import numpy as np
from pyproj import Transformer

from tsunamisph import __version__ as _version
from tsunamisph.gis.crs import crs_label, is_local
from tsunamisph.model.particles import Boundary, Fluid
from tsunamisph.model.side_walls import side_wall_bodies
from tsunamisph.prepare.inputs import Inputs


def bodies(inp: Inputs) -> list[dict]:
    out = [{"id": 0, "name": "terrain", "kind": "terrain"}]
    for b in inp.buildings:
        out.append(
            {
                "id": b.body,
                "name": b.name,
                "kind": "building",
                "height": b.height,
                "ground": b.ground,
                "base": b.base,
                "top": b.top,
                "source_id": b.source_id,
            }
        )
    sides = inp.config.boundary.side_walls
    return out + side_wall_bodies(sides, len(inp.buildings) + 1)


def bounds(boundary: Boundary, fluid: Fluid, inp: Inputs) -> list[list[float]]:
    """The box of the terrain grid and of every particle (side walls stand outside the grid)."""
    lx, ly = inp.grid.length
    zs = inp.terrain.z
    lo = np.array([0.0, 0.0, zs.min()])
    hi = np.array([lx, ly, zs.max()])
    pts = [a for a in (boundary.position, fluid.position) if len(a)]
    if pts:
        allp = np.vstack(pts)
        lo, hi = np.minimum(lo, allp.min(axis=0)), np.maximum(hi, allp.max(axis=0))
    return [[float(v) for v in lo], [float(v) for v in hi]]


def duplicate_sites(boundary: Boundary, fluid: Fluid, dx: float) -> int:
    """Lattice sites used twice (by two bodies, or by a wall and the water): must be 0."""
    p = np.vstack([boundary.position, fluid.position])
    if not len(p):
        return 0
    key = np.round(p / dx - 0.5).astype(np.int64)
    key -= key.min(axis=0)
    span = key.max(axis=0) + 1
    lin = (key[:, 2] * span[1] + key[:, 1]) * span[0] + key[:, 0]
    return int(len(lin) - len(np.unique(lin)))


def make_report(
    inp: Inputs,
    boundary: Boundary,
    fluid: Fluid,
    water: list[dict],
    checks: dict,
    timings: dict,
    preview: str | None,
    model_bounds,
) -> dict:
    g = inp.grid
    lx, ly = g.length
    lonlat_bbox = None  # the local frame is not on the Earth
    if not is_local(inp.crs):
        to_ll = Transformer.from_crs(inp.crs, "EPSG:4326", always_xy=True)
        lon, lat = to_ll.transform([g.x0, g.x0 + lx], [g.y0, g.y0 + ly])
        lonlat_bbox = [min(lon), min(lat), max(lon), max(lat)]
    body_list = bodies(inp)
    counts = np.bincount(boundary.body, minlength=len(body_list))
    nb = len(inp.buildings)
    for entry in body_list:
        entry["particles"] = int(counts[entry["id"]])
    dx = inp.config.spacing
    return {
        "tsunamisph_version": _version,
        "crs": crs_label(inp.crs),
        "crs_name": inp.crs.name,
        "origin": list(inp.origin),
        "spacing": dx,
        "terrain_resolution": g.res,
        "layers": inp.config.boundary.layers,
        "extent": {
            "model": model_bounds,
            "crs_bbox": [g.x0, g.y0, g.x0 + lx, g.y0 + ly],
            "lonlat_bbox": lonlat_bbox,
            "region_area_m2": float(inp.region.area),
        },
        "terrain": {
            "nodes": [g.ny + 1, g.nx + 1],
            "z_min": float(inp.terrain.z.min()),
            "z_max": float(inp.terrain.z.max()),
            "filled_nodes": inp.terrain.filled_nodes,
            "sources": inp.terrain.sources,
        },
        "particles": {
            "boundary": len(boundary),
            "terrain": int(counts[0]),
            "buildings": int(counts[1 : nb + 1].sum()),
            "side_walls": int(counts[nb + 1 :].sum()),
            "fluid": len(fluid),
            "total": len(boundary) + len(fluid),
            "duplicate_sites": duplicate_sites(boundary, fluid, dx),
        },
        "bodies": body_list,
        "water": water,
        "mesh_checks": checks,
        "preview": preview,
        "timings_s": timings,
        "warnings": inp.warnings,
    }
