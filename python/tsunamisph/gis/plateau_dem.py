"""Reader for PLATEAU relief (DEM) CityGML: a TIN (``dem:TINRelief`` / ``gml:Triangle``).

The triangles are kept as they are (no re-triangulation): the DEM is interpolated linearly on
each of them (matplotlib's ``LinearTriInterpolator``), which is exactly the surface PLATEAU
publishes. Coordinates are ``lat lon h`` in EPSG:6697 (JGD2011 + JGD2011 height).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree
from pyproj import CRS

from tsunamisph.errors import InputError
from tsunamisph.gis.citygml import GML_NAMESPACES, horizontal_geographic, poslist, srs_to_crs


@dataclass
class Tin:
    """Vertices ``(n, 3)`` as (x, y, z) in ``crs`` axis order lon/lat, triangles ``(m, 3)``."""

    vertices: np.ndarray
    triangles: np.ndarray
    crs: CRS


def is_plateau_tin(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            head = fh.read(20000)
    except OSError:
        return False
    return b"citygml/relief" in head and (b"TINRelief" in head or b"Triangle" in head)


def read_plateau_tin(path: Path) -> Tin:
    """All triangles of a PLATEAU relief file (raises :class:`InputError`)."""
    tags = [f"{{{ns}}}{name}" for ns in GML_NAMESPACES for name in ("Triangle", "Envelope")]
    tris: list[np.ndarray] = []
    srs = None
    try:
        for _, el in etree.iterparse(str(path), events=("end",), tag=tags, huge_tree=True):
            if el.tag.endswith("Envelope"):
                srs = srs or el.get("srsName")
                continue
            pos = el.find(".//{*}posList")
            if pos is not None:
                pts = poslist(pos.text, 3)
                if len(pts) >= 3:
                    tris.append(pts[:3])
            el.clear()
    except (OSError, etree.XMLSyntaxError, ValueError) as exc:
        raise InputError(f"cannot read the PLATEAU TIN: {exc}", file=path) from None
    if not tris:
        raise InputError("no gml:Triangle in this file: not a PLATEAU TIN DEM", file=path)
    if srs is None:
        raise InputError("no srsName in the file", file=path, fix="state terrain.crs")
    corners = np.asarray(tris)  # (m, 3, 3) lat lon h
    flat = corners.reshape(-1, 3)
    uniq, inverse = np.unique(np.round(flat, 9), axis=0, return_inverse=True)
    triangles = inverse.reshape(-1, 3)
    keep = (
        (triangles[:, 0] != triangles[:, 1])
        & (triangles[:, 1] != triangles[:, 2])
        & (triangles[:, 0] != triangles[:, 2])
    )
    vertices = np.column_stack([uniq[:, 1], uniq[:, 0], uniq[:, 2]])  # lon, lat, h
    crs = horizontal_geographic(srs_to_crs(srs, path))
    return Tin(vertices, triangles[keep], crs)
