"""Small helpers shared by the CityGML/GML readers (PLATEAU, GSI FG-GML).

Why by hand (lxml): we evaluated ``plateaukit`` (MIT, PyPI). It converts whole PLATEAU datasets
to GeoJSON/CityJSON and pulls in geopandas, IPython widgets, pydeck, requests and more; it does not
offer a light "footprint + measuredHeight per building" or "TIN triangles" reader. What we need is a
streaming walk over two element types, done here with ``lxml.etree.iterparse`` so memory stays
bounded on city-sized files.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from pyproj import CRS

from tsunamisph.errors import InputError

GML_NAMESPACES = ("http://www.opengis.net/gml", "http://www.opengis.net/gml/3.2")
_EPSG_RE = re.compile(r"(?:EPSG/0/|EPSG:{1,2})(\d+)", re.IGNORECASE)


def poslist(text: str | None, dim: int) -> np.ndarray:
    """A ``gml:posList`` as an (n, dim) array."""
    vals = np.array((text or "").split(), dtype=np.float64)
    if vals.size % dim:
        raise ValueError(f"posList with {vals.size} numbers is not a multiple of {dim}")
    return vals.reshape(-1, dim)


def srs_to_crs(srs: str, path: Path) -> CRS:
    """The CRS of a GML ``srsName`` (``http://www.opengis.net/def/crs/EPSG/0/6697`` etc.)."""
    m = _EPSG_RE.search(srs or "")
    if not m:
        raise InputError(f"unknown srsName {srs!r}", file=path, fix="state buildings.crs")
    return CRS.from_epsg(int(m.group(1)))


def horizontal_geographic(crs: CRS) -> CRS:
    """The 2D geographic CRS of a compound/3D geographic CRS (EPSG:6697 -> EPSG:6668)."""
    if crs.is_compound:
        crs = crs.sub_crs_list[0]
    if crs.is_geographic and len(crs.axis_info) == 3:
        crs = crs.to_2d()
    return crs


def local(tag: str) -> str:
    return tag.rpartition("}")[2]
