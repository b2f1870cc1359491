"""The bundled demo model (a clip of Merewether, NSW; ``tsunamisph demo``) run to 30 s instead
of the demo's 5 s: does the solver stay sane over a long town run?

The model is prepared from the demo's configuration (python/tsunamisph/data/demo_merewether/
prepare.toml, 1 m spacing; a 4 m block of water on the sea side moving inland at sqrt(g h)) into
validation/results/demo_long/prepare/ (kept while the configuration is unchanged), and the run
case is the demo's (``tsunamisph.demo.write_case``: the model's walls and water in a tank whose
four side faces are walls, the top open, the demo's probes) with ``END_TIME`` = 30 s and
snapshots every ``OUTPUT_INTERVAL``. ``--quick``: the demo's ``--tiny`` model (2 m spacing, a
60 m x 40 m strip) to 5 s.

Metrics (steps.csv, summary.json):

- status (completed / blown_up / crashed / stalled: the time step stayed at the CFL step of
  100 sqrt(g h), h = 4 m, or below for 200 steps), time reached, steps, wall clock, removed
  particles;
- volume drift: max |volume_drift| over the steps and its final value;
- the largest particle speed over the run (``u_max`` of steps.csv, every step) and its time,
  against ``U_BOUND`` = 25 m/s, the Bernoulli bound of the demo: no particle can be faster than
  the initial speed plus what the largest fall of the water gives. From the prepared model:
  u <= sqrt(u0^2 + 2 g dz), with u0 the largest initial speed and dz the drop from the top of
  the water (highest fluid particle + dx/2) to the lowest terrain surface point; both figures are
  recorded (``bernoulli_model``); ``t_over_bound`` is the first time u_max > 25 m/s and
  ``steps_over_bound_fraction`` the share of steps above it;
- building loads (``post`` of the run, docs/post.md): for every building the run wetted, the
  filtered and raw pressure and force maxima and the FEMA P-646 estimate from the same run's
  flow (``fema_force_kn``), with ``force_over_fema``; the check asks 1/2 <= F / FEMA <= 2 for
  every wet building with an estimate. ``--loads-only`` recomputes them from the kept run folder
  without running again.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from validation.common import (
    PLOTS,
    RESULTS,
    G,
    figure,
    log,
    prepared_model,
    read_csv,
    run_case,
    save_metrics,
)

END_TIME = 30.0
OUTPUT_INTERVAL = 2.5
QUICK_END_TIME = 5.0
U_BOUND = 25.0


def prepared(tiny: bool) -> tuple[Path, float]:
    """The demo model prepared into results (re-prepared only when the configuration text or
    ``tiny`` changed); returns (prepare folder, spacing)."""
    from tsunamisph import demo

    cfg = demo._config(tiny)
    key = f"{demo.CONFIG.read_text()}|{tiny}"
    prep = prepared_model(cfg, key, RESULTS / "demo_long" / ("tiny" if tiny else "full"))
    return prep, float(cfg.spacing)


def bernoulli_bound(prep: Path, dx: float) -> dict:
    """sqrt(u0^2 + 2 g dz) of the module doc from the prepared model's arrays."""
    import json

    model = prep / "model"
    body = np.load(model / "boundary" / "body.npy")
    sp = np.load(model / "boundary" / "surface_point.npy")
    kinds = {
        b["id"]: b.get("kind") for b in json.loads((model / "model.json").read_text())["bodies"]
    }
    terrain = np.array([kinds.get(int(b)) == "terrain" for b in body])
    water = np.load(model / "fluid" / "position.npy")
    u0 = float(np.linalg.norm(np.load(model / "fluid" / "velocity.npy"), axis=1).max())
    z_top = float(water[:, 2].max() + dx / 2)
    z_low = float(sp[terrain, 2].min())
    return {
        "u0": u0,
        "z_water_top": z_top,
        "z_terrain_min": z_low,
        "drop": z_top - z_low,
        "bound": math.sqrt(u0**2 + 2 * G * (z_top - z_low)),
    }


LOAD_KEYS = (
    "max_pressure_kpa",
    "max_pressure_raw_kpa",
    "max_force_kn",
    "t_max_force_s",
    "max_force_raw_kn",
    "fema_force_kn",
    "force_over_fema",
    "fema_depth_m",
    "fema_momentum_flux_m3s2",
)


def loads(run: Path) -> list[dict]:
    """The building rows of ``post`` on ``run`` (maps skipped) for the buildings it wetted,
    the most loaded (filtered force) first, with the figures of ``LOAD_KEYS``."""
    from tsunamisph.post.api import post_run

    rows = [r for r in post_run(run, maps=False)["buildings"] if r.get("max_force_kn") is not None]
    rows.sort(key=lambda r: -r["max_force_kn"])
    return [
        {"body": r["body"], "name": r["name"], **{k: r.get(k) for k in LOAD_KEYS}} for r in rows
    ]


def loads_check(rows: list[dict]) -> bool:
    """Every wet building with an estimate within a factor 2 of it (issue criterion)."""
    ratios = [r["force_over_fema"] for r in rows if r["force_over_fema"] is not None]
    return bool(ratios) and all(0.5 <= q <= 2.0 for q in ratios)


def run_case_file(quick: bool) -> tuple[Path, Path, float, float]:
    """The run case of the module doc written beside the prepared model; returns (case, prepare
    folder, spacing, end time)."""
    from tsunamisph import demo

    prep, dx = prepared(tiny=quick)
    end = QUICK_END_TIME if quick else END_TIME
    case = prep.parent / "case_template.toml"
    demo.write_case(
        case,
        prep,
        spacing=dx,
        end_time=end,
        interval=OUTPUT_INTERVAL,
        probes=demo._front_probes(prep, dx),
    )
    return case, prep, dx, end


def analyse(
    out: Path, prep: Path, dx: float, end: float, model: str, summary: dict | None = None
) -> dict:
    """The metrics of the module doc of the finished run folder ``out`` (its steps.csv, the loads
    from ``post`` of it, and ``summary``, by default its summary.json) of the model prepared in
    ``prep``."""
    import json

    if summary is None:
        summary = json.loads((out / "summary.json").read_text())
    st = read_csv(out / "steps.csv")
    k = int(np.argmax(st["u_max"]))
    over = st["u_max"] > U_BOUND
    m = {
        "model": model,
        "spacing": dx,
        "end_time": end,
        "status": summary["status"],
        "message": summary.get("message", ""),
        "t_reached": float(st["time"][-1]),
        "steps": int(st["step"][-1]),
        "n_fluid": int(st["n_fluid"][0]),
        "n_removed": int(summary.get("n_removed", 0) or 0),
        "wall_clock_s": float(summary.get("wall_clock_seconds", float("nan"))),
        "volume_drift_maxabs": float(np.max(np.abs(st["volume_drift"]))),
        "volume_drift_final": float(st["volume_drift"][-1]),
        "u_max": float(st["u_max"][k]),
        "u_max_time": float(st["time"][k]),
        "u_bound": U_BOUND,
        "t_over_bound": float(st["time"][np.argmax(over)]) if over.any() else float("nan"),
        "steps_over_bound_fraction": float(over.mean()),
        "bernoulli_model": bernoulli_bound(prep, dx),
        "loads": loads(out),
    }
    m["checks"] = {
        "no_blow_up": m["status"] == "completed",
        "volume_drift_below_1pct": m["volume_drift_maxabs"] < 0.01,
        "u_max_below_bound": m["u_max"] < U_BOUND,
        "loads_within_factor_2_of_fema": loads_check(m["loads"]),
    }
    return m


def main(quick: bool = False, loads_only: bool = False) -> dict:
    case, prep, dx, end = run_case_file(quick)
    out = prep.parent / "run"
    if loads_only:
        # The kept metrics of the kept run, with its solver build: only the loads are new.
        import json

        path = RESULTS / "demo_long" / "metrics.json"
        m = json.loads(path.read_text())
        kept = (out / "validation_key.txt").is_file() and (out / "summary.json").is_file()
        if not kept:
            raise SystemExit(
                f"{out}: no finished run to read the loads of; run without --loads-only"
            )
        m["loads"] = loads(out)
        m["checks"]["loads_within_factor_2_of_fema"] = loads_check(m["loads"])
        path.write_text(json.dumps(m, indent=2, default=float) + "\n")
        return m
    # Stop a runaway: steps at the CFL step (0.2 dx / u) of 100 sqrt(g h), h the block's 4 m.
    summary = run_case(case, out, t_end=end, stall_dt=0.2 * dx / (100 * math.sqrt(G * 4.0)))
    st = read_csv(out / "steps.csv")
    m = analyse(out, prep, dx, end, "tiny" if quick else "full", summary)
    b = m["bernoulli_model"]
    log(
        f"demo long ({m['model']}, dx = {dx} m, to {end} s): {m['status']} at t = "
        f"{m['t_reached']:.2f} s ({m['steps']} steps, {m['n_fluid']} fluid, {m['n_removed']} "
        f"removed, {m['wall_clock_s']:.0f} s wall){' - ' + m['message'] if m['message'] else ''}"
    )
    log(
        f"demo long: u_max {m['u_max']:.2f} m/s at {m['u_max_time']:.2f} s against {U_BOUND} m/s "
        f"(model's Bernoulli figure sqrt(u0^2 + 2 g dz) = {b['bound']:.1f} m/s: u0 "
        f"{b['u0']:.2f} m/s, drop {b['drop']:.1f} m); above the bound from "
        f"{m['t_over_bound']:.2f} s, {100 * m['steps_over_bound_fraction']:.1f} % of the steps; "
        f"|volume drift| max {100 * m['volume_drift_maxabs']:.2f} %, final "
        f"{100 * m['volume_drift_final']:+.2f} %; checks {m['checks']}"
    )
    plt = figure()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    axes[0].semilogy(st["time"], st["u_max"], lw=0.8)
    axes[0].axhline(U_BOUND, color="k", ls="--", lw=0.8, label=f"bound {U_BOUND} m/s")
    axes[0].set(xlabel="t (s)", ylabel="u_max (m/s)", title="demo: largest particle speed")
    axes[1].plot(st["time"], 100 * st["volume_drift"], lw=0.8)
    axes[1].set(xlabel="t (s)", ylabel="volume drift (%)", title="demo: volume drift")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    PLOTS.mkdir(parents=True, exist_ok=True)
    fig.savefig(PLOTS / "demo_long.png", dpi=110)
    plt.close(fig)
    save_metrics("demo_long", m)
    return m


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m validation.demo_long", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="the tiny demo model to 5 s")
    ap.add_argument(
        "--loads-only", action="store_true", help="recompute the loads of the kept run folder"
    )
    a = ap.parse_args()
    if a.quick and a.loads_only:
        ap.error("--loads-only recomputes the full run's loads; it does not take --quick")
    main(quick=a.quick, loads_only=a.loads_only)
