"""Benchmark of ``tsunamisph prepare``: >= 1 M boundary particles, prints time and memory.

    PYTHONPATH=python python scripts/bench_prepare.py [--size 600] [--spacing 1.0] [--json FILE]

A synthetic town (a wavy 1 m DEM written as a GeoTIFF, a grid of 144 box buildings, a 4 m water
block) of ``size`` x ``size`` metres. ``--json FILE`` also writes the figures printed (particle
counts, wall time, peak RSS, the step split, the load average before and after) as one JSON
object; validation/prepare_times.py runs it for docs/performance/prepare.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import rasterio
from rasterio.transform import from_origin

E0, N0 = 500000.0, 6300000.0


def make_inputs(folder: Path, size: float) -> tuple[Path, Path]:
    n = int(size) + 10
    x = np.arange(n) + 0.5
    gx, gy = np.meshgrid(x, x[::-1])
    z = 2.0 + 0.02 * gx + 3.0 * np.sin(gx / 40.0) * np.cos(gy / 55.0)
    dem = folder / "dem.tif"
    with rasterio.open(
        dem,
        "w",
        driver="GTiff",
        width=n,
        height=n,
        count=1,
        dtype="float32",
        crs="EPSG:32756",
        transform=from_origin(E0 - 5, N0 + n - 5, 1, 1),
    ) as ds:
        ds.write(z.astype(np.float32), 1)
    feats = []
    step = size / 12
    for i in range(12):
        for j in range(12):
            x0, y0 = E0 + i * step + 0.2 * step, N0 + j * step + 0.2 * step
            w = 0.5 * step
            ring = [[x0, y0], [x0 + w, y0], [x0 + w, y0 + 0.7 * w], [x0, y0 + 0.7 * w], [x0, y0]]
            feats.append(
                {
                    "type": "Feature",
                    "properties": {"height": 6.0 + (i + j) % 5 * 3},
                    "geometry": {"type": "Polygon", "coordinates": [ring]},
                }
            )
    bld = folder / "b.geojson"
    bld.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": feats,
                "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32756"}},
            }
        )
    )
    return dem, bld


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=float, default=600.0, help="region side (m)")
    ap.add_argument("--spacing", type=float, default=1.0, help="particle spacing (m)")
    ap.add_argument("--json", metavar="FILE", help="also write the figures to FILE (JSON)")
    args = ap.parse_args()
    from tsunamisph.prepare.config import parse_config
    from tsunamisph.prepare.pipeline import prepare

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        dem, bld = make_inputs(tmp, args.size)
        s = args.size
        cfg = parse_config(
            {
                "spacing": args.spacing,
                "crs": "EPSG:32756",
                "region": {"crs": "EPSG:32756", "bbox": [E0, N0, E0 + s, N0 + s]},
                "terrain": {"files": [str(dem)]},
                "buildings": {"files": [str(bld)]},
                "water": {
                    "bodies": [
                        {
                            "kind": "block",
                            "crs": "EPSG:32756",
                            "depth": 4.0,
                            "bbox": [E0, N0, E0 + 30, N0 + s],
                            "long_wave_direction": [1.0, 0.0],
                        }
                    ]
                },
            }
        )
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        report = prepare(cfg, tmp / "out")
        wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    p = report["particles"]
    print(f"cores: {os.cpu_count()}, region {s:g} m x {s:g} m, spacing {args.spacing:g} m")
    print(
        f"boundary particles: {p['boundary']:,} (terrain {p['terrain']:,}, "
        f"buildings {p['buildings']:,}), water {p['fluid']:,}, "
        f"buildings {len(report['bodies']) - 1}"
    )
    print(f"wall time: {wall:.1f} s  ({p['boundary'] / wall / 1e6:.2f} M boundary particles/s)")
    print(f"peak memory (max RSS): {peak:.0f} MiB")
    print("steps (s): " + ", ".join(f"{k} {v}" for k, v in report["timings_s"].items()))
    if args.json:
        record = {
            "size_m": s,
            "spacing": args.spacing,
            "cores": os.cpu_count(),
            "particles": p,
            "buildings": len(report["bodies"]) - 1,
            "wall_seconds": wall,
            "peak_rss_mib": peak,
            "steps_seconds": report["timings_s"],
            "load_average": [load, os.getloadavg()[0]],
        }
        Path(args.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
