"""Reader for Japan's GSI Fundamental Geospatial Data DEM XML (JPGIS 2.1 FG-GML).

Products DEM5A/5B/5C/10A/10B ("基盤地図情報 数値標高モデル") share one layout::

    <DEM><coverage>
      <gml:boundedBy><gml:Envelope srsName="fguuid:jgd2011.bl">
        <gml:lowerCorner>lat lon</gml:lowerCorner><gml:upperCorner>lat lon</gml:upperCorner>
      <gml:gridDomain>...<gml:GridEnvelope><gml:low>0 0</gml:low><gml:high>W-1 H-1</gml:high>
      <gml:rangeSet><gml:DataBlock><gml:tupleList>地表面,3.87 ...</gml:tupleList>
      <gml:coverageFunction><gml:GridFunction>
        <gml:sequenceRule order="+x-y">Linear</gml:sequenceRule>   (x fastest, rows north->south)
        <gml:startPoint>x y</gml:startPoint>    (cells before it are omitted: no data)

Values of -9999 are no data (sea, outside the survey), and so are the cells before
``startPoint`` and after the end of ``tupleList``. The envelope gives the outer cell edges.

Why by hand (lxml): the PyPI package ``jpgis-dem`` (MIT) implements exactly this, but only as a
click command line that writes GeoTIFF files and raises ``click`` exceptions; its functions are
private. The format is small and fully specified, so ~60 lines here give an in-memory array with
our own error messages. The layout above follows the GSI product specification and agrees with
jpgis-dem's reading of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree
from rasterio.crs import CRS
from rasterio.transform import Affine, from_bounds

from tsunamisph.errors import InputError

NODATA = -9999.0
_SRS = {"fguuid:jgd2011.bl": 6668, "fguuid:jgd2000.bl": 4612, "fguuid:jgd2024.bl": 6668}


@dataclass
class GsiDemTile:
    """One tile: ``values`` (rows north->south, NaN = no data), its transform and CRS."""

    values: np.ndarray
    transform: Affine
    crs: CRS
    mesh: str


def _one(root, name: str, path: Path) -> etree._Element:
    found = root.xpath(f"//*[local-name()='{name}']")
    if not found:
        raise InputError(
            f"not a GSI DEM XML file: no <{name}> element",
            file=path,
            fix="give a FG-GML DEM file (FG-GML-*-DEM5A*.xml etc.) or set terrain.format",
        )
    return found[0]


def is_gsi_dem(path: Path) -> bool:
    """True when the first bytes look like a FG-GML DEM file."""
    try:
        with path.open("rb") as fh:
            head = fh.read(8192)
    except OSError:
        return False
    return (b"fgd.gsi.go.jp" in head or b"FGD_GMLSchema" in head) and b"<DEM" in head


def read_gsi_dem(path: Path) -> GsiDemTile:
    """Parse one FG-GML DEM tile into an array (raises :class:`InputError` on bad files)."""
    try:
        root = etree.parse(str(path), etree.XMLParser(huge_tree=True)).getroot()
    except (OSError, etree.XMLSyntaxError) as exc:
        raise InputError(f"cannot read the GSI DEM XML: {exc}", file=path) from None
    env = _one(root, "Envelope", path)
    srs = env.get("srsName", "")
    if srs not in _SRS:
        raise InputError(f"unsupported srsName {srs!r} in the GSI DEM", file=path)
    try:
        lat0, lon0 = map(float, _one(root, "lowerCorner", path).text.split())
        lat1, lon1 = map(float, _one(root, "upperCorner", path).text.split())
        low = [int(v) for v in _one(root, "low", path).text.split()]
        high = [int(v) for v in _one(root, "high", path).text.split()]
        start = [int(v) for v in _one(root, "startPoint", path).text.split()]
    except (ValueError, AttributeError):
        raise InputError("malformed envelope, grid limits or startPoint", file=path) from None
    order = _one(root, "sequenceRule", path).get("order", "+x-y")
    if order != "+x-y":
        raise InputError(f"unsupported sequenceRule order {order!r} (only +x-y)", file=path)
    width, height = high[0] - low[0] + 1, high[1] - low[1] + 1
    text = _one(root, "tupleList", path).text or ""
    try:
        vals = np.array([t.rpartition(",")[2] for t in text.split()], dtype=np.float64)
    except ValueError:
        raise InputError("tupleList holds a value that is not a number", file=path) from None
    offset = start[1] * width + start[0]
    n = width * height
    if offset + vals.size > n:
        raise InputError(
            f"tupleList has {vals.size} values after startPoint {start}, more than the "
            f"{width} x {height} grid holds",
            file=path,
        )
    flat = np.full(n, np.nan)
    flat[offset : offset + vals.size] = vals
    flat[flat <= NODATA + 0.5] = np.nan
    transform = from_bounds(lon0, lat0, lon1, lat1, width, height)
    mesh_el = root.xpath("//*[local-name()='mesh']")
    mesh = mesh_el[0].text.strip() if mesh_el and mesh_el[0].text else path.stem
    return GsiDemTile(flat.reshape(height, width), transform, CRS.from_epsg(_SRS[srs]), mesh)
