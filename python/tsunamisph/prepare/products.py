"""Stage ``geometry`` outputs: terrain and building STL, mesh checks, footprints GeoJSON."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely.affinity import translate
from shapely.geometry import mapping

from tsunamisph.geometry.checks import check_closed, check_terrain, summarise
from tsunamisph.geometry.extrude import building_mesh
from tsunamisph.geometry.stl import write_stl
from tsunamisph.geometry.terrain import terrain_mesh
from tsunamisph.gis.crs import crs_label
from tsunamisph.gis.dem import Terrain
from tsunamisph.gis.footprints import Building


@dataclass
class Meshes:
    terrain: tuple[np.ndarray, np.ndarray]
    buildings: list[tuple[np.ndarray, np.ndarray]]
    checks: dict


def build_meshes(terrain: Terrain, buildings: list[Building]) -> Meshes:
    tv, tf = terrain_mesh(terrain)
    meshes = [building_mesh(b) for b in buildings]
    per = []
    for b, (v, f) in zip(buildings, meshes, strict=True):
        c = check_closed(v, f)
        c["body"] = b.body
        c["expected_volume"] = float(b.footprint.area * (b.top - b.base))
        per.append(c)
    checks = {"terrain": check_terrain(tv, tf), "buildings": summarise(per), "per_building": per}
    return Meshes((tv, tf), meshes, checks)


def write_meshes(folder: Path, meshes: Meshes, buildings: list[Building], per_building: bool):
    geo = folder / "geometry"
    geo.mkdir(parents=True, exist_ok=True)
    tv, tf = meshes.terrain
    write_stl(geo / "terrain.stl", tv, tf, name="terrain")
    if meshes.buildings:
        verts, faces, attr, off = [], [], [], 0
        for b, (v, f) in zip(buildings, meshes.buildings, strict=True):
            verts.append(v)
            faces.append(f + off)
            attr.append(np.full(len(f), b.body))
            off += len(v)
        write_stl(
            geo / "buildings.stl",
            np.vstack(verts),
            np.vstack(faces),
            attr=np.concatenate(attr),
            name="buildings (attribute = body id)",
        )
    else:
        write_stl(
            geo / "buildings.stl",
            np.empty((0, 3)),
            np.empty((0, 3), np.int64),
            name="buildings (none)",
        )
    if per_building:
        (geo / "buildings").mkdir(exist_ok=True)
        for b, (v, f) in zip(buildings, meshes.buildings, strict=True):
            write_stl(
                geo / "buildings" / f"{b.name}.stl", v, f, attr=np.full(len(f), b.body), name=b.name
            )


def write_footprints(path: Path, buildings: list[Building], crs, origin) -> None:
    """Footprints in the model CRS (absolute coordinates) with body id and levels."""
    features = []
    for b in buildings:
        geom = translate(b.footprint, origin[0], origin[1])
        features.append(
            {
                "type": "Feature",
                "geometry": mapping(shapely.set_precision(geom, 1e-3)),
                "properties": {
                    "body_id": b.body,
                    "name": b.name,
                    "source_id": b.source_id,
                    "height": b.height,
                    "height_from": b.height_from,
                    "ground": b.ground,
                    "base": b.base,
                    "top": b.top,
                    "merged_from": b.merged_from,
                },
            }
        )
    doc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": crs_label(crs)}},
        "features": features,
    }
    path.write_text(json.dumps(doc) + "\n")
