"""Per-building loads: the solver's ``hazard/buildings.csv`` joined with the footprints and the
FEMA P-646 / ASCE 7-22 estimate from the run's own flow (:mod:`tsunamisph.post.fema`).

``post/buildings.csv`` (one row per model building, empty where the building was never wet):
the filtered loads a user acts on (``max_pressure_kpa``: the largest mean over a wall patch and
the time window; ``max_force_kn``: the largest window mean of the horizontal pressure force),
where and when, the raw single-particle single-step maxima, and the estimate
(``fema_hydrostatic_kn``, ``fema_hydrodynamic_kn``, ``fema_impulsive_kn``, ``fema_force_kn`` of
the most loaded face, its width, depth and momentum flux, and ``force_over_fema``).
``post/buildings.geojson``: the footprints of ``model/buildings.geojson`` (model CRS) with those
attributes; a model in the laboratory frame gets no ``crs`` member but ``frame`` (plain metres).
Column meanings: docs/post.md, "Building loads"; layouts: docs/formats.md.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import shape

from tsunamisph.errors import InputError
from tsunamisph.post.fema import BAND, building_estimate, face_loads
from tsunamisph.post.maps import footprints
from tsunamisph.post.runfolder import LOCAL_FRAME, RunInputs

#: ``hazard/buildings.csv`` columns read (docs/formats.md), as written by the solver
#: (crates/tsph-run/src/loads/building.rs).
SOLVER_COLUMNS = (
    "max_pressure_pa",
    "t_max_pressure_s",
    "x_max_pressure_m",
    "y_max_pressure_m",
    "z_max_pressure_m",
    "max_horizontal_force_n",
    "t_max_force_s",
    "max_pressure_raw_pa",
    "t_max_pressure_raw_s",
    "max_horizontal_force_raw_n",
    "t_max_force_raw_s",
    "max_pressure_patch_pa",
    "t_max_pressure_patch_s",
    "patch_side_m",
    "window_s",
)

#: ``post/buildings.csv`` columns after ``body, name`` (docs/formats.md).
COLUMNS = (
    "max_pressure_kpa",
    "t_max_pressure_s",
    "max_force_kn",
    "t_max_force_s",
    "max_pressure_raw_kpa",
    "t_max_pressure_raw_s",
    "max_force_raw_kn",
    "t_max_force_raw_s",
    "fema_hydrostatic_kn",
    "fema_hydrodynamic_kn",
    "fema_impulsive_kn",
    "fema_force_kn",
    "force_over_fema",
    "fema_face_azimuth_deg",
    "fema_width_m",
    "fema_depth_m",
    "fema_momentum_flux_m3s2",
    "max_pressure_patch_kpa",
    "t_max_pressure_patch_s",
    "max_pressure_easting_m",
    "max_pressure_northing_m",
    "max_pressure_elevation_m",
    "patch_side_m",
    "window_s",
)


def _value(text: str) -> float | None:
    v = float(text)
    return None if math.isnan(v) else v


def read_loads(run: Path) -> list[dict]:
    """The rows of ``run/hazard/buildings.csv`` (None for NaN: never wet)."""
    path = run / "hazard" / "buildings.csv"
    if not path.is_file():
        raise InputError("is missing", file=path, fix="run the case with `tsunamisph run`")
    rows = []
    with path.open() as f:
        reader = csv.DictReader(f)
        missing = [c for c in SOLVER_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(
                f"has no column {', '.join(missing)} (written by an older tsunamisph)",
                file=path,
                fix="run the case again with this version",
            )
        for r in reader:
            row = {"body": int(r["body"]), "name": r["name"]}
            row.update({c: _value(r[c]) for c in SOLVER_COLUMNS})
            rows.append(row)
    return rows


def _scaled(v: float | None, k: float) -> float | None:
    return None if v is None else v * k


def building_rows(inp: RunInputs) -> list[dict]:
    """One row per building with the :data:`COLUMNS` (None where undefined)."""
    solver = read_loads(inp.run)
    e0, n0, z0 = inp.origin
    physics = inp.case.get("physics", {})
    rho = float(physics.get("rho0", 1000.0))
    g = float(physics.get("gravity", 9.81))
    dx = float(inp.model.get("spacing", inp.land.cell_size))
    band = BAND * max(inp.land.cell_size, dx)
    polys = {}
    for f in footprints(inp.model_dir):
        name = f["properties"].get("name")
        # Footprints in the model CRS -> model coordinates (plan only).
        polys[name] = shapely.transform(shape(f["geometry"]), lambda c: c - np.array([e0, n0]))
    rows = []
    for s in solver:
        r: dict = {"body": s["body"], "name": s["name"]}
        r["max_pressure_kpa"] = _scaled(s["max_pressure_pa"], 1e-3)
        r["t_max_pressure_s"] = s["t_max_pressure_s"]
        r["max_force_kn"] = _scaled(s["max_horizontal_force_n"], 1e-3)
        r["t_max_force_s"] = s["t_max_force_s"]
        r["max_pressure_raw_kpa"] = _scaled(s["max_pressure_raw_pa"], 1e-3)
        r["t_max_pressure_raw_s"] = s["t_max_pressure_raw_s"]
        r["max_force_raw_kn"] = _scaled(s["max_horizontal_force_raw_n"], 1e-3)
        r["t_max_force_raw_s"] = s["t_max_force_raw_s"]
        r["max_pressure_patch_kpa"] = _scaled(s["max_pressure_patch_pa"], 1e-3)
        r["t_max_pressure_patch_s"] = s["t_max_pressure_patch_s"]
        for key, v, o in (
            ("max_pressure_easting_m", s["x_max_pressure_m"], e0),
            ("max_pressure_northing_m", s["y_max_pressure_m"], n0),
            ("max_pressure_elevation_m", s["z_max_pressure_m"], z0),
        ):
            r[key] = None if v is None else v + o
        r["patch_side_m"], r["window_s"] = s["patch_side_m"], s["window_s"]
        est = None
        if s["name"] in polys:
            loads = face_loads(
                polys[s["name"]],
                inp.land,
                inp.grids["max_depth"],
                inp.grids["max_momentum_flux"],
                band=band,
                rho=rho,
                g=g,
            )
            est = building_estimate(loads)
        wet = est is not None and est.force > 0.0
        r["fema_hydrostatic_kn"] = est.hydrostatic / 1e3 if wet else None
        r["fema_hydrodynamic_kn"] = est.hydrodynamic / 1e3 if wet else None
        r["fema_impulsive_kn"] = est.impulsive / 1e3 if wet else None
        r["fema_force_kn"] = est.force / 1e3 if wet else None
        r["fema_face_azimuth_deg"] = est.azimuth if wet else None
        r["fema_width_m"] = est.width if wet else None
        r["fema_depth_m"] = est.depth if wet else None
        r["fema_momentum_flux_m3s2"] = est.momentum_flux if wet else None
        f_sim, f_est = r["max_force_kn"], r["fema_force_kn"]
        r["force_over_fema"] = f_sim / f_est if (f_sim is not None and f_est) else None
        rows.append(r)
    return rows


def write_buildings(inp: RunInputs, out: Path) -> tuple[Path, Path, list[dict]]:
    rows = building_rows(inp)
    csv_path = out / "buildings.csv"
    tmp = csv_path.with_name(f".{csv_path.name}.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(("body", "name", *COLUMNS))
        for r in rows:
            w.writerow([r["body"], r["name"], *("" if r[c] is None else r[c] for c in COLUMNS)])
    tmp.replace(csv_path)
    by_name = {r["name"]: r for r in rows}
    feats = []
    for f in footprints(inp.model_dir):
        props = dict(f["properties"])
        r = by_name.get(props.get("name"), {})
        props.update({c: r.get(c) for c in COLUMNS})
        feats.append({"type": "Feature", "geometry": f["geometry"], "properties": props})
    doc: dict = {"type": "FeatureCollection", "name": "buildings"}
    if inp.local:
        doc["frame"] = LOCAL_FRAME
    else:
        doc["crs"] = {"type": "name", "properties": {"name": inp.crs}}
    doc["features"] = feats
    gj = out / "buildings.geojson"
    tmp = gj.with_name(f".{gj.name}.tmp")
    tmp.write_text(json.dumps(doc) + "\n")
    tmp.replace(gj)
    return csv_path, gj, rows
