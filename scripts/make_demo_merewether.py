"""Cut the bundled demo input (python/tsunamisph/data/demo_merewether) from the shared data.

    PYTHONPATH=python python scripts/make_demo_merewether.py

A 170 m x 140 m clip of the Merewether 1 m DEM (GeoTIFF, float32, deflate) and the house
footprints lying inside it (GeoJSON, EPSG:32756, no heights: the demo config gives them one).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import rasterio
import shapely
from rasterio.windows import from_bounds
from shapely.geometry import Polygon, box, mapping

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("TSUNAMISPH_SHARED_DATA", REPO.parent / "shared" / "data"))
SRC = SHARED / "gis" / "merewether"
OUT = REPO / "python" / "tsunamisph" / "data" / "demo_merewether"
CLIP = (382400.0, 6354420.0, 382570.0, 6354560.0)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    with rasterio.open(SRC / "topography1.asc") as src:
        win = from_bounds(*CLIP, transform=src.transform).round_offsets().round_lengths()
        z = src.read(1, window=win)
        profile = dict(
            driver="GTiff",
            width=z.shape[1],
            height=z.shape[0],
            count=1,
            dtype="float32",
            crs="EPSG:32756",
            transform=src.window_transform(win),
            nodata=-9999.0,
            compress="deflate",
            predictor=3,
        )
    with rasterio.open(OUT / "dem.tif", "w", **profile) as dst:
        dst.write(z.astype(np.float32), 1)
    clip = box(*CLIP).buffer(-2.0)
    feats = []
    for f in sorted((SRC / "houses").glob("house*.csv")):
        xy = np.loadtxt(f, delimiter=",")
        poly = Polygon(xy)
        if clip.contains(poly):
            feats.append(
                {
                    "type": "Feature",
                    "properties": {"name": f.stem},
                    "geometry": mapping(shapely.set_precision(poly, 0.01)),
                }
            )
    doc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32756"}},
        "features": feats,
    }
    (OUT / "houses.geojson").write_text(json.dumps(doc) + "\n")
    print(f"{OUT}: dem {z.shape}, {len(feats)} houses")


if __name__ == "__main__":
    main()
