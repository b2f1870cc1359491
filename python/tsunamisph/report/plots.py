"""Time-series plots of the probes (``probes.csv``) and gauges (``post/gauges.csv``), one PNG per
kind of probe: pressure, water depth (or level), surface elevation, horizontal force, speed."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from tsunamisph.post.runfolder import read_probes
from tsunamisph.report.runfolder import RunFolder

#: Lines with a legend entry each; more are drawn without a legend.
MAX_LEGEND = 12


@dataclass(frozen=True)
class Plot:
    title: str
    png: bytes


@dataclass
class Series:
    title: str
    ylabel: str
    lines: dict[str, np.ndarray]


def _series(run: RunFolder) -> tuple[np.ndarray | None, list[Series]]:
    """The case's probes grouped by kind, in display units; (None, []) without probes.csv."""
    try:
        probes = read_probes(run.root / "probes.csv")
        gauges = read_probes(run.post / "gauges.csv") if run.post else {}
    except (ValueError, IndexError):  # a table without rows, or cut short
        return None, []
    if "time" not in probes or len(probes["time"]) == 0:
        return None, []
    horizontal = "xy" if int(run.summary.get("dimension", 3)) == 3 else "x"
    pressure = Series("Pressure at the pressure probes", "pressure (kPa)", {})
    depth = Series("Water depth at the level probes", "depth (m)", {})
    level = Series("Water level at the level probes", "level (m)", {})
    force = Series("Horizontal force on the bodies of the force probes", "force (kN)", {})
    speed = Series("Flow speed at the velocity probes", "speed (m/s)", {})
    eta = Series("Surface elevation at the surface-elevation gauges", "eta (m)", {})
    used = {"time"}
    for p in run.case.get("probe", []):
        name, kind = p.get("name"), p.get("type")
        if kind == "pressure" and name in probes:
            pressure.lines[name] = probes[name] / 1000.0
            used.add(name)
        elif kind == "level" and name in probes:
            if f"{name}_depth" in gauges:
                depth.lines[name] = gauges[f"{name}_depth"]
            else:
                level.lines[name] = probes[name]
            used.add(name)
        elif kind == "force" and f"{name}_fx" in probes:
            parts = [probes[f"{name}_f{c}"] for c in horizontal]
            force.lines[name] = np.sqrt(sum(f * f for f in parts)) / 1000.0
            used |= {f"{name}_f{c}" for c in "xyz"}
        elif kind == "surface_elevation" and name in probes:
            eta.lines[name] = probes[name]
            used.add(name)
        elif kind == "velocity" and f"{name}_u" in probes:
            u = [probes.get(f"{name}_{c}", 0.0) for c in "uvw"]
            speed.lines[name] = np.sqrt(sum(v * v for v in u))
            used |= {f"{name}_{c}" for c in "uvw"}
    other = Series(
        "Other probes.csv columns", "value", {k: v for k, v in probes.items() if k not in used}
    )
    groups = [pressure, depth, level, eta, force, speed, other]
    return probes["time"], [g for g in groups if g.lines]


def _figure(time: np.ndarray, series: Series) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=110)
    for name, values in series.lines.items():
        ax.plot(time, values, linewidth=1.0, label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(series.ylabel)
    ax.grid(True, alpha=0.3)
    if len(series.lines) <= MAX_LEGEND:
        ax.legend(fontsize=7, loc="best")
    else:
        ax.set_title(f"{len(series.lines)} probes", fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def probe_plots(run: RunFolder) -> list[Plot]:
    time, groups = _series(run)
    if time is None:
        return []
    return [Plot(g.title, _figure(time, g)) for g in groups]
