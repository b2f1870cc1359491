"""Evacuation sites (case ``[[evacuation_site]]``, polygons in model coordinates): reached or
not, maximum depth and first arrival, from the hazard grids.

A site's cells are the land cells whose centre lies inside its polygon (the cell under the
polygon's representative point when none does). Reached: the largest maximum depth of those
cells exceeds the arrival threshold; first arrival: the earliest arrival time among them.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from tsunamisph.errors import InputError
from tsunamisph.post.runfolder import RunInputs


def site_cells(inp: RunInputs, poly: Polygon) -> np.ndarray:
    x, y = inp.land.centres()
    inside = shapely.contains_xy(poly, x, y)
    if not inside.any():
        p = poly.representative_point()
        g = inp.land
        i = int((p.x - g.origin[0]) // g.cell_size)
        j = int((p.y - g.origin[1]) // g.cell_size)
        if 0 <= i < g.nx and 0 <= j < g.ny:
            inside[j, i] = True
    return inside


def evaluate_sites(inp: RunInputs) -> list[dict]:
    rows = []
    for k, s in enumerate(inp.case.get("evacuation_site", [])):
        poly = Polygon(s["polygon"])
        if not poly.is_valid:
            raise InputError(
                f"is not a valid polygon ({shapely.is_valid_reason(poly)})",
                file=inp.run / "case.toml",
                field=f"evacuation_site[{k}].polygon",
            )
        cells = site_cells(inp, poly)
        depth = inp.grids["max_depth"][cells]
        arrival = inp.grids["arrival_time"][cells]
        dmax = float(np.nanmax(depth)) if np.isfinite(depth).any() else math.nan
        first = float(np.nanmin(arrival)) if np.isfinite(arrival).any() else math.nan
        rows.append(
            {
                "name": s["name"],
                "reached": bool(dmax > inp.threshold),
                "max_depth_m": dmax,
                "first_arrival_s": first,
                "cells": int(cells.sum()),
                "ground_min_m": float(np.nanmin(inp.ground[cells])) if cells.any() else math.nan,
            }
        )
    return rows


def write_sites(rows: list[dict], path: Path) -> Path:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(("name", "reached", "max_depth_m", "first_arrival_s", "cells", "ground_min_m"))
        for r in rows:
            w.writerow(
                [
                    r["name"],
                    "yes" if r["reached"] else "no",
                    r["max_depth_m"],
                    "" if math.isnan(r["first_arrival_s"]) else r["first_arrival_s"],
                    r["cells"],
                    r["ground_min_m"],
                ]
            )
    return path
