"""Memory check before `prepare` builds anything: a spacing far too small for the region is
refused with the spacing that would fit, instead of a MemoryError deep in the terrain resampling
(or the run being killed later).

Estimate: the terrain grid (its nodes, float64, a few arrays of that size while it is resampled)
and the wall particles of the ground alone (region area / spacing^2 x boundary layers), at the
run's ~1.2 KiB per particle (the bench's peak memory per particle with the interpreter,
docs/performance/solver.md). Water, building walls and roofs come on top, so the estimate is a
lower bound: what it refuses cannot fit.
"""

from __future__ import annotations

import os
from pathlib import Path

from tsunamisph.errors import InputError

#: Bytes per particle of a run (the model is only useful if it can be run); the run's own check
#: of tank cases uses the same figure (RUN_BYTES_PER_PARTICLE, crates/tsph-run/src/validate.rs).
RUN_BYTES_PER_PARTICLE = 1200.0
#: Float64 arrays of the terrain grid's size alive while it is resampled and filled.
GRID_ARRAYS = 6


def available_memory() -> float | None:
    """MemAvailable of /proc/meminfo in bytes (Linux), else the free physical pages, else None."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def check_size(
    area: float,
    nodes: int,
    spacing: float,
    resolution: float,
    layers: int,
    *,
    file: str | Path | None = None,
    available: float | None = None,
) -> None:
    """Raise :class:`InputError` (field ``spacing``) when the region of ``area`` m^2 with a terrain
    grid of ``nodes`` nodes at ``resolution`` m cannot fit in ``available`` bytes (default: the
    machine's available memory; None: no check)."""
    available = available_memory() if available is None else available
    if available is None:
        return
    particles = area / spacing**2 * layers
    need = particles * RUN_BYTES_PER_PARTICLE + nodes * 8.0 * GRID_ARRAYS
    if need <= available:
        return
    # Both terms scale as 1 / spacing^2 when the terrain follows the spacing; 1 % up, so that
    # the 3 digits printed still fit.
    fits = 1.01 * spacing * (need / available) ** 0.5
    raise InputError(
        f"spacing {spacing} m (terrain resolution {resolution} m) over {area:.4g} m^2 gives at "
        f"least {particles:.3g} ground particles and {nodes:.3g} terrain nodes, "
        f"~{need / 1e9:.1f} GB, more than the {available / 1e9:.1f} GB of memory available",
        file=file,
        field="spacing",
        fix=f"use a spacing (and terrain.resolution) of at least {fits:.3g} m",
    )
