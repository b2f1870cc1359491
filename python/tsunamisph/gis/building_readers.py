"""Building footprint readers: OGR vectors, CSV rings, GSI FG-GML ``BldA``, PLATEAU ``bldg``.

Each reader returns raw :class:`Footprint` records in the file's CRS; heights are resolved, and
geometry is repaired, reprojected and clipped in :mod:`tsunamisph.gis.footprints`.

* Vectors (Shapefile, GeoJSON, GeoPackage, any OGR format) via ``pyogrio.raw.read`` (no
  geopandas needed): polygons with holes and multipolygons, 3D coordinates dropped.
* CSV rings: one ring per file, ``x,y`` per line (the Merewether house outlines), no CRS inside.
* GSI ``BldA`` (Fundamental Geospatial Data building outlines): ``gml:Surface`` patches, ``lat lon``
  in JGD2011 (``fguuid:jgd2011.bl``); no heights.
* PLATEAU CityGML ``bldg:Building``: ``bldg:measuredHeight`` (m), ``bldg:storeysAboveGround``,
  footprint from ``lod0FootPrint`` / ``lod0RoofEdge``, else the bottom faces of ``lod1Solid``.
  ``bldg:BuildingPart`` children become buildings of their own (``<id>/<part id>``). Heights of
  -9999 mean unknown. Coordinates are ``lat lon h`` (EPSG:6697).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyogrio
import shapely
from lxml import etree
from pyproj import CRS
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from tsunamisph.errors import InputError
from tsunamisph.gis.citygml import horizontal_geographic, poslist, srs_to_crs
from tsunamisph.gis.crs import is_local, parse_crs
from tsunamisph.prepare.config import BuildingFormat, BuildingsConfig

_GSI_SRS = {"fguuid:jgd2011.bl": 6668, "fguuid:jgd2000.bl": 4612, "fguuid:jgd2024.bl": 6668}


@dataclass
class Footprint:
    """One building as read: footprint (file CRS), height (m) and storeys when known."""

    id: str
    geom: BaseGeometry
    height: float | None
    storeys: float | None
    source: str


def _crs_or_stated(file_crs: CRS | None, cfg: BuildingsConfig, path: Path) -> CRS:
    stated = parse_crs(cfg.crs, field="buildings.crs") if cfg.crs else None
    if file_crs is None:
        if stated is None:
            raise InputError(
                "the building file has no CRS",
                file=path,
                field="buildings.crs",
                fix="add a .prj/CRS to the file or state buildings.crs",
            )
        return stated
    if stated is not None and not stated.equals(file_crs):
        raise InputError(
            f"buildings.crs = {cfg.crs!r} contradicts the file's CRS {file_crs.name!r}",
            file=path,
            field="buildings.crs",
            fix="use a file without a CRS (outlines in plain laboratory metres)"
            if is_local(stated)
            else "remove buildings.crs or fix the file",
        )
    return file_crs


def _number(value) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return None if not np.isfinite(v) or v <= -9998 else v


def read_vector(path: Path, cfg: BuildingsConfig) -> tuple[list[Footprint], CRS]:
    try:
        meta, _, geoms, fields = pyogrio.raw.read(path, layer=cfg.layer)
    except Exception as exc:  # pyogrio raises several DataSource/Layer errors
        raise InputError(f"cannot read the building file: {exc}", file=path) from None
    crs = _crs_or_stated(CRS.from_user_input(meta["crs"]) if meta.get("crs") else None, cfg, path)
    names = list(meta["fields"])
    for attr, label in (
        (cfg.height_attribute, "height_attribute"),
        (cfg.id_attribute, "id_attribute"),
    ):
        if attr and label == "id_attribute" and attr not in names:
            raise InputError(
                f"no attribute {attr!r} (the file has {names})",
                file=path,
                field=f"buildings.{label}",
            )
    col = {n: fields[i] for i, n in enumerate(names)}
    heights = col.get(cfg.height_attribute)
    storeys = col.get(cfg.storeys_attribute) if cfg.storeys_attribute else None
    ids = col.get(cfg.id_attribute) if cfg.id_attribute else None
    shapes = shapely.force_2d(shapely.from_wkb(geoms))
    out = []
    for k, g in enumerate(shapes):
        if g is None or g.is_empty:
            continue
        if g.geom_type not in ("Polygon", "MultiPolygon"):
            raise InputError(
                f"feature {k} is a {g.geom_type}, not a polygon",
                file=path,
                fix="give building footprints as polygons",
            )
        fid = str(ids[k]) if ids is not None else f"{path.stem}-{k}"
        out.append(
            Footprint(
                fid,
                g,
                _number(heights[k]) if heights is not None else None,
                _number(storeys[k]) if storeys is not None else None,
                str(path),
            )
        )
    return out, crs


def read_csv_ring(path: Path, cfg: BuildingsConfig) -> tuple[list[Footprint], CRS]:
    crs = _crs_or_stated(None, cfg, path)
    try:
        rows = [ln.split(",")[:2] for ln in path.read_text().splitlines() if ln.strip()]
        if rows and not _is_float(rows[0][0]):
            rows = rows[1:]  # header
        xy = np.array(rows, dtype=np.float64)
    except (OSError, ValueError, IndexError) as exc:
        raise InputError(f"cannot read the CSV ring (x,y per line): {exc}", file=path) from None
    if len(xy) < 3:
        raise InputError(f"a ring needs at least 3 points, this has {len(xy)}", file=path)
    return [Footprint(path.stem, Polygon(xy), None, None, str(path))], crs


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _gml_polygon(el, lat_lon: bool, dim: int) -> Polygon | None:
    """A polygon from a GML surface/patch element (exterior + interiors, curve members joined)."""
    rings = []
    for part in ("exterior", "interior"):
        for ring_el in el.iterfind(f".//{{*}}{part}"):
            pts = [
                poslist(p.text, int(p.get("srsDimension") or dim))
                for p in ring_el.iterfind(".//{*}posList")
            ]
            if not pts:
                continue
            xy = np.concatenate(pts)[:, :2]
            if lat_lon:
                xy = xy[:, ::-1]
            rings.append((part, xy))
    ext = [r for p, r in rings if p == "exterior"]
    if not ext or len(ext[0]) < 3:
        return None
    return Polygon(ext[0], [r for p, r in rings if p == "interior" and len(r) >= 3])


def read_gsi_buildings(path: Path, cfg: BuildingsConfig) -> tuple[list[Footprint], CRS]:
    out: list[Footprint] = []
    srs = None
    try:
        for _, el in etree.iterparse(str(path), events=("end",), tag="{*}BldA", huge_tree=True):
            surf = el.find(".//{*}Surface")
            if surf is None:
                continue
            srs = srs or surf.get("srsName")
            poly = _gml_polygon(surf, lat_lon=True, dim=2)
            if poly is not None:
                gid = el.get("{http://www.opengis.net/gml/3.2}id") or f"BldA-{len(out)}"
                out.append(Footprint(gid, poly, None, None, str(path)))
            el.clear()
    except (OSError, etree.XMLSyntaxError, ValueError) as exc:
        raise InputError(f"cannot read the GSI building XML: {exc}", file=path) from None
    if srs is not None and srs not in _GSI_SRS:
        raise InputError(f"unsupported srsName {srs!r}", file=path, fix="state buildings.crs")
    crs = CRS.from_epsg(_GSI_SRS[srs]) if srs else None
    return out, _crs_or_stated(crs, cfg, path)


def _plateau_footprint(el) -> BaseGeometry | None:
    polys = []
    for tag in ("lod0FootPrint", "lod0RoofEdge"):
        for fp in el.findall(f"{{*}}{tag}"):
            polys += [
                p for p in (_gml_polygon(s, True, 3) for s in fp.iterfind(".//{*}Polygon")) if p
            ]
        if polys:
            break
    if not polys:
        solid = el.find("{*}lod1Solid")
        if solid is None:
            return None
        faces = []
        for s in solid.iterfind(".//{*}Polygon"):
            pos = s.find(".//{*}posList")
            pts = poslist(pos.text, 3) if pos is not None else np.empty((0, 3))
            if len(pts) >= 3:
                faces.append(pts)
        if not faces:
            return None
        zmin = min(f[:, 2].min() for f in faces)
        polys = [
            Polygon(f[:, 1::-1])
            for f in faces
            if np.ptp(f[:, 2]) < 1e-6 and abs(f[0, 2] - zmin) < 1e-6
        ]
    valid = [shapely.make_valid(p) if not p.is_valid else p for p in polys]
    geom = shapely.union_all(valid)
    parts = [g for g in getattr(geom, "geoms", [geom]) if g.geom_type == "Polygon"]
    return MultiPolygon(parts) if len(parts) > 1 else (parts[0] if parts else None)


def read_plateau_buildings(path: Path, cfg: BuildingsConfig) -> tuple[list[Footprint], CRS]:
    out: list[Footprint] = []
    srs = None
    gml_id = "{http://www.opengis.net/gml}id"

    def record(el, bid: str) -> None:
        geom = _plateau_footprint(el)
        if geom is None:
            return
        h = el.find("{*}measuredHeight")
        s = el.find("{*}storeysAboveGround")
        out.append(
            Footprint(
                bid,
                geom,
                _number(h.text if h is not None else None),
                _number(s.text if s is not None else None),
                str(path),
            )
        )

    try:
        for _, el in etree.iterparse(
            str(path), events=("end",), tag=("{*}Building", "{*}Envelope"), huge_tree=True
        ):
            if el.tag.endswith("Envelope"):
                srs = srs or el.get("srsName")
                continue
            bid = el.get(gml_id) or f"bldg-{len(out)}"
            parts = el.findall(".//{*}BuildingPart")
            if parts:
                for k, part in enumerate(parts):
                    record(part, f"{bid}/{part.get(gml_id) or k}")
            else:
                record(el, bid)
            el.clear()
    except (OSError, etree.XMLSyntaxError, ValueError) as exc:
        raise InputError(f"cannot read the PLATEAU CityGML: {exc}", file=path) from None
    crs = horizontal_geographic(srs_to_crs(srs, path)) if srs else None
    return out, _crs_or_stated(crs, cfg, path)


def _detect(path: Path, fmt: BuildingFormat) -> BuildingFormat:
    if fmt != BuildingFormat.auto:
        return fmt
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return BuildingFormat.csv_rings
    if suffix in (".xml", ".gml"):
        try:
            with path.open("rb") as fh:
                head = fh.read(20000)
        except OSError as exc:
            raise InputError(f"cannot read: {exc.strerror}", file=path) from None
        if b"citygml/building" in head:
            return BuildingFormat.plateau
        if b"fgd.gsi.go.jp" in head or b"FGD_GMLSchema" in head:
            return BuildingFormat.gsi_xml
    return BuildingFormat.vector


_READERS = {
    BuildingFormat.vector: read_vector,
    BuildingFormat.csv_rings: read_csv_ring,
    BuildingFormat.gsi_xml: read_gsi_buildings,
    BuildingFormat.plateau: read_plateau_buildings,
}


def read_footprints(cfg: BuildingsConfig) -> list[tuple[list[Footprint], CRS]]:
    """Every building file read, as (footprints, CRS) per file."""
    out = []
    for path in cfg.files:
        if not path.is_file():
            raise InputError("file not found", file=path, fix="check buildings.files")
        out.append(_READERS[_detect(path, cfg.format)](path, cfg))
    return out
