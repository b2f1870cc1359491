"""Markdown tables of the docs from the result files: ``python -m validation.report``.

    python -m validation.report [SECTION ...] [--write | --check]

Every table of docs/ that comes from a result file sits between two marker lines (HTML
comments) that name its section (``SECTIONS``)::

    <!-- begin generated: python -m validation.report still_water --write -->
    ...
    <!-- end generated: still_water -->

Sources (committed): validation/results/<check>/metrics.json (written by the checks, and by
the Rust tests of crates/tsph-run/tests/ run with ``TSUNAMISPH_RESULTS=validation/results``),
validation/results/bench/*.jsonl (``tsunamisph bench --json FILE``) and
validation/results/step/*.jsonl (the Rust examples ``ops_bench`` and ``step_bench`` with
``--json FILE``). Without options the sections are printed; ``--write`` replaces the text
between the markers of every section whose result files exist and leaves the others as they
are (such a block starts with "Not yet generated" and names the command that measured its
figures); ``--check`` exits 1 when a block differs from what its result files give. Group
names: ``validation``, ``performance``, ``docs`` (the other pages), ``violent`` (violent_2d,
the SPHERIC acceptance, demo_long), ``tests`` (the Rust tests' figures), ``all`` (the
default).
tests/validation/test_doc_tables.py runs the check on the committed docs.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from validation import (
    cargo_tables,
    example_tables,
    perf_tables,
    prepare_times,
    render_times,
    scaling_model,
    signals,
    spheric_front,
    town_models,
)
from validation.common import REPO


def still_water(m: dict) -> str:
    rows = [
        "| case | dx (m) | steps | floor p error | floor p std (Pa) | level error (mm) | "
        "mean / max displacement (dx) | volume drift final / max abs | "
        "u_max after settling mean / max (m/s) "
        "| last snapshot max speed surface / interior (m/s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in m.items():
        if not isinstance(r, dict) or "dx" not in r:
            continue
        rows.append(
            f"| {name} | {r['dx']} | {r['steps']} | {r['p_floor_error_pct']:+.2f} % | "
            f"{r['p_floor_std']:.1f} | {1000 * r['level_error']:+.1f} | {r['disp_mean_dx']:.2f} / "
            f"{r['disp_max_dx']:.2f} | {100 * r['volume_drift_final']:+.3f} % / "
            f"{100 * r['volume_drift_maxabs']:.3f} % | {r['u_max_settled_mean']:.3f} / "
            f"{r['u_max_settled_max']:.3f} | {r['speed_surface_max_last']:.3f} / "
            f"{r['speed_interior_max_last']:.3f} |"
        )
    return "\n".join(rows)


def dam_break(m: dict) -> str:
    rows = [
        "| spacing | reference | n | RMS (Z/L) | max abs (Z/L) | mean (Z/L, + = ahead) | error at "
        "T ~ 2 |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, r in m.items():
        if not isinstance(r, dict) or "series" not in r:
            continue
        for name, e in r["series"].items():
            rows.append(
                f"| {label} ({r['dx']:.5f} m) | {name} | {e['n']} | {e['rms']:.3f} | "
                f"{e['max_abs']:.3f} | {e['mean']:+.3f} | {e['rel_err_near_T2_pct']:+.1f} % "
                f"(T = {e['T_near_2']:.2f}) |"
            )
    return "\n".join(rows)


def spheric(m: dict) -> str:
    rows = [
        "| dx (m) | probe (data column) | arrival sim / exp (s) | peak sim / exp | peak time "
        "sim / exp (s) | RMS error | RMS / max abs exp | RMS of 51 ms medians |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for _, r in m.items():
        if not isinstance(r, dict) or "probes" not in r:
            continue
        for name, c in r["probes"].items():
            unit = "m" if name[0] == "H" else "Pa"
            fmt = ".3f" if unit == "m" else ".0f"
            rows.append(
                f"| {r['dx']} | {name} ({c['data_column']}) | {c['arrival_sim']:.3f} / "
                f"{c['arrival_exp']:.3f} | {c['peak_sim']:{fmt}} / {c['peak_exp']:{fmt}} {unit} | "
                f"{c['peak_time_sim']:.3f} / {c['peak_time_exp']:.3f} | {c['rms']:{fmt}} {unit} | "
                f"{100 * c['rms_rel']:.0f} % | {c.get('rms_median', float('nan')):{fmt}} {unit} |"
            )
    rows += [
        "",
        "| dx (m) | status | t reached (s) | fluid at start / end | wall | steps | wall clock (s) "
        "| peak abs Fx |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for _, r in m.items():
        if isinstance(r, dict) and "probes" in r:
            rows.append(
                f"| {r['dx']} | {r.get('status', '')} | {r.get('t_reached', float('nan')):.3f} | "
                f"{r.get('n_fluid_start', '')} / {r['n_fluid']} | {r['n_wall']} | {r['steps']} | "
                f"{r['wall_clock_s']:.0f} | {r['force_fx_peak_abs']:.0f} N at "
                f"{r['force_fx_peak_time']:.3f} s |"
            )
    impacts = [
        (r["dx"], name, c)
        for r in m.values()
        if isinstance(r, dict) and "probes" in r
        for name, c in r["probes"].items()
        if "impulse_sim" in c
    ]
    if impacts:
        rows += ["", IMPACT_HEAD, "|---|---|---|---|---|---|"]
        rows += [impact_row(dx, name, c) for dx, name, c in impacts]
    leaks = [(r["dx"], r["leak"]) for r in m.values() if isinstance(r, dict) and "leak" in r]
    if leaks:
        rows += [
            "",
            "| dx (m) | fluid below the floor | behind the x walls | beyond the y walls | above "
            "z = 1 m | inside the box |",
            "|---|---|---|---|---|---|",
        ]
        for dx, k in leaks:
            cells = " | ".join(
                f"{k[f'{n}_max']}"
                + (
                    f" (t = {k[f'{n}_max_time']:.1f} s), up to {1000 * k[f'{n}_depth']:.0f} mm"
                    if k[f"{n}_max"]
                    else ""
                )
                for n in ("below_floor", "behind_x", "beyond_y", "above", "in_box")
            )
            rows.append(f"| {dx} | {cells} |")
    return "\n".join(rows)


IMPACT_HEAD = (
    "| dx (m) | probe | impact window exp / sim (s) | impulse sim / exp (Pa s) | the same in "
    "the experiment's window | peak of 10 ms means sim / exp (Pa) |"
)


def _impact_cells(c: dict) -> str:
    """'impulse sim / exp (error) | peak of 10 ms means sim / exp' of one pressure probe."""
    e = c["impulse_exp"]

    def err(v: float) -> str:
        return f"{100 * (v / e - 1):+.0f} %" if e > 0 else "n/a"

    fixed = c.get("impulse_sim_exp_window")
    fixed_cell = f"{fixed:.0f} ({err(fixed)})" if fixed is not None else "n/a"
    return (
        f"{c['impulse_sim']:.0f} / {e:.0f} ({err(c['impulse_sim'])}) | {fixed_cell} | "
        f"{c['peak10_sim']:.0f} / {c['peak10_exp']:.0f}"
    )


def impact_row(dx, name: str, c: dict) -> str:
    a, b = c["impulse_window"]
    a_s, _ = c.get("impulse_window_sim", (a, b))
    return f"| {dx} | {name} | {a:.3f} / {a_s:.3f} + 0.25 | {_impact_cells(c)} |"


def spheric_dt(m: dict) -> str:
    rows = [
        "| time step | median dt (s) | probe | peak sim / exp (Pa) | impulse sim / exp (Pa s) "
        "| the same in the experiment's window | peak of 10 ms means sim / exp (Pa) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, r in m.items():
        if not isinstance(r, dict) or "probes" not in r:
            continue
        for name, c in r["probes"].items():
            rows.append(
                f"| {label.replace('_', ' ')} | {r['dt_median']:.2e} | {name} | "
                f"{c['peak_sim']:.0f} / {c['peak_exp']:.0f} | {_impact_cells(c)} |"
            )
    return "\n".join(rows)


def spheric_convergence(m: dict) -> str:
    items = ("peak_mean_1ms", "peak_mean_10ms", "impulse")
    rows = [
        "| dx (m) | H / dx | fluid | steps to 0.7 s | median dt at the impact (s) | u_max (m/s) | "
        "probe | arrival sim / exp (s) | peak of 1 ms means (Pa) | peak of 10 ms means (Pa) | "
        "impulse (Pa s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    runs = [r for k, r in m.items() if k.startswith("dx") and isinstance(r, dict)]
    for r in runs:
        for name, c in r["probes"].items():
            acc = c.get("acceptance", {})

            def cell(item: str, acc=acc) -> str:
                a = acc.get(item)
                if a is None:
                    return "n/a"
                return f"{a['sim']:.0f} / {a['exp']:.0f} ({100 * a['rel']:+.0f} %)"

            rows.append(
                f"| {r['dx']} | {0.55 / r['dx']:.1f} | {r['n_fluid']:,} | {r['steps']} | "
                f"{r['dt_median_impact']:.2e} | {r['u_max']:.2f} | {name} | "
                f"{c['arrival_sim']:.3f} / {c['arrival_exp']:.3f} | "
                + " | ".join(cell(k) for k in items)
                + " |"
            )
    rows += [
        "",
        "Error against the experiment over the runs of each nominal spacing: mean (smallest, "
        "largest); acceptance +-30 % (peaks), +-20 % (impulse), on the mean:",
        "",
        "| nominal dx (m) | runs | probe | peak of 1 ms means | peak of 10 ms means | impulse |",
        "|---|---|---|---|---|---|",
    ]
    for k, e in m.items():
        if k.startswith("ensemble") and isinstance(e, dict):
            rows += _ensemble_rows(e, items)
    return "\n".join(rows)


#: Acceptance bands of the SPHERIC impact items (validation/signals.py ``ACCEPT``).
_IMPACT_BANDS = {
    "peak_mean_1ms": signals.ACCEPT["peak"],
    "peak_mean_10ms": signals.ACCEPT["peak"],
    "impulse": signals.ACCEPT["impulse"],
}


def _ensemble_rows(e: dict, items: tuple, lead: str = "") -> list[str]:
    """Rows of one nominal spacing's runs: per probe, mean (smallest, largest) error of each
    impact item and PASS / FAIL of the mean against its band."""
    rows = []
    for name, it in e["probes"].items():

        def ens(item: str, it=it) -> str:
            v = it[item]
            ok = "PASS" if abs(v["mean"]) <= _IMPACT_BANDS[item] else "FAIL"
            return f"{100 * v['mean']:+.0f} % ({100 * v['min']:+.0f}, {100 * v['max']:+.0f}): {ok}"

        rows.append(
            f"| {lead}{e['nominal']} | {len(e['spacings'])} | {name} | "
            + " | ".join(ens(i) for i in items)
            + " |"
        )
    return rows


def _subtable(title: str, header: str) -> list[str]:
    """The lines that open a further table of a generated block: a title and the header."""
    return ["", title, "", header, "|" + "---|" * (header.count("|") - 1)]


def time_step_spheric(m: dict) -> str:
    """docs/performance/solver.md: the SPHERIC impact per time-step setting, three runs 1 %
    apart at 0.055 and 0.04 m (``python -m validation.time_step --spheric-scatter LABEL``)."""
    items = ("peak_mean_1ms", "peak_mean_10ms", "impulse")
    rows = [
        "| cfl, force number, alpha | nominal dx (m) | runs | probe | peak of 1 ms means | "
        "peak of 10 ms means | impulse |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in m.values():
        if not isinstance(r, dict) or "ensembles" not in r:
            continue
        lead = f"{r['cfl']}, {r['force_number']}, {r['alpha']} | "
        for e in r["ensembles"].values():
            rows += _ensemble_rows(e, items, lead)
    fine = [r for r in m.values() if isinstance(r, dict) and r.get("violent")]
    if fine:
        rows += _subtable(
            "The closed-tank dam breaks at the same settings (`--violent-fine LABEL`):",
            "| cfl, force number, alpha | run | status (t sqrt(g/H)) | steps | u_max after the "
            "impact (sqrt(gH)) | abs volume drift max | solver build |",
        )
        for r in fine:
            for run, v in r["violent"].items():
                build = v.get("solver_build", r.get("solver_build", {})).get("sha256", "")
                rows.append(
                    f"| {r['cfl']}, {r['force_number']}, {r['alpha']} | {run} | {v['status']} "
                    f"({v['tau_reached']:.2f}) | {v['steps']} | "
                    f"{_f(v['u_max_after_impact_over_U'])} | "
                    f"{100 * v['volume_drift_maxabs']:.2f} % | {build} |"
                )
    long = [r for r in m.values() if isinstance(r, dict) and r.get("spheric_6s")]
    if long:
        rows += _subtable(
            "SPHERIC test 2 over the whole experiment, single runs (`--spheric-long LABEL`):",
            "| cfl, force number, alpha | dx (m) | status (t reached, s) | steps | abs volume "
            "drift max | P1 peak of 1 ms / 10 ms means, impulse | P3 the same | solver build |",
        )
        for r in long:
            s6 = r["spheric_6s"]
            for dx, v in s6["runs"].items():
                probes = [
                    ", ".join(f"{100 * v[p][k]:+.0f} %" for k in items if k in v[p])
                    for p in ("P1", "P3")
                ]
                rows.append(
                    f"| {r['cfl']}, {r['force_number']}, {r['alpha']} | {dx} | {v['status']} "
                    f"({v['t_reached']:.2f}) | {v['steps']} | "
                    f"{100 * v['volume_drift_maxabs']:.2f} % | {probes[0]} | {probes[1]} | "
                    f"{s6['solver_build']['sha256']} |"
                )
    return "\n".join(rows)


def solitary_runup(m: dict) -> str:
    rows = [
        "| H / d | H / dx | dx (m) | fluid | status | R / d | non-breaking law R / d | "
        "R at x (m) | abs volume drift max | u_max (m/s) | steps | wall clock (s) | "
        "solver build |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    runs = [r for k, r in m.items() if k.startswith("H") and isinstance(r, dict)]
    build = (m.get("solver_build") or {}).get("sha256", "-")
    for r in sorted(runs, key=lambda r: (r["H_over_d"], r["per_height"])):
        at = r.get("max_runup_at") or [float("nan")]
        rows.append(
            f"| {r['H_over_d']} | {r['per_height']} | {r['dx']:.4g} | {r['n_fluid']:,} | "
            f"{r['status']} | {r['R_over_d']:.3f} | {r['R_over_d_law']:.2f} | {at[0]:.3f} | "
            f"{100 * r['volume_drift_maxabs']:.2f} % | {r['u_max']:.2f} | {r['steps']} | "
            f"{r['wall_clock_s']:.0f} | {(r.get('solver_build') or {}).get('sha256', build)} |"
        )
    return "\n".join(rows)


def _monai_runs(m: dict) -> list[dict]:
    """The runs (``dx<spacing>`` entries) of a validation/monai_valley.py metrics file, coarsest
    first."""
    return sorted(
        (r for k, r in m.items() if k.startswith("dx") and isinstance(r, dict)),
        key=lambda r: -r["dx"],
    )


def monai_valley(m: dict) -> str:
    """Runs, gauges and run-up of validation/monai_valley.py (mm, s, m)."""
    runs = _monai_runs(m)

    def mm(v: float) -> str:
        return "-" if v != v else f"{1000 * v:+.1f}"

    def s(v: float) -> str:
        return "-" if v != v else f"{v:.2f}"

    rows = [
        "| dx (m) | status | t reached (s) | fluid at start / end | wall | injected / withdrawn "
        "/ lost | steps | wall clock (s) | abs volume drift max | u_max (m/s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        rows.append(
            f"| {r['dx']:g} | {r['status']} | {r['t_reached']:.2f} | {r['n_fluid_start']:,} / "
            f"{r['n_fluid']:,} | {r['n_wall']:,} | {r['injected']:,} / {r['withdrawn']:,} / "
            f"{r['removed_lost']:,} | "
            f"{r['steps']:,} | {r['wall_clock_s']:.0f} | {100 * r['volume_drift_maxabs']:.2f} % "
            f"| {r['u_max']:.2f} |"
        )
    rows += [
        "",
        "| dx (m) | gauge | initial eta (mm) | first wet (s) | first trough (mm) at (s) | "
        "main peak (mm) at (s) | 0.1 s mean: trough (mm) at (s) | 0.1 s mean: peak (mm) at (s) "
        "| the gauge's cell: ground (mm), max depth (mm), arrival (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        for g, c in r["gauges"].items():
            rows.append(
                f"| {r['dx']:g} | {g} | {mm(c['initial'])} | {s(c['first_wet_t'])} | "
                f"{mm(c['trough'])} at {s(c['trough_t'])} | {mm(c['peak'])} at "
                f"{s(c['peak_t'])} | {mm(c['trough_mean'])} at {s(c['trough_t_mean'])} | "
                f"{mm(c['peak_mean'])} at {s(c['peak_t_mean'])} | {mm(c['cell_ground'])}, "
                f"{1000 * c['cell_max_depth']:.1f}, {s(c['cell_arrival_t'])} |"
            )
    rows += [
        "",
        "| dx (m) | cells | wet threshold (mm) | run-up (mm) at (x, y) (m) | its arrival (s) | "
        "wet cells above z = 0 |",
        "|---|---|---|---|---|---|",
    ]
    for r in runs:
        b = r["valley_box"]
        box = f"x {b[0]:g}-{b[1]:g}, y {b[2]:g}-{b[3]:g}"
        crest = f"first wet at t >= {r['crest_entry_t']:g} s (the crest's entry)"
        for key, what in (
            ("runup", "all"),
            ("runup_valley", f"valley box ({box})"),
            ("runup_after_crest", crest),
            ("runup_valley_after_crest", f"valley box, {crest}"),
        ):
            a = r[key]
            rows.append(
                f"| {r['dx']:g} | {what} | {1000 * r['threshold']:g} | {mm(a['z'])} at "
                f"({s(a['x'])}, {s(a['y'])}) | {s(a['arrival_t'])} | {a['cells']} |"
            )
    return "\n".join(rows)


def monai_valley_no_wave(m: dict) -> str:
    """The Monai model without a wave (validation/monai_valley.py ``--no-wave``): mm, s, m."""

    def at(q: dict) -> str:
        if q["z"] != q["z"]:
            return "-"
        return f"{1000 * q['z']:+.1f} at ({q['x']:.2f}, {q['y']:.2f}), {q['arrival_t']:.2f}"

    rows = [
        "| dx (m) | status | t reached (s) | fluid at start / end | injected / withdrawn / lost "
        "| u_max (m/s) | land cells dry at t = 0, wet later | wet cells above z = 0 | highest "
        "wet ground (mm) at (x, y) (m), its arrival (s) | the same in the valley box |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in _monai_runs(m):
        a, v = r["runup"], r["runup_valley"]
        rows.append(
            f"| {r['dx']:g} | {r['status']} | {r['t_reached']:.2f} | {r['n_fluid_start']:,} / "
            f"{r['n_fluid']:,} | {r['injected']:,} / {r['withdrawn']:,} / {r['removed_lost']:,} "
            f"| {r['u_max']:.2f} | {r['cells_wet_later']:,} | {a['cells']} | {at(a)} | "
            f"{at(v)} (cells: {v['cells']}) |"
        )
    return "\n".join(rows)


def alpha(m: dict) -> str:
    rows = [
        "| alpha | still water: volume drift final / max abs | floor p std (Pa) | floor p error | "
        "PPE it | still water: status | dam break L/20: volume drift final / max abs | "
        "wall p noise (Pa) | PPE it | dam break: status |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def status(r: dict) -> str:
        s = f"{r.get('status', '')}, {r.get('t_reached', float('nan')):.3g} s"
        if r.get("t_unstable", float("nan")) == r.get("t_unstable"):
            s += f", unstable from {r['t_unstable']:.3g} s"
        if r.get("n_removed"):
            s += f", {r['n_removed']} removed"
        return s

    for a, s in m.get("still_water_2d", {}).items():
        d = m.get("dam_break_2d", {}).get(a, {})
        rows.append(
            f"| {a} | {100 * s['volume_drift_final']:+.3f} % / {100 * s['volume_drift_maxabs']:.3f}"
            f" % | {s['p_std']:.1f} | {s['p_error_pct']:+.2f} % | {s['ppe_iterations_mean']:.0f} | "
            f"{status(s)} | "
            f"{100 * d.get('volume_drift_final', float('nan')):+.3f} % / "
            f"{100 * d.get('volume_drift_maxabs', float('nan')):.3f} % | "
            f"{d.get('p_wall_noise_std', float('nan')):.1f} | "
            f"{d.get('ppe_iterations_mean', float('nan')):.0f} | {status(d)} |"
        )
    return "\n".join(rows)


def ppe_tolerance(m: dict) -> str:
    rows = [
        "| tolerance | still water 2D: PPE it / floor p error / std (Pa) / mean displacement (dx) "
        "| still water 3D: PPE it / mean displacement (dx) | SPHERIC dx = 0.055 m: PPE it / "
        "H2 RMS / H4 RMS (m) / P1 impact impulse (Pa s) |",
        "|---|---|---|---|",
    ]
    for tol, r in m.items():
        if not isinstance(r, dict) or "still_water" not in r:
            continue
        s2, s3 = r["still_water"]["still_water_2d"], r["still_water"]["still_water_3d"]
        sp = r["spheric_test2"]
        pr = sp["probes"]
        rows.append(
            f"| {tol} | {s2['ppe_iterations_mean']:.2f} / {s2['p_floor_error_pct']:+.2f} % / "
            f"{s2['p_floor_std']:.1f} / {s2['disp_mean_dx']:.3f} | "
            f"{s3['ppe_iterations_mean']:.2f} / {s3['disp_mean_dx']:.3f} | "
            f"{sp['ppe_iterations_mean']:.2f} / {pr['H2']['rms']:.4f} / {pr['H4']['rms']:.4f} / "
            f"{pr['P1']['impulse_sim']:.0f} |"
        )
    spread = m.get("spread_2d")
    if spread:
        rows += [
            "",
            "| tolerance (2D tank only) | PPE it | floor p error / std (Pa) "
            "| mean displacement (dx) |",
            "|---|---|---|---|",
        ]
        for tol, r in spread.items():
            s2 = r["still_water_2d"]
            rows.append(
                f"| {tol} | {s2['ppe_iterations_mean']:.2f} | {s2['p_floor_error_pct']:+.2f} % / "
                f"{s2['p_floor_std']:.1f} | {s2['disp_mean_dx']:.3f} |"
            )
    return "\n".join(rows)


def _f(v, fmt: str = ".2f", scale: float = 1.0) -> str:
    """A number formatted, "n/a" for None / nan."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{scale * v:{fmt}}"


def _ok(b: bool) -> str:
    return "PASS" if b else "FAIL"


def _acceptance_cell(a: dict, fmt: str) -> str:
    """One impact item of signals.acceptance: sim / exp (values in ``fmt``), the relative error
    and PASS / FAIL against its band."""
    return (
        f"{a['sim']:{fmt}} / {a['exp']:{fmt}} ({100 * a['rel']:+.0f} %, "
        f"+-{100 * a['band']:.0f} %: {_ok(a['pass'])})"
    )


def violent_2d(m: dict) -> str:
    runs = m.get("runs", {})
    rows = [
        "| run | fluid | status, t sqrt(g/H) reached | abs volume drift max | first impact "
        "(t sqrt(g/H)) | u_max after it / sqrt(gH) (at) | u_max > 4 sqrt(gH) from | energy: "
        "largest increase / all increases / lost (% of available PE) | momentum residual max "
        "x / z (of M g t) | free-surface fraction start / max / last 5 | highest fluid / roof (m) "
        "| wall clock (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        sf = r["surface_fraction"]
        rows.append(
            f"| {name} | {r['n_fluid']} | {r['status']}, {r['tau_reached']:.2f} | "
            f"{_f(r['volume_drift_maxabs'], '.2f', 100)} % | {_f(r['tau_impact'])} | "
            f"{_f(r['u_max_after_impact_over_U'], '.3g')} ({_f(r['tau_u_max_after_impact'])}) | "
            f"{_f(r['tau_u_over_bound'])} | {_f(r['energy_increase_max'], '.3g', 100)} / "
            f"{_f(r['energy_injected'], '.3g', 100)} / {_f(r['energy_lost'], '.3g', 100)} | "
            f"{_f(r['momentum_residual_max'][0], '.3g')} / "
            f"{_f(r['momentum_residual_max'][1], '.3g')} | {_f(sf['start'])} / "
            f"{_f(sf['max_after_impact'])} / {_f(sf['mean_last_5'])} | {r['z_fluid_max']:.3f} / "
            f"{r['roof']} | {_f(r['wall_clock_s'], '.0f')} |"
        )
    top = (m.get("solver_build") or {}).get("sha256")
    other = [
        f"{name} (solver build {r['solver_build']['sha256']})"
        for name, r in runs.items()
        if (r.get("solver_build") or {}).get("sha256") not in (None, top)
    ]
    if other:
        rows += ["", f"Rows of another build than the one above: {', '.join(other)}."]
    rows += [
        "",
        "Before the speed first exceeds 4 sqrt(gH) (the whole run if it never does):",
        "",
        "| run | up to t sqrt(g/H) | abs volume drift max | energy: largest increase / all "
        "increases / lost (% of available PE) | momentum residual max x / z | highest fluid (m) |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        b = r.get("before_u_bound", {})
        if "energy_increase_max" not in b:
            rows.append(f"| {name} | n/a | | | | |")
            continue
        rows.append(
            f"| {name} | {b['tau_end']:.2f} | {_f(b['volume_drift_maxabs'], '.2f', 100)} % | "
            f"{_f(b['energy_increase_max'], '.3g', 100)} / {_f(b['energy_injected'], '.3g', 100)}"
            f" / {_f(b['energy_lost'], '.3g', 100)} | {_f(b['momentum_residual_max'][0], '.3g')}"
            f" / {_f(b['momentum_residual_max'][1], '.3g')} | {_f(b.get('z_fluid_max'), '.3f')} |"
        )
    rows += [
        "",
        "Far-wall pressure (over rho g H): peaks of running means in the first impact window "
        "(t sqrt(g/H) 2-4.5) and the second (4.5-7.4), simulated / Buchner (B only); pressure "
        "noise about the 10 ms mean:",
        "",
        "| run | first: 1 ms / 10 ms means | second: 1 ms / 10 ms means | RMS of the 10 ms means "
        "- experiment | noise at the sensor, t sqrt(g/H) 3.5-5 | noise at the floor probe, "
        "20-25 |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        pk = r["peaks"]

        def pair(k: str, pk=pk) -> str:
            v = pk[k]
            e = f" / {v['exp']:.3g}" if "exp" in v else ""
            return f"{_f(v['sim'], '.3g')}{e}"

        nz = r["noise"]
        sensor = nz.get("sensor", {}).get("rel")
        rows.append(
            f"| {name} | {pair('first_1ms')}; {pair('first_10ms')} | {pair('second_1ms')}; "
            f"{pair('second_10ms')} | {_f(r.get('rms_10ms_vs_exp'), '.3g')} | "
            f"{_f(sensor, '.3g')} | {_f(nz['base_late']['rel'], '.3g')} |"
        )
    acc_rows = []
    for name, r in runs.items():
        for win, acc in r.get("acceptance", {}).items():
            imp = r["impulse"][win]

            def cell(item: str, acc=acc) -> str:
                return _acceptance_cell(acc[item], ".3f")

            ws, we = imp["tau_sim"], imp["tau_exp"]
            acc_rows.append(
                f"| {name} | {win}: {ws[0]:.2f}-{ws[1]:.2f} / {we[0]:.2f}-{we[1]:.2f} | "
                f"{cell('peak_mean_1ms')} | {cell('peak_mean_10ms')} | {cell('impulse')} |"
            )
    if acc_rows:
        rows += [
            "",
            "Buchner's sensor, acceptance (the bands and the impact window of SPHERIC test 2: "
            "the first impact over [arrival - 0.05 s, arrival + 0.2 s] of each record's own "
            "arrival, the second over the fixed window to the end of the digitised record; "
            "pressure over rho g H, impulse over rho g H sqrt(H/g)):",
            "",
            "| run | impact: window sim / exp (t sqrt(g/H)) | peak of 1 ms means sim / exp | "
            "peak of 10 ms means "
            "sim / exp | impulse sim / exp |",
            "|---|---|---|---|---|",
            *acc_rows,
        ]
    rows += ["", "| run | no blow-up | abs volume drift < 1 % | u_max after impact < 4 sqrt(gH) |"]
    rows += ["|---|---|---|---|"]
    for name, r in runs.items():
        c = r["checks"]
        rows.append(
            f"| {name} | {_ok(c['no_blow_up'])} | {_ok(c['volume_drift_below_1pct'])} | "
            f"{_ok(c['u_max_after_impact_below_4U'])} |"
        )
    ta = m.get("time_axis")
    if ta:
        sims = ", ".join(f"{k} {_f(v)}" for k, v in ta["sim_rise_tau"].items())
        rows += [
            "",
            f"Buchner time axis: the digitised pressure first exceeds 0.25 rho g H at column 1 = "
            f"{ta['exp_rise_column']:.3f}, i.e. t sqrt(g/H) = "
            f"{ta['exp_rise_tau_if_sqrt_g_over_H']:.2f} read as t sqrt(g/H) or "
            f"{ta['exp_rise_tau_if_sqrt_2g_over_H']:.2f} read as t sqrt(2g/H); the Ritter "
            f"(frictionless) front arrives at {ta['ritter_arrival_tau']:.2f}; simulated rise: "
            f"{sims}. Reading used: {ta['reading']}.",
        ]
    return "\n".join(rows)


def spheric_acceptance(m: dict) -> str:
    rows = [
        "| dx (m) | status, t reached (s) | abs volume drift max | u_max (m/s, at s) |",
        "|---|---|---|---|",
    ]
    for _, r in m.items():
        if isinstance(r, dict) and "probes" in r:
            rows.append(
                f"| {r['dx']} | {r['status']}, {r['t_reached']:.2f} | "
                f"{_f(r.get('volume_drift_maxabs'), '.2f', 100)} % | "
                f"{_f(r.get('u_max'))} ({_f(r.get('u_max_time'), '.3f')}) |"
            )
    rows += [
        "",
        "| dx (m) | probe | peak of 1 ms means sim / exp (Pa) | peak of 10 ms means sim / exp "
        "(Pa) | impact impulse sim / exp (Pa s) | noise 1.5-2.0 s sim / exp (Pa) | noise "
        "3.0-4.25 s sim / exp (Pa) |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, r in m.items():
        if not (isinstance(r, dict) and "probes" in r):
            continue
        for name, c in r["probes"].items():
            acc = c.get("acceptance")
            if not acc:
                continue

            def cell(item: str, acc=acc) -> str:
                return _acceptance_cell(acc[item], ".0f")

            nz = c.get("noise", {})

            def noise(k: str, nz=nz) -> str:
                v = nz.get(k, {})
                return f"{_f(v.get('sim'), '.0f')} / {_f(v.get('exp'), '.0f')}"

            rows.append(
                f"| {r['dx']} | {name} | {cell('peak_mean_1ms')} | {cell('peak_mean_10ms')} | "
                f"{cell('impulse')} | {noise('early')} | {noise('late')} |"
            )
    sustained, stretches = [], []
    for _, r in m.items():
        if not (isinstance(r, dict) and "probes" in r):
            continue
        for name, c in r["probes"].items():
            if "sustained" not in c:
                continue
            cells = " | ".join(
                f"{_f(v['sim'], '.0f')} / {_f(v['exp'], '.0f')}" for v in c["sustained"].values()
            )
            sustained.append(f"| {r['dx']} | {name} | {cells} |")
            stretches = list(c["sustained"])
    if sustained:
        rows += [
            "",
            "Mean pressure after the impact peak, from each signal's own arrival (Pa, sim / exp):",
            "",
            "| dx (m) | probe | " + " | ".join(f"arrival + {k} s" for k in stretches) + " |",
            "|---|---|" + "---|" * len(stretches),
            *sustained,
        ]
    return "\n".join(rows)


def _verdicts(acc: dict) -> list[str]:
    """One cell per impact item: the relative error and PASS / FAIL against its band."""
    return [
        f"{100 * acc[k]['rel']:+.0f} % ({_ok(acc[k]['pass'])})"
        for k in ("peak_mean_1ms", "peak_mean_10ms", "impulse")
    ]


def impacts_spheric(m: dict) -> str:
    """docs/validation.md: SPHERIC test 2's impact items and pressure noise at a glance."""
    rows = [
        "| dx (m) | probe | peak of 1 ms means | peak of 10 ms means | impulse | noise "
        "1.5-2.0 s sim / exp (Pa) |",
        "|---|---|---|---|---|---|",
    ]
    for _, r in m.items():
        if not (isinstance(r, dict) and "probes" in r):
            continue
        for name, c in r["probes"].items():
            if c.get("acceptance"):
                nz = c.get("noise", {}).get("early", {})
                rows.append(
                    f"| {r['dx']} | {name} | " + " | ".join(_verdicts(c["acceptance"])) + " | "
                    f"{_f(nz.get('sim'), '.0f')} / {_f(nz.get('exp'), '.0f')} |"
                )
    return "\n".join(rows)


def impacts_buchner(m: dict) -> str:
    """docs/validation.md: Buchner's wall sensor (violent_2d, geometry B) at a glance."""
    rows = [
        "| H / dx | impact | peak of 1 ms means | peak of 10 ms means | impulse | noise at the "
        "sensor, t sqrt(g/H) 3.5-5 (Pa) |",
        "|---|---|---|---|---|---|",
    ]
    for r in m.get("runs", {}).values():
        for win, acc in r.get("acceptance", {}).items():
            pa = r["noise"].get("sensor", {}).get("pa") if win == "first" else None
            rows.append(
                f"| {r['H_over_dx']} | {win} | " + " | ".join(_verdicts(acc)) + " | "
                f"{_f(pa, '.0f') if win == 'first' else ''} |"
            )
    return "\n".join(rows)


def demo_long(m: dict) -> str:
    b = m["bernoulli_model"]
    c = m["checks"]
    return "\n".join(
        [
            "| model | status, t reached (s) | u_max (m/s, at s) | bound (m/s) | the model's "
            "sqrt(u0^2 + 2 g dz) (m/s) | above the bound from (s), share of steps | abs volume "
            "drift max / final | removed | checks: no blow-up / drift / u_max |",
            "|---|---|---|---|---|---|---|---|---|",
            f"| {m['model']} (dx = {m['spacing']} m, to {m['end_time']} s) | {m['status']}, "
            f"{m['t_reached']:.2f} | {m['u_max']:.2f} ({m['u_max_time']:.2f}) | {m['u_bound']} | "
            f"{b['bound']:.1f} (u0 {b['u0']:.2f}, dz {b['drop']:.1f} m) | "
            f"{_f(m['t_over_bound'])}, {100 * m['steps_over_bound_fraction']:.1f} % | "
            f"{100 * m['volume_drift_maxabs']:.2f} % / {100 * m['volume_drift_final']:+.2f} % | "
            f"{m['n_removed']} | {_ok(c['no_blow_up'])} / {_ok(c['volume_drift_below_1pct'])} / "
            f"{_ok(c['u_max_below_bound'])} |",
        ]
    )


def demo_loads(m: dict) -> str:
    rows = m.get("loads")
    if rows is None:
        return f"{NOT_GENERATED}: python -m validation.demo_long --loads-only"
    out = [
        "| building | p filtered / raw (kPa) | F filtered / raw (kN) | F at (s) | FEMA (kN) | "
        "F / FEMA | h (m), h u^2 (m^3/s^2) in front of the face |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['name'] or r['body']} | {_f(r['max_pressure_kpa'], '.0f')} / "
            f"{_f(r['max_pressure_raw_kpa'], '.0f')} | {_f(r['max_force_kn'], '.0f')} / "
            f"{_f(r['max_force_raw_kn'], '.0f')} | {_f(r['t_max_force_s'])} | "
            f"{_f(r['fema_force_kn'], '.0f')} | {_f(r['force_over_fema'])} | "
            f"{_f(r['fema_depth_m'], '.1f')}, {_f(r['fema_momentum_flux_m3s2'], '.0f')} |"
        )
    ok = m["checks"].get("loads_within_factor_2_of_fema")
    out.append("")
    out.append(
        f"{len(rows)} buildings wet over {m['end_time']} s; all within a factor 2 of the "
        f"estimate: {_ok(bool(ok))}."
    )
    return "\n".join(out)


def time_step(m: dict) -> str:
    out = [
        "| cfl, force number, alpha | still water 2D / 3D: floor p error, mean displacement "
        "(dx), u_max settled (mm/s) | dam break A, H/dx = 40: status, u_max after impact "
        "(sqrt(gH)), volume max | SPHERIC 0.055 m to 2 s: P1 / P3 peak 1 ms, 10 ms, impulse "
        "| column 0.015 m: wall s per sim s (load average before), steps, PPE iterations, dt "
        "limit shares | solver build |",
        "|---|---|---|---|---|---|",
    ]
    for r in m.values():
        if not isinstance(r, dict) or "cfl" not in r:
            continue
        sw = " / ".join(
            f"{w['p_floor_error_pct']:+.2f} %, {w['disp_mean_dx']:.3f}, "
            f"{1000 * w['u_max_settled_max']:.1f}"
            for w in r["still_water"].values()
        )
        a = r["dam_break_A40"]
        dam = (
            f"{a['status']} (tau {a['tau_reached']:.1f}), {_f(a['u_max_after_impact_over_U'])}, "
            f"{100 * a['volume_drift_maxabs']:.2f} %"
        )
        sp = r["spheric_0.055"]
        sph = " / ".join(
            f"{_f(sp[p].get('peak_mean_1ms'), '+.0%')}, {_f(sp[p].get('peak_mean_10ms'), '+.0%')}, "
            f"{_f(sp[p].get('impulse'), '+.0%')}"
            for p in ("P1", "P3")
        )
        c = r["column_0.015"]
        shares = ", ".join(f"{k} {100 * v:.0f} %" for k, v in c["dt_limit_share"].items() if v > 0)
        load = _f(c.get("load_average_before"), ".1f")
        col = (
            f"{c['wall_s_per_sim_s']:.0f} (load {load}), {c['steps']}, "
            f"{c['ppe_iterations_mean']:.1f}, {shares}"
        )
        setting = f"{r['cfl']}, {r['force_number']}, {r.get('alpha', 0.05)}"
        build = (r.get("solver_build") or m.get("solver_build") or {}).get("sha256", "-")
        out.append(f"| {setting} | {sw} | {dam} | {sph} | {col} | {build} |")
    return "\n".join(out)


# --- sections: which table goes into which page, from which result files ---------------------


@dataclass(frozen=True)
class Section:
    """One generated block: ``render`` of the data of ``source`` goes into ``page``; ``select``
    (if given) picks what of the data the block shows (its builds are those of the block)."""

    name: str
    page: str
    source: str
    render: Callable[[Any], str]
    select: Callable[[Any], Any] | None = None

    def paths(self) -> list[Path]:
        """The result files this block is generated from (empty: not available)."""
        p = REPO / self.source
        return sorted(p.parent.glob(p.name)) if "*" in p.name else [p] * p.is_file()

    def data(self) -> Any:
        paths = self.paths()
        if not paths:
            return None
        if self.source.endswith(".jsonl"):
            data = [json.loads(ln) for p in paths for ln in p.read_text().splitlines() if ln]
        else:
            data = json.loads(paths[0].read_text())
        return self.select(data) if self.select else data


def _metrics(check: str) -> str:
    return f"validation/results/{check}/metrics.json"


BENCH = "validation/results/bench/*.jsonl"
#: The records of the Rust bench examples (``--json FILE``), the latest of each run shown.
OPS, STEPS = "validation/results/step/ops_bench.jsonl", "validation/results/step/step_bench.jsonl"
LATEST = example_tables.latest_runs
VAL, PERF = "docs/validation/", "docs/performance/"
BOUNDARIES = "docs/boundaries.md"
SECTIONS = {
    s.name: s
    for s in [
        Section("still_water", VAL + "still-water.md", _metrics("still_water"), still_water),
        Section("dam_break_2d", VAL + "dam-break-2d.md", _metrics("dam_break_2d"), dam_break),
        Section("spheric_test2", VAL + "spheric-test2.md", _metrics("spheric_test2"), spheric),
        Section(
            "spheric_test2_acceptance",
            VAL + "spheric-test2.md",
            _metrics("spheric_test2"),
            spheric_acceptance,
        ),
        Section(
            "impacts_spheric", "docs/validation.md", _metrics("spheric_test2"), impacts_spheric
        ),
        Section("impacts_buchner", "docs/validation.md", _metrics("violent_2d"), impacts_buchner),
        Section(
            "spheric_test2_lid", VAL + "spheric-test2.md", _metrics("spheric_test2_lid"), spheric
        ),
        Section(
            "spheric_test2_dt", VAL + "spheric-test2.md", _metrics("spheric_test2_dt"), spheric_dt
        ),
        Section(
            "spheric_front",
            VAL + "spheric-test2.md",
            _metrics("spheric_front"),
            spheric_front.table,
        ),
        Section(
            "spheric_test2_convergence",
            VAL + "spheric-test2.md",
            _metrics("spheric_test2_convergence"),
            spheric_convergence,
        ),
        Section("alpha", VAL + "alpha.md", _metrics("alpha"), alpha),
        Section(
            "solitary_runup",
            VAL + "solitary-runup.md",
            _metrics("solitary_runup"),
            solitary_runup,
        ),
        Section("monai_valley", VAL + "monai-valley.md", _metrics("monai_valley"), monai_valley),
        Section(
            "monai_valley_no_wave",
            VAL + "monai-valley.md",
            _metrics("monai_valley_no_wave"),
            monai_valley_no_wave,
        ),
        Section(
            "ppe_tolerance", VAL + "ppe-tolerance.md", _metrics("ppe_tolerance"), ppe_tolerance
        ),
        Section("violent_2d", VAL + "violent-flows.md", _metrics("violent_2d"), violent_2d),
        Section("demo_long", VAL + "violent-flows.md", _metrics("demo_long"), demo_long),
        Section("demo_loads", VAL + "violent-flows.md", _metrics("demo_long"), demo_loads),
        Section("bench", PERF + "solver.md", BENCH, perf_tables.bench),
        Section("time_step", PERF + "solver.md", _metrics("time_step"), time_step),
        Section(
            "time_step_spheric",
            PERF + "solver.md",
            _metrics("time_step_spheric"),
            time_step_spheric,
        ),
        Section("bench_split", PERF + "solver.md", BENCH, perf_tables.bench_split),
        Section(
            "reference_comparison", PERF + "solver.md", BENCH, perf_tables.reference_comparison
        ),
        Section(
            "spheric_time", PERF + "solver.md", _metrics("spheric_test2"), perf_tables.spheric_time
        ),
        Section(
            "solitary_time",
            PERF + "solver.md",
            _metrics("solitary_runup"),
            perf_tables.wave_tank_time,
            perf_tables.solitary_runs,
        ),
        Section(
            "monai_time",
            PERF + "solver.md",
            _metrics("monai_valley"),
            perf_tables.wave_tank_time,
            perf_tables.monai_runs,
        ),
        Section(
            "column",
            PERF + "solver.md",
            "validation/results/bench/column.jsonl",
            perf_tables.column,
            perf_tables.column_records,
        ),
        Section("step_ops", PERF + "step.md", OPS, example_tables.ops_bench, LATEST),
        Section("step_bench", PERF + "step.md", STEPS, example_tables.step_bench, LATEST),
        Section("ppe_ops", PERF + "ppe.md", OPS, example_tables.ppe_ops, LATEST),
        Section("ppe_rebuilds", PERF + "ppe.md", STEPS, example_tables.ppe_rebuilds, LATEST),
        Section(
            "still_water_tests",
            VAL + "still-water.md",
            _metrics("still_water_tests"),
            cargo_tables.still_water_tests,
        ),
        Section("inflow", BOUNDARIES, _metrics("inflow"), cargo_tables.inflow),
        Section(
            "inflow_mass_balance",
            BOUNDARIES,
            _metrics("inflow"),
            cargo_tables.inflow_mass_balance,
        ),
        Section(
            "long_wave_inlet",
            BOUNDARIES,
            _metrics("long_wave_inlet"),
            cargo_tables.long_wave_inlet,
        ),
        Section(
            "absorbing_inlet",
            BOUNDARIES,
            _metrics("absorbing_inlet"),
            cargo_tables.absorbing_inlet,
        ),
        Section("wavemaker", BOUNDARIES, _metrics("wavemaker"), cargo_tables.wavemaker),
        Section(
            "prepare_synthetic",
            PERF + "prepare.md",
            _metrics("prepare_times"),
            prepare_times.synthetic_table,
        ),
        Section(
            "prepare_cases",
            PERF + "prepare.md",
            _metrics("prepare_times"),
            prepare_times.cases_table,
        ),
        Section("render_times", PERF + "render.md", _metrics("render_times"), render_times.table),
        Section(
            "town_models", "docs/kochi-reference.md", _metrics("town_models"), town_models.table
        ),
        Section(
            "mpi_bench",
            "docs/scaling.md",
            "validation/results/scaling/mpi_bench.jsonl",
            perf_tables.mpi_bench,
        ),
        Section(
            "mpi_compare",
            "docs/scaling.md",
            "validation/results/scaling/mpi_compare.jsonl",
            perf_tables.mpi_compare,
        ),
        Section(
            "spheric_ranks", "docs/scaling.md", _metrics("spheric_ranks"), perf_tables.spheric_ranks
        ),
        Section(
            "violent_ranks", "docs/scaling.md", _metrics("violent_ranks"), perf_tables.violent_ranks
        ),
        Section("monai_ranks", "docs/scaling.md", _metrics("monai_ranks"), perf_tables.monai_ranks),
        Section("demo_ranks", "docs/scaling.md", _metrics("demo_ranks"), perf_tables.demo_ranks),
        Section(
            "solitary_ranks",
            "docs/scaling.md",
            _metrics("solitary_ranks"),
            perf_tables.solitary_ranks,
        ),
        Section(
            "scaling_model",
            "docs/scaling.md",
            "validation/results/scaling/partition_model.jsonl",
            scaling_model.table,
        ),
    ]
}
#: Names for several sections at once.
GROUPS = {
    "validation": [n for n, s in SECTIONS.items() if s.page.startswith(VAL)],
    "performance": [n for n, s in SECTIONS.items() if s.page.startswith(PERF)],
    "violent": [
        "violent_2d",
        "spheric_test2_acceptance",
        "impacts_spheric",
        "impacts_buchner",
        "demo_long",
        "demo_loads",
    ],
    "docs": [n for n, s in SECTIONS.items() if not s.page.startswith((VAL, PERF))],
    "tests": [
        "still_water_tests",
        "inflow",
        "inflow_mass_balance",
        "long_wave_inlet",
        "absorbing_inlet",
        "wavemaker",
    ],
}
GROUPS["all"] = list(SECTIONS)

#: A block whose result files are not available starts with this (and is kept as written).
NOT_GENERATED = "Not yet generated"


def begin_marker(name: str) -> str:
    return f"<!-- begin generated: python -m validation.report {name} --write -->"


def end_marker(name: str) -> str:
    return f"<!-- end generated: {name} -->"


MARKER = re.compile(
    r"<!-- (begin|end) generated: (?:python -m validation\.report )?(\w+)(?: --write)? -->"
)


def _provenance(section: Section, data: Any) -> str:
    files = ", ".join(str(p.relative_to(REPO)) for p in section.paths())
    if isinstance(data, dict):
        # The builds of the entries that carry one (runs saved by a subset of the check,
        # common.kept_runs; the tests' metrics: one per test), and the check's build for the
        # entries that do not (all of them in most checks).
        entries = [v for v in data.values() if isinstance(v, dict)]
        found = [v.get("solver_build") for v in entries]
        if not any(found) or not all(found):
            found.append(data.get("solver_build"))
    else:
        found = [r.get("solver_build") for r in data]
    builds = sorted({b["sha256"] for b in found if b})
    build = f"; solver build sha256 {', '.join(builds)}" if builds else ""
    return f"Generated from {files}{build}."


def generate(name: str) -> str | None:
    """The body of block ``name`` from its result files; None when they are not available."""
    section = SECTIONS[name]
    data = section.data()
    if data is None:
        return None
    return f"{_provenance(section, data)}\n\n{section.render(data).rstrip()}"


def read_block(text: str, name: str) -> str | None:
    """The body between the markers of block ``name`` in ``text`` (stripped); None if absent."""
    b, e = begin_marker(name), end_marker(name)
    if text.count(b) != 1 or text.count(e) != 1:
        return None
    a, z = text.index(b) + len(b), text.index(e)
    return text[a:z].strip() if a <= z else None


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the body of block ``name`` replaced by ``body``."""
    if read_block(text, name) is None:
        raise ValueError(f"no single block {begin_marker(name)!r} ... {end_marker(name)!r}")
    a = text.index(begin_marker(name)) + len(begin_marker(name))
    return text[:a] + "\n\n" + body.rstrip() + "\n\n" + text[text.index(end_marker(name)) :]


def blocks_in(text: str) -> list[str]:
    """Names of the generated blocks that ``text`` opens, in order."""
    return [m.group(2) for m in MARKER.finditer(text) if m.group(1) == "begin"]


def write(name: str) -> str:
    """Rewrite block ``name`` in its page; returns what was done."""
    section = SECTIONS[name]
    page = REPO / section.page
    body = generate(name)
    if body is None:
        return f"kept    {name} ({section.page}): no {section.source}"
    text = page.read_text()
    new = replace_block(text, name, body)
    if new != text:
        page.write_text(new)
        return f"wrote   {name} ({section.page})"
    return f"same    {name} ({section.page})"


def check(name: str) -> str | None:
    """What is wrong with block ``name`` in its page (None: it is what the generator makes, or
    it has no result files and says so)."""
    section = SECTIONS[name]
    page = REPO / section.page
    if not page.is_file():
        return f"{section.page} is missing"
    body = read_block(page.read_text(), name)
    if body is None:
        return f"{section.page} has no single block {begin_marker(name)}"
    want = generate(name)
    if want is None:
        if not body.startswith(NOT_GENERATED):
            return f"{name}: no {section.source}, but the block does not say '{NOT_GENERATED}'"
        return None
    if body != want:
        return f"{name}: {section.page} differs from {section.source} (run --write)"
    return None


def _names(args: list[str]) -> list[str]:
    out: list[str] = []
    for a in args or ["all"]:
        for n in GROUPS.get(a, [a]):
            if n not in SECTIONS:
                raise SystemExit(f"unknown section {a!r}: one of {sorted(SECTIONS | GROUPS)}")
            if n not in out:
                out.append(n)
    return out


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m validation.report",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("sections", nargs="*", help="section or group names (default: all)")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--write", action="store_true", help="rewrite the blocks in the docs")
    mode.add_argument("--check", action="store_true", help="exit 1 if a block is out of date")
    a = ap.parse_args(argv)
    names = _names(a.sections)
    if a.write:
        for n in names:
            print(write(n))
        return 0
    if a.check:
        problems = [p for n in names if (p := check(n))]
        for p in problems:
            print(p)
        return 1 if problems else 0
    for n in names:
        print(f"### {n} ({SECTIONS[n].page})\n")
        print(generate(n) or f"(no {SECTIONS[n].source})")
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
