"""Coordinate reference systems: parsing, and the choice of the metric model CRS.

Automatic choice (``crs = "auto"``), from the centre of the region in longitude/latitude:

* in Japan, the JGD2011 Japan Plane Rectangular CS zone (EPSG:6669-6687). The zones are legally
  assigned by prefecture (MLIT notice 1999-09); without prefecture boundaries we take, among the
  zones whose EPSG area of use contains the point, the one whose origin meridian is nearest. This
  picks the legal zone for the prefecture capitals we checked (Yokosuka -> IX, Okushiri -> XI,
  Fukuoka -> II, Sapporo -> XII) but can be wrong near zone borders: state `crs` to be sure.
* elsewhere, the WGS 84 UTM zone of the centre (EPSG:326zz north, 327zz south).

The local frame (``crs = "local"``): plain metres of a laboratory, x and y horizontal, z up, on
no datum and no projection. It is the engineering CRS :data:`LOCAL_CRS`; nothing is ever
reprojected from or to it (PROJ has no transformation for it), so a local model takes only local
inputs: rasters without a CRS, outlines in the same metres.
"""

from __future__ import annotations

import math

from pyproj import CRS, Transformer
from pyproj.aoi import AreaOfInterest
from pyproj.database import query_crs_info
from pyproj.exceptions import CRSError

from tsunamisph.errors import InputError

_JGD2011_ZONES = range(6669, 6688)

#: The configuration value that selects the local frame.
LOCAL = "local"
#: The local (laboratory) frame: a Cartesian engineering CRS in metres.
LOCAL_CRS = CRS.from_wkt(
    'ENGCRS["local",EDATUM["laboratory frame"],CS[Cartesian,2],'
    'AXIS["x",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["y",north,ORDER[2],LENGTHUNIT["metre",1]]]'
)


def is_local(value: str | CRS | None) -> bool:
    """True for the configuration value ``"local"`` and for :data:`LOCAL_CRS`."""
    if isinstance(value, CRS):
        return value.equals(LOCAL_CRS)
    return value is not None and value.strip().lower() == LOCAL


def parse_crs(text: str, *, file=None, field: str | None = None) -> CRS:
    """A CRS from any user string (``EPSG:6677``, WKT, PROJ, ``local``); raises
    :class:`InputError`."""
    if is_local(text):
        return LOCAL_CRS
    try:
        return CRS.from_user_input(text)
    except CRSError:
        raise InputError(
            f"unknown CRS {text!r}", file=file, field=field, fix="use e.g. 'EPSG:6677' or WKT"
        ) from None


def require_metric(crs: CRS, *, file=None, field: str | None = None) -> None:
    """Refuse a model CRS that is not projected in metres."""
    unit = crs.axis_info[0].unit_name if crs.axis_info else ""
    if not crs.is_projected or unit not in ("metre", "meter"):
        raise InputError(
            f"the model CRS must be projected in metres, {crs.name!r} is not",
            file=file,
            field=field,
            fix="use a UTM or a national plane CRS, or 'auto'",
        )


def lonlat_of(crs: CRS, x: float, y: float) -> tuple[float, float]:
    """Longitude and latitude (degrees) of a point given in ``crs``."""
    t = Transformer.from_crs(crs, CRS.from_epsg(4326), always_xy=True)
    lon, lat = t.transform(x, y)
    return float(lon), float(lat)


def _origin_longitude(crs: CRS) -> float:
    for p in crs.coordinate_operation.params:
        if "longitude" in p.name.lower() and "origin" in p.name.lower():
            return float(p.value)
    raise ValueError(f"no origin longitude in {crs.name}")


def japan_plane_zone(lon: float, lat: float) -> CRS | None:
    """The JGD2011 plane rectangular zone for a point in Japan, or ``None`` outside Japan."""
    aoi = AreaOfInterest(lon, lat, lon, lat)
    infos = query_crs_info(
        auth_name="EPSG", pj_types="PROJECTED_CRS", area_of_interest=aoi, contains=True
    )
    codes = [int(i.code) for i in infos if int(i.code) in _JGD2011_ZONES]
    if not codes:
        return None
    zones = [CRS.from_epsg(c) for c in codes]
    return min(zones, key=lambda z: abs(_origin_longitude(z) - lon))


def utm_zone(lon: float, lat: float) -> CRS:
    """The WGS 84 UTM zone of a point (no Norway/Svalbard exceptions)."""
    zone = int(math.floor((lon + 180.0) / 6.0)) % 60 + 1
    return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)


def choose_model_crs(setting: str, lon: float, lat: float, *, file=None) -> CRS:
    """The model CRS: the local frame, the stated one (checked metric) or the automatic choice
    described above."""
    if is_local(setting):
        return LOCAL_CRS
    if setting.strip().lower() != "auto":
        crs = parse_crs(setting, file=file, field="crs")
        require_metric(crs, file=file, field="crs")
        return crs
    return japan_plane_zone(lon, lat) or utm_zone(lon, lat)


def crs_label(crs: CRS) -> str:
    """``local`` for the local frame, ``EPSG:nnnn`` when the CRS has an EPSG code, else its WKT."""
    if is_local(crs):
        return LOCAL
    code = crs.to_epsg(min_confidence=90)
    return f"EPSG:{code}" if code else crs.to_wkt()
