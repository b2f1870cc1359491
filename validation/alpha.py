"""The density-invariance relaxation alpha of the stabilized PPE (numerics.alpha): volume drift
and pressure noise for alpha = 0 (divergence-free), 0.01, 0.05, 0.5 (the default) and 1
(density-invariant), at the default time step.

Runs (temporary case copies with ``numerics.alpha`` changed, in validation/results/alpha/):

- still water 2D (cases/still_water_2d.toml, dx = 0.02 m, 3 s, about 580 steps): volume drift
  (steps.csv ``volume_drift`` at the last step and its largest magnitude) and pressure noise
  ``std(p_bottom)`` over the settled window t >= 1.5 s, with the mean floor-pressure error
  ``100 (mean p - rho0 g H) / (rho0 g H)`` in % (H = 0.5 m);
- 2D dam break (cases/dam_break_2d.toml as in validation/dam_break_2d.py, dx = L/20, 0.4 s):
  volume drift at the end, a violent flow where the density error accumulates; pressure noise of
  the right-wall probe: std of p - (its 11-sample running mean) over 0.25 s <= t <= 0.4 s.

A run that goes unstable (``U_UNSTABLE``) is evaluated and plotted only before the onset; its
status, end time, onset time and removed particles are recorded with the metrics.
"""

from __future__ import annotations

import numpy as np

from validation.common import (
    CASES,
    PLOTS,
    RESULTS,
    RHO0,
    G,
    figure,
    read_csv,
    run_case,
    save_metrics,
)
from validation.dam_break_2d import TANK_X

ALPHAS = [0.0, 0.01, 0.05, 0.5, 1.0]
SW = (0.02, 3.0, 0.5)  # spacing, t_end, depth
SW_QUICK = (0.04, 1.0, 0.5)
DB = (0.146 / 20, 0.4)
#: u_max (m/s) above which a run counts as unstable: every metric is taken before the first step
#: beyond it (a run that blows up is stopped by the solver with huge pressures and speeds, and
#: those must not enter the noise). Still water: 1 m/s (the spurious noise is 0.1-0.4 m/s);
#: dam break: 5 m/s (the surge front runs at about 2.4 m/s).
U_UNSTABLE = {"still_water": 1.0, "dam_break": 5.0}


def stable_part(run_dir, st: dict, pr: dict, u_lim: float) -> tuple[dict, dict, dict]:
    """steps.csv / probes.csv cut before the first step with u_max > u_lim, and the run's status,
    end time, removed particles and that onset time (nan if never)."""
    import json

    summ = json.loads((run_dir / "summary.json").read_text())
    bad = st["u_max"] > u_lim
    t_bad = float(st["time"][np.argmax(bad)]) if bad.any() else float("nan")
    info = {
        "status": summ["status"],
        "t_reached": float(st["time"][-1]),
        "n_removed": int(summ.get("n_removed", 0)),
        "t_unstable": t_bad,
    }
    if bad.any():
        st = {k: v[st["time"] < t_bad] for k, v in st.items()}
        pr = {k: v[pr["time"] < t_bad] for k, v in pr.items()}
    return st, pr, info


def still_water(alpha: float, quick: bool) -> tuple[dict, dict]:
    dx, t_end, depth = SW_QUICK if quick else SW
    run_dir = RESULTS / "alpha" / f"still_water_2d_alpha{alpha}_dx{dx}"
    run_case(
        CASES / "still_water_2d.toml",
        run_dir,
        spacing=dx,
        t_end=t_end,
        edits={"numerics": {"alpha": alpha}},
    )
    pr, st = read_csv(run_dir / "probes.csv"), read_csv(run_dir / "steps.csv")
    st, pr, info = stable_part(run_dir, st, pr, U_UNSTABLE["still_water"])
    win = pr["time"] >= 0.5 * t_end
    p_ref = RHO0 * G * depth
    m = {
        **info,
        "steps": int(st["step"][-1]),
        "volume_drift_final": float(st["volume_drift"][-1]),
        "volume_drift_maxabs": float(np.max(np.abs(st["volume_drift"]))),
        "p_std": float(np.std(pr["p_bottom"][win])),
        "p_error_pct": float(100 * (np.mean(pr["p_bottom"][win]) - p_ref) / p_ref),
        "ppe_iterations_mean": float(np.mean(st["ppe_iterations"])),
    }
    return m, {"steps": st, "probes": pr}


def dam_break(alpha: float) -> tuple[dict, dict]:
    dx, t_end = DB
    run_dir = RESULTS / "alpha" / f"dam_break_2d_alpha{alpha}_dx{dx:.5f}"
    run_case(
        CASES / "dam_break_2d.toml",
        run_dir,
        spacing=dx,
        t_end=t_end,
        edits={"numerics": {"alpha": alpha}, "tank": {"max": [TANK_X, 0.438]}},
    )
    pr, st = read_csv(run_dir / "probes.csv"), read_csv(run_dir / "steps.csv")
    st, pr, info = stable_part(run_dir, st, pr, U_UNSTABLE["dam_break"])
    p = pr["p_right_wall"]
    smooth = np.convolve(p, np.ones(11) / 11, mode="same")
    win = (pr["time"] >= 0.25) & (pr["time"] <= 0.4)
    m = {
        **info,
        "steps": int(st["step"][-1]),
        "volume_drift_final": float(st["volume_drift"][-1]),
        "volume_drift_maxabs": float(np.max(np.abs(st["volume_drift"]))),
        "p_wall_noise_std": float(np.std((p - smooth)[win])),
        "ppe_iterations_mean": float(np.mean(st["ppe_iterations"])),
    }
    return m, {"steps": st, "probes": pr}


def main(quick: bool = False) -> dict:
    metrics = {"still_water_2d": {}, "dam_break_2d": {}}
    data = {"still_water_2d": {}, "dam_break_2d": {}}
    for a in ALPHAS:
        m, d = still_water(a, quick)
        metrics["still_water_2d"][str(a)] = m
        data["still_water_2d"][a] = d
        print(
            f"alpha={a} still water 2D: {m['steps']} steps, volume drift final "
            f"{100 * m['volume_drift_final']:+.3f} % (max |.| {100 * m['volume_drift_maxabs']:.3f} "
            f"%), floor p std {m['p_std']:.1f} Pa, mean error {m['p_error_pct']:+.2f} %, PPE "
            f"{m['ppe_iterations_mean']:.1f} it; status {m['status']} at t = {m['t_reached']:.3f} "
            f"s, unstable from {m['t_unstable']:.3f} s, {m['n_removed']} particles removed",
            flush=True,
        )
        m, d = dam_break(a)
        metrics["dam_break_2d"][str(a)] = m
        data["dam_break_2d"][a] = d
        print(
            f"alpha={a} dam break 2D L/20: {m['steps']} steps, volume drift final "
            f"{100 * m['volume_drift_final']:+.3f} % (max |.| {100 * m['volume_drift_maxabs']:.3f} "
            f"%), wall-pressure noise {m['p_wall_noise_std']:.1f} Pa, PPE "
            f"{m['ppe_iterations_mean']:.1f} it; status {m['status']} at t = {m['t_reached']:.3f} "
            f"s, unstable from {m['t_unstable']:.3f} s, {m['n_removed']} particles removed",
            flush=True,
        )
    plt = figure()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for a in ALPHAS:
        sw, db = data["still_water_2d"][a], data["dam_break_2d"][a]
        ax[0].plot(sw["steps"]["step"], 100 * sw["steps"]["volume_drift"], label=f"alpha={a}")
        ax[1].plot(sw["probes"]["time"], sw["probes"]["p_bottom"], lw=0.7, label=f"alpha={a}")
        ax[2].plot(db["steps"]["time"], 100 * db["steps"]["volume_drift"], label=f"alpha={a}")
    ax[0].set(xlabel="step", ylabel="volume drift (%)", title="still water 2D: volume drift")
    ax[1].axhline(RHO0 * G * 0.5, color="k", ls="--", lw=0.8, label="rho0 g H")
    ax[1].set(xlabel="t (s)", ylabel="p_bottom (Pa)", title="still water 2D: floor pressure")
    ax[1].set_ylim(0.0, 4.0 * RHO0 * G * 0.5)
    ax[2].set(xlabel="t (s)", ylabel="volume drift (%)", title="2D dam break L/20: volume drift")
    for x in ax:
        x.grid(alpha=0.3)
        x.legend(fontsize=8)
    fig.tight_layout()
    PLOTS.mkdir(parents=True, exist_ok=True)
    fig.savefig(PLOTS / "alpha.png", dpi=110)
    plt.close(fig)
    save_metrics("alpha", metrics)
    return metrics
