"""Markdown tables of the figures that the Rust tests of crates/tsph-run/tests/ measure.

Run with ``TSUNAMISPH_RESULTS=validation/results`` set, a test writes its figures, the
tolerances it asserts and its build into validation/results/<check>/metrics.json (one entry per
test, tests/common.rs ``save_results``); the sections that use these renderers are listed in
validation/report.py (``SECTIONS``).
"""

from __future__ import annotations


def _pct(v: float, fmt: str = "+.2f") -> str:
    return f"{100 * v:{fmt}} %"


def inflow(m: dict) -> str:
    """The steady channel of docs/boundaries.md (tests/inflow.rs)."""
    c = m["steady_channel"]
    tol, h0, q0 = c["tolerance"], c["h0"], c["h0"] * c["u0"]
    depth_tol = f"{_pct(tol['depth'], '.0f')} ({tol['depth'] * h0 / c['dx']:g} dx)"
    probes = list(c["probes"].values())
    rows = [
        "| quantity | measured | error | tolerance |",
        "| --- | --- | --- | --- |",
    ]
    for k, p in enumerate(probes):
        what = f"depth at x = {p['x']} m" + (" (level probe, mean)" if k == 0 else "")
        rows.append(f"| {what} | {p['depth']:.4f} m | {_pct(p['depth'] / h0 - 1)} | {depth_tol} |")
    rows.append(
        "| discharge from the outlet count rate, removed x dx^2 / time | "
        f"{c['q_outlet']:.4f} m^2/s | {_pct(c['q_outlet'] / q0 - 1)} | "
        f"{_pct(tol['q_outlet'], '.0f')} |"
    )
    for k, p in enumerate(probes):
        what = (
            f"discharge depth x mean u of the particles within 0.05 m of x = {p['x']} m "
            f"(at {c['t2']:g} s)"
            if k == 0
            else f"same at x = {p['x']} m"
        )
        rows.append(
            f"| {what} | {p['q_velocity']:.4f} m^2/s | {_pct(p['q_velocity'] / q0 - 1)} | "
            f"{_pct(tol['q_velocity'], '.0f')} |"
        )
    errors = " / ".join(str(e) for e in c["balance_error"])
    exact = "exact" if not any(c["balance_error"]) else "NOT exact"
    rows.append(
        f"| mass balance error at {c['t1']:g} s and at {c['t2']:g} s (after resume) | {errors} "
        f"| {exact} | 0 |"
    )
    r = m.get("resume")
    if r:
        same = [k for k, v in r["identical"].items() if v]
        differ = [k for k, v in r["identical"].items() if not v]
        measured = f"{', '.join(same)} identical" + (
            f"; {', '.join(differ)} differ" if differ else ""
        )
        rows.append(
            f"| resume (interrupted at step {r['interrupted_at_step']}, not a checkpoint step, "
            f"resumed) vs uninterrupted, {r['t_end']:g} s | {measured} | "
            f"{'bit-identical' if not differ else 'differs'} | identical |"
        )
    return "\n".join(rows)


def _still_water(r: dict) -> tuple[str, str]:
    t = r["tolerance"]
    asserts = (
        f"floor pressure within {_pct(t['floor_p'], '.0f')}, level within {t['level_dx']} dx, "
        f"volume drift < {_pct(t['volume_drift'], '.0f')}, mean displacement < "
        f"{t['mean_displacement_dx']} dx, every particle < {t['largest_displacement_dx']} dx"
    )
    measured = (
        f"floor p {_pct(r['floor_p_error'])}, level {r['level_error_dx']:+.3f} dx, volume drift "
        f"{_pct(r['volume_drift'], '+.3f')}, displacement mean {r['mean_displacement_dx']:.3f} "
        f"dx / largest {r['largest_displacement_dx']:.3f} dx"
    )
    return asserts, measured


def _model_walls(r: dict) -> tuple[str, str]:
    t = r["tolerance"]
    asserts = (
        "no water below the floor or in the building, floor pressure within "
        f"{_pct(t['floor_p'], '.0f')}, the most loaded wall patch within "
        f"{_pct(t['patch_p'], '.0f')}"
    )
    measured = (
        f"{r['below_floor']} below / {r['inside_building']} inside, floor p "
        f"{_pct(r['floor_p_error'])}, patch p {_pct(r['patch_p_error'])}, volume drift "
        f"{_pct(r['volume_drift'], '+.3f')}"
    )
    return asserts, measured


def _stair_step(r: dict) -> tuple[str, str]:
    probes = r["probes"]
    tols = [p["tolerance"] for p in probes.values()]
    worst = max(probes, key=lambda k: abs(probes[k]["error"]) / probes[k]["tolerance"])
    w = probes[worst]
    asserts = (
        f"no leak into the terrain or the building (every snapshot), pressure at {len(probes)} "
        f"probes within 0.5 dx / depth + 3 % ({_pct(min(tols), '.1f')} to "
        f"{_pct(max(tols), '.1f')}), volume drift < {_pct(r['tolerance']['volume_drift'], '.0f')}"
    )
    measured = (
        f"{r['leaks']} leaks (smallest clearance {r['smallest_clearance_dx']:.2f} dx), pressure "
        f"errors {_pct(min(p['error'] for p in probes.values()))} to "
        f"{_pct(max(p['error'] for p in probes.values()))} (nearest its tolerance: {worst}, "
        f"{_pct(w['error'])} of {_pct(w['tolerance'], '.1f')}), volume drift "
        f"{_pct(r['volume_drift'], '+.3f')}"
    )
    return asserts, measured


#: Test file -> the renderer of its entry, in the order of the table.
STILL_WATER_TESTS = {
    "still_water.rs": _still_water,
    "model_walls.rs": _model_walls,
    "stair_step.rs": _stair_step,
}


def still_water_tests(m: dict) -> str:
    """The still-water tests of the default suite (docs/validation/still-water.md)."""
    rows = ["| test | asserts | measured |", "|---|---|---|"]
    order = list(STILL_WATER_TESTS)
    entries = [(k, r) for k, r in m.items() if isinstance(r, dict) and r.get("file") in order]
    entries.sort(key=lambda e: (order.index(e[1]["file"]), e[1]["end_time"]))
    for name, r in entries:
        asserts, measured = STILL_WATER_TESTS[r["file"]](r)
        rows.append(
            f"| `{name}` ({r['file']}, {r['end_time']:g} s, dx = {r['dx']} m) | {asserts} | "
            f"{measured} |"
        )
    return "\n".join(rows)
