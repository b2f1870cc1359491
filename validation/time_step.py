"""How far the time-step limits go: ``python -m validation.time_step``.

The adaptive step is dt = min(cfl dx / u_max, force_number sqrt(h / g), visc_number h^2 / nu,
dt_max) (step.rs ``choose_dt``). The density-error term of the PPE, alpha (rho0 - rho) / dt^2,
corrects a fraction alpha of the density error per step, so a longer step needs a larger alpha
to hold the volume; each setting of ``SETTINGS`` (cfl, force_number, alpha) runs

- still water, 2D (cases/still_water_2d.toml, dx = 0.02 m, 5 s) and 3D
  (cases/still_water_3d.toml, dx = 0.02 m, 2 s): floor-pressure error, mean displacement and
  the largest speed after settling (still_water.analyse);
- the closed-tank dam break A at H/dx = 40 to t sqrt(g/H) = 25 (violent_2d.analyse): its checks,
  u_max after the first impact in sqrt(g H), |volume drift| max;
- SPHERIC test 2 at dx = 0.055 m to 2 s (the impact): P1 and P3 peak of 1 ms / 10 ms means and
  impulse against the experiment;
- the column dam break (cases/dam_break_column_3d.toml, dx = 0.015 m, 0.5 s): wall seconds per
  simulated second (with the 1-minute load average before the run: the figure is a timing),
steps, and which limit set dt (steps.csv ``dt_limit``).

Results in validation/results/time_step/metrics.json, the table in
docs/performance/solver.md (``python -m validation.report time_step --write``). The column's
wall time is a timing: run the study alone on the machine.
"""

from __future__ import annotations

import numpy as np

from tsunamisph.bench import dt_limit_share
from validation import spheric_test2, still_water, violent_2d
from validation.common import (
    CASES,
    RESULTS,
    kept_runs,
    log,
    read_csv,
    run_case,
    save_metrics,
    with_build,
)

#: label -> (cfl, force_number, alpha); the first is the solver's default. Every other
#: numerical parameter is the solver's default of the build that ran the row (the table names
#: each row's build: rows of a build without the position correction are marked).
SETTINGS = {
    "cfl 0.2, force 0.025, alpha 0.05": (0.2, 0.025, 0.05),
    "cfl 0.4, force 0.025, alpha 0.05": (0.4, 0.025, 0.05),
    "cfl 0.4, force 0.1, alpha 0.05": (0.4, 0.1, 0.05),
    "cfl 0.6, force 0.1, alpha 0.05": (0.6, 0.1, 0.05),
    "cfl 0.2, force 0.025, alpha 0.2": (0.2, 0.025, 0.2),
    "cfl 0.4, force 0.05, alpha 0.2": (0.4, 0.05, 0.2),
    "cfl 0.4, force 0.1, alpha 0.2": (0.4, 0.1, 0.2),
    "cfl 0.4, force 0.1, alpha 0.5": (0.4, 0.1, 0.5),
    "cfl 0.4, force 0.1, alpha 1": (0.4, 0.1, 1.0),
    "cfl 0.6, force 0.1, alpha 0.5": (0.6, 0.1, 0.5),
    "cfl 0.6, force 0.1, alpha 1": (0.6, 0.1, 1.0),
}


def _setting(label: str) -> dict:
    """The numerics of the setting ``label`` (case keys)."""
    return dict(zip(("cfl", "force_number", "alpha"), SETTINGS[label], strict=True))


def _edits(label: str) -> dict:
    """The case edits of the setting ``label``."""
    return {"numerics": _setting(label)}


def _slug(label: str) -> str:
    return label.replace(", ", "_").replace(" ", "")


def still(root, edits: dict) -> dict:
    out = {}
    for name in ("still_water_2d", "still_water_3d"):
        case, depth, dx, t_end, _, _ = still_water.CASES_RUN[name]
        d = root / name
        run_case(CASES / case, d, spacing=dx, t_end=t_end, edits=edits)
        m = still_water.analyse(d, depth, dx, t_end)
        out[name] = {
            k: m[k] for k in ("steps", "p_floor_error_pct", "disp_mean_dx", "u_max_settled_max")
        }
    return out


def dam_break(root, edits: dict) -> dict:
    geom, n = violent_2d.GEOMETRIES["A"], 40
    d = root / "violent_A_H40"
    violent_2d.run(geom, n, out=d, edits=edits)
    m = violent_2d.analyse(d, geom, n)
    return {
        "status": m["status"],
        "tau_reached": m["tau_reached"],
        "steps": m["steps"],
        "u_max_after_impact_over_U": m["u_max_after_impact_over_U"],
        "volume_drift_maxabs": m["volume_drift_maxabs"],
        "checks": m["checks"],
    }


def spheric(root, edits: dict) -> dict:
    exp = spheric_test2.load_experiment()
    dx, t_end = spheric_test2.QUICK
    d = root / "spheric_0.055"
    s = run_case(CASES / "spheric_test2.toml", d, spacing=dx, t_end=t_end, edits=edits)
    out = {"status": s["status"], "steps": s["steps"]}
    return {**out, **impact(read_csv(d / "probes.csv"), exp, t_end)}


def impact(pr: dict, exp: dict, t_end: float) -> dict:
    """P1 and P3 of the probes ``pr`` against the experiment ``exp`` over 0 ... ``t_end``: the
    relative errors of the impact acceptance (spheric_test2.acceptance), empty for a probe
    without an impact."""
    out = {}
    for name in ("P1", "P3"):
        c = spheric_test2.compare_probe(pr, exp, name, t_end)
        acc = spheric_test2.acceptance(c) if "impulse_sim" in c else {}
        out[name] = {k: a["rel"] for k, a in acc.items()}
    return out


def column(root, edits: dict) -> dict:
    import os

    d = root / "column_0.015"
    load = os.getloadavg()[0]
    s = run_case(CASES / "dam_break_column_3d.toml", d, spacing=0.015, t_end=0.5, edits=edits)
    st = read_csv(d / "steps.csv")
    return {
        "status": s["status"],
        "steps": s["steps"],
        "wall_s_per_sim_s": s["wall_clock_seconds"] / float(st["time"][-1]),
        "load_average_before": load,
        "ppe_iterations_mean": float(np.mean(st["ppe_iterations"])),
        "dt_mean": float(np.mean(st["dt"])),
        "dt_limit_share": dt_limit_share([{"dt_limit": c} for c in st["dt_limit"]]),
    }


#: The SPHERIC impact at a setting as in ``spheric_test2 --convergence``: three runs 1 % apart
#: in spacing at each of the acceptance spacings, to 0.7 s (``--spheric-scatter LABEL ...``).
SCATTER_RUNS = {n: spheric_test2.CONVERGENCE_RUNS[n] for n in (0.055, 0.04)}


def spheric_scatter(labels: list[str]) -> dict:
    """The impact acceptance of SPHERIC test 2 (P1 and P3: mean, smallest and largest error of
    the peaks of 1 ms and 10 ms means and of the impulse over three runs 1 % apart in spacing,
    at 0.055 and 0.04 m) for each setting of ``labels``; kept in
    validation/results/time_step_spheric/metrics.json beside the settings run before."""
    metrics = kept_runs("time_step_spheric", "")
    for label in labels:
        log(f"time step, SPHERIC scatter: {label}")
        m = spheric_test2.convergence(
            SCATTER_RUNS, edits=_edits(label), check=f"time_step_spheric/{_slug(label)}"
        )
        # The setting's other studies (``violent``, ``spheric_6s``) stay, each with its build.
        metrics[label] = {
            **metrics.get(label, {}),
            **with_build(
                {
                    **_setting(label),
                    "ensembles": {k: v for k, v in m.items() if k.startswith("ensemble")},
                    "u_max": max(v["u_max"] for k, v in m.items() if k.startswith("dx")),
                    "steps": {k: v["steps"] for k, v in m.items() if k.startswith("dx")},
                }
            ),
        }
    save_metrics("time_step_spheric", metrics)
    return metrics


#: SPHERIC test 2 over the whole experiment at a setting (``--spheric-long LABEL ...``): the
#: acceptance spacings to 6 s, as validation/spheric_test2.py runs them at the defaults.
LONG_SPACINGS, LONG_END = (0.055, 0.04), 6.0


def spheric_long(labels: list[str]) -> dict:
    """SPHERIC test 2 to 6 s at 0.055 and 0.04 m for each setting of ``labels``: status, steps,
    |volume drift| max (the sloshing after the impact is where a longer step compresses the
    water) and the impact acceptance of P1 and P3 (single runs); kept with the build that ran
    them under ``spheric_6s`` in validation/results/time_step_spheric/metrics.json."""
    exp = spheric_test2.load_experiment()
    metrics = kept_runs("time_step_spheric", "")
    for label in labels:
        entry = metrics.setdefault(label, with_build(_setting(label)))
        runs = {}
        for dx in LONG_SPACINGS:
            log(f"time step, SPHERIC to {LONG_END:g} s: {label}, dx = {dx}")
            d = RESULTS / "time_step_spheric" / _slug(label) / f"spheric_6s_{dx}"
            s = run_case(
                CASES / "spheric_test2.toml", d, spacing=dx, t_end=LONG_END, edits=_edits(label)
            )
            st = read_csv(d / "steps.csv")
            runs[f"{dx:g}"] = {
                "status": s["status"],
                "t_reached": float(st["time"][-1]),
                "steps": s["steps"],
                "volume_drift_maxabs": float(np.max(np.abs(st["volume_drift"]))),
                **impact(read_csv(d / "probes.csv"), exp, 2.0),
            }
        entry["spheric_6s"] = with_build({"runs": runs})
    save_metrics("time_step_spheric", metrics)
    return metrics


def violent_fine(labels: list[str], levels: tuple[int, ...] = (80,)) -> dict:
    """The closed-tank dam breaks A and B at H/dx = ``levels`` to t sqrt(g/H) = 25 for each
    setting of ``labels`` (status, u_max after the first impact, volume), kept beside the
    SPHERIC scatter in validation/results/time_step_spheric/metrics.json."""
    metrics = kept_runs("time_step_spheric", "")
    for label in labels:
        out = metrics.setdefault(label, with_build(_setting(label))).setdefault("violent", {})
        for name in ("A", "B"):
            for n in levels:
                log(f"time step, violent: {label}, {name} at H/dx = {n}")
                geom = violent_2d.GEOMETRIES[name]
                d = RESULTS / "time_step_spheric" / _slug(label) / f"violent_{name}_H{n}"
                violent_2d.run(geom, n, out=d, edits=_edits(label))
                m = violent_2d.analyse(d, geom, n)
                out[f"{name}_H{n}"] = with_build(
                    {
                        k: m[k]
                        for k in (
                            "status",
                            "tau_reached",
                            "steps",
                            "u_max_after_impact_over_U",
                            "volume_drift_maxabs",
                            "checks",
                        )
                    }
                )
    save_metrics("time_step_spheric", metrics)
    return metrics


def main(labels: list[str] | None = None) -> dict:
    # --only adds to (or replaces) the settings it names in the kept results, each kept row
    # with the build that ran it.
    metrics = kept_runs("time_step", "") if labels else {}
    for label in SETTINGS:
        if labels and label not in labels:
            continue
        edits = _edits(label)
        root = RESULTS / "time_step" / _slug(label)
        log(f"time step: {label}")
        m = _setting(label)
        m["still_water"] = still(root, edits)
        m["dam_break_A40"] = dam_break(root, edits)
        m["spheric_0.055"] = spheric(root, edits)
        m["column_0.015"] = column(root, edits)
        metrics[label] = with_build(m)
        log(f"  {m}")
    save_metrics("time_step", metrics)
    return metrics


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m validation.time_step", description=__doc__)
    ap.add_argument("--only", nargs="*", help="labels of SETTINGS to run (default: all)")
    ap.add_argument(
        "--spheric-scatter",
        nargs="+",
        metavar="LABEL",
        help="the SPHERIC impact over three runs 1 %% apart at 0.055 and 0.04 m, per setting",
    )
    ap.add_argument(
        "--violent-fine",
        nargs="+",
        metavar="LABEL",
        help="the closed-tank dam breaks A and B at H/dx = 80 (or --levels), per setting",
    )
    ap.add_argument(
        "--levels", type=int, nargs="+", default=[80], help="H/dx of --violent-fine (80)"
    )
    ap.add_argument(
        "--spheric-long",
        nargs="+",
        metavar="LABEL",
        help="SPHERIC test 2 at 0.055 and 0.04 m to 6 s (volume, impact), per setting",
    )
    a = ap.parse_args()
    if a.spheric_long:
        spheric_long(a.spheric_long)
    elif a.spheric_scatter:
        spheric_scatter(a.spheric_scatter)
    elif a.violent_fine:
        violent_fine(a.violent_fine, tuple(a.levels))
    else:
        main(a.only)
