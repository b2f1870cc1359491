"""Gauges: the depth and velocity time series of the case's probes (``post/gauges.csv``).

Columns: ``time``; for every level probe ``<name>_level`` (water surface z, m) and
``<name>_depth`` = max(level - z of the probe's bottom, 0) (m); for every velocity probe
``<name>_u``, ``_v``, ``_w`` and ``<name>_speed`` (m/s).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from tsunamisph.post.runfolder import RunInputs


def gauge_columns(inp: RunInputs) -> dict[str, np.ndarray]:
    pr = inp.probes
    if "time" not in pr:
        return {}
    cols: dict[str, np.ndarray] = {"time": pr["time"]}
    for p in inp.case.get("probe", []):
        name = p["name"]
        if p["type"] == "level" and name in pr:
            cols[f"{name}_level"] = pr[name]
            cols[f"{name}_depth"] = np.maximum(pr[name] - float(p["position"][-1]), 0.0)
        elif p["type"] == "velocity" and f"{name}_u" in pr:
            u = [pr[f"{name}_{c}"] for c in "uvw"]
            for c, v in zip("uvw", u, strict=True):
                cols[f"{name}_{c}"] = v
            cols[f"{name}_speed"] = np.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
    return cols


def write_gauges(inp: RunInputs, path: Path) -> Path | None:
    cols = gauge_columns(inp)
    if len(cols) <= 1:
        return None
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for row in zip(*cols.values(), strict=True):
            w.writerow([repr(float(v)) for v in row])
    return path
