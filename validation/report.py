"""Markdown tables of the validation metrics: ``python -m validation.report``.

Reads validation/results/<check>/metrics.json (written by the checks) and prints the tables that
docs/validation.md holds, so that the document can be refreshed after a new run.
"""

from __future__ import annotations

import json

from validation.common import RESULTS


def _load(check: str) -> dict | None:
    p = RESULTS / check / "metrics.json"
    return json.loads(p.read_text()) if p.is_file() else None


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
        rows += ["", IMPACT_HEAD, "|---|---|---|---|---|"]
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
    "| dx (m) | probe | impact window (s) | impulse sim / exp (Pa s) | peak of 10 ms means "
    "sim / exp (Pa) |"
)


def _impact_cells(c: dict) -> str:
    """'impulse sim / exp (error) | peak of 10 ms means sim / exp' of one pressure probe."""
    e = c["impulse_exp"]
    err = f"{100 * (c['impulse_sim'] / e - 1):+.0f} %" if e > 0 else "n/a"
    return (
        f"{c['impulse_sim']:.0f} / {e:.0f} ({err}) | {c['peak10_sim']:.0f} / {c['peak10_exp']:.0f}"
    )


def impact_row(dx, name: str, c: dict) -> str:
    a, b = c["impulse_window"]
    return f"| {dx} | {name} | {a:.3f}-{b:.3f} | {_impact_cells(c)} |"


def spheric_dt(m: dict) -> str:
    rows = [
        "| time step | median dt (s) | probe | peak sim / exp (Pa) | impulse sim / exp (Pa s) "
        "| peak of 10 ms means sim / exp (Pa) |",
        "|---|---|---|---|---|---|",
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


def main() -> None:
    for check, fn in [
        ("still_water", still_water),
        ("dam_break_2d", dam_break),
        ("spheric_test2", spheric),
        ("spheric_test2_lid", spheric),
        ("spheric_test2_dt", spheric_dt),
        ("alpha", alpha),
        ("ppe_tolerance", ppe_tolerance),
    ]:
        m = _load(check)
        print(f"### {check}\n")
        print(fn(m) if m else "(no results)")
        if m and "solver_build" in m:
            b = m["solver_build"]
            print(f"\nsolver build: {b['file']} {b['mtime']} UTC, sha256 {b['sha256']}")
        print()


if __name__ == "__main__":
    main()
