"""Per-building loads: the solver's ``hazard/buildings.csv`` joined with the footprints.

``post/buildings.csv``: body, name, max_pressure_pa, t_max_pressure_s, max_horizontal_force_n,
t_max_force_s (empty where the building was never wet). ``post/buildings.geojson``: the
footprints of ``model/buildings.geojson`` (model CRS) with those attributes added.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from tsunamisph.errors import InputError
from tsunamisph.post.maps import footprints
from tsunamisph.post.runfolder import RunInputs

COLUMNS = (
    "max_pressure_pa",
    "t_max_pressure_s",
    "max_horizontal_force_n",
    "t_max_force_s",
)


def read_loads(run: Path) -> list[dict]:
    path = run / "hazard" / "buildings.csv"
    if not path.is_file():
        raise InputError("is missing", file=path, fix="run the case with `tsunamisph run`")
    rows = []
    with path.open() as f:
        for r in csv.DictReader(f):
            row = {"body": int(r["body"]), "name": r["name"]}
            for c in COLUMNS:
                v = float(r[c])
                row[c] = None if math.isnan(v) else v
            rows.append(row)
    return rows


def write_buildings(inp: RunInputs, out: Path) -> tuple[Path, Path, list[dict]]:
    rows = read_loads(inp.run)
    csv_path = out / "buildings.csv"
    with csv_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(("body", "name", *COLUMNS))
        for r in rows:
            w.writerow([r["body"], r["name"], *("" if r[c] is None else r[c] for c in COLUMNS)])
    by_name = {r["name"]: r for r in rows}
    feats = []
    for f in footprints(inp.model_dir):
        props = dict(f["properties"])
        r = by_name.get(props.get("name"), {})
        props.update({c: r.get(c) for c in COLUMNS})
        feats.append({"type": "Feature", "geometry": f["geometry"], "properties": props})
    doc = {
        "type": "FeatureCollection",
        "name": "buildings",
        "crs": {"type": "name", "properties": {"name": inp.crs}},
        "features": feats,
    }
    gj = out / "buildings.geojson"
    gj.write_text(json.dumps(doc) + "\n")
    return csv_path, gj, rows
