"""Still water in a tank, 2D (cases/still_water_2d.toml) and 3D (cases/still_water_3d.toml).

Metrics (printed, and in validation/results/still_water/metrics.json):

- floor pressure error (%): ``100 (mean(p_floor) - rho0 g H) / (rho0 g H)`` with the mean of the
  floor probe over the settled window ``t >= t_settle`` (the second half of the run) and H the
  initial water depth; ``p_std`` (Pa) is the standard deviation of the probe over the same window
  (pressure noise).
- level error (m): mean of the level probe over the window minus H.
- mean displacement (dx): ``mean_i |x_i(t_last) - x_i(t_first)| / dx`` over the fluid particles
  present in the first and the last snapshot, matched by ``id``; also the largest one.
- volume drift: the ``volume_drift`` column of steps.csv (relative) at the last step and its
  largest magnitude, with the number of steps.
- spurious speed (m/s): ``u_max`` of steps.csv (largest fluid speed) in the settled window, max and
  mean; and from the last snapshot the largest speed among free-surface particles and among
  interior particles.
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
    read_snapshot,
    run_case,
    save_metrics,
    snapshots,
)

#: name -> (case file, depth H (m), spacing, t_end, quick spacing, quick t_end)
CASES_RUN = {
    "still_water_2d": ("still_water_2d.toml", 0.5, 0.02, 5.0, 0.04, 1.0),
    "still_water_3d": ("still_water_3d.toml", 0.24, 0.02, 2.0, 0.04, 1.0),
}


def analyse(run_dir, depth: float, dx: float, t_end: float) -> dict:
    """The metrics above for one run folder."""
    probes = read_csv(run_dir / "probes.csv")
    steps = read_csv(run_dir / "steps.csv")
    t_settle = 0.5 * t_end
    win = probes["time"] >= t_settle
    p_ref = RHO0 * G * depth
    p_mean = float(np.mean(probes["p_floor" if "p_floor" in probes else "p_bottom"][win]))
    p_col = probes["p_floor" if "p_floor" in probes else "p_bottom"]
    level = probes["level_mid"]
    first, last = (read_snapshot(p) for p in (snapshots(run_dir)[0], snapshots(run_dir)[-1]))

    def fluid(s):
        m = s["kind"] == 0
        return s["id"][m].astype(np.int64), s["points"][m], s["velocity"][m], s["free_surface"][m]

    id0, x0, _, _ = fluid(first)
    id1, x1, v1, fs1 = fluid(last)
    common, i0, i1 = np.intersect1d(id0, id1, return_indices=True)
    disp = np.linalg.norm(x1[i1] - x0[i0], axis=1) / dx
    speed = np.linalg.norm(v1, axis=1)
    swin = steps["time"] >= t_settle
    drift = steps["volume_drift"]
    return {
        "dx": dx,
        "t_end": float(steps["time"][-1]),
        "steps": int(steps["step"][-1]),
        "depth": depth,
        "p_ref": p_ref,
        "p_floor_mean": p_mean,
        "p_floor_error_pct": 100.0 * (p_mean - p_ref) / p_ref,
        "p_floor_std": float(np.std(p_col[win])),
        "level_error": float(np.mean(level[win]) - depth),
        "disp_mean_dx": float(np.mean(disp)),
        "disp_max_dx": float(np.max(disp)),
        "n_matched": int(common.size),
        "volume_drift_final": float(drift[-1]),
        "volume_drift_maxabs": float(np.max(np.abs(drift))),
        "u_max_settled_max": float(np.max(steps["u_max"][swin])),
        "u_max_settled_mean": float(np.mean(steps["u_max"][swin])),
        "speed_surface_max_last": float(speed[fs1 == 1].max()) if np.any(fs1 == 1) else 0.0,
        "speed_interior_max_last": float(speed[fs1 == 0].max()) if np.any(fs1 == 0) else 0.0,
        "t_settle": t_settle,
    }


def plot(runs: dict, path) -> None:
    """Floor pressure / (rho0 g H), largest fluid speed and volume drift against time."""
    plt = figure()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for name, (run_dir, m) in runs.items():
        pr = read_csv(run_dir / "probes.csv")
        st = read_csv(run_dir / "steps.csv")
        col = "p_floor" if "p_floor" in pr else "p_bottom"
        ax[0].plot(pr["time"], pr[col] / m["p_ref"], lw=0.8, label=name)
        ax[1].plot(st["time"], st["u_max"], lw=0.8, label=name)
        ax[2].plot(st["step"], 100 * st["volume_drift"], lw=0.8, label=name)
    ax[0].axhline(1.0, color="k", ls="--", lw=0.8, label="rho0 g H")
    ax[0].set(xlabel="t (s)", ylabel="p_floor / (rho0 g H)", title="floor pressure")
    ax[0].set_ylim(0.8, 1.2)
    ax[1].set(xlabel="t (s)", ylabel="max fluid speed (m/s)", title="spurious speed")
    ax[2].set(xlabel="step", ylabel="volume drift (%)", title="volume drift")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def noise_growth(run_dir) -> dict:
    """The free-surface noise against time: per snapshot the mean and largest fluid speed of the
    free-surface particles and of the interior ones."""
    rows = []
    for snap in snapshots(run_dir):
        d = read_snapshot(snap)
        m = d["kind"] == 0
        speed = np.linalg.norm(d["velocity"][m], axis=1)
        fs = d["free_surface"][m] == 1
        rows.append(
            (
                d["time"],
                float(speed[fs].mean()) if fs.any() else 0.0,
                float(speed[fs].max()) if fs.any() else 0.0,
                float(speed[~fs].mean()) if (~fs).any() else 0.0,
                float(speed[~fs].max()) if (~fs).any() else 0.0,
            )
        )
    a = np.array(rows)
    names = ["time", "surface_mean", "surface_max", "interior_mean", "interior_max"]
    return {n: a[:, i].tolist() for i, n in enumerate(names)}


def plot_noise(runs: dict, path) -> None:
    """Mean speed of the free-surface and the interior particles in every snapshot, and u_max of
    steps.csv averaged over 0.25 s bins, against time."""
    plt = figure()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    for name, (run_dir, m) in runs.items():
        g = m["noise_growth"]
        (ln,) = ax[0].plot(
            g["time"], g["surface_mean"], "o-", ms=3, lw=0.8, label=f"{name} surface"
        )
        ax[0].plot(
            g["time"],
            g["interior_mean"],
            "s--",
            ms=3,
            lw=0.8,
            color=ln.get_color(),
            label=f"{name} interior",
        )
        st = read_csv(run_dir / "steps.csv")
        edges = np.arange(0.0, st["time"][-1] + 0.25, 0.25)
        idx = np.digitize(st["time"], edges)
        mids = [0.5 * (edges[i - 1] + edges[i]) for i in np.unique(idx) if i < len(edges)]
        means = [float(np.mean(st["u_max"][idx == i])) for i in np.unique(idx) if i < len(edges)]
        ax[1].plot(mids, means, "o-", ms=3, lw=0.8, color=ln.get_color(), label=name)
    ax[0].set(xlabel="t (s)", ylabel="mean speed (m/s)", title="snapshots: mean fluid speed")
    ax[1].set(xlabel="t (s)", ylabel="u_max, 0.25 s mean (m/s)", title="largest fluid speed")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(quick: bool = False) -> dict:
    out = RESULTS / "still_water"
    metrics, runs = {}, {}
    for name, (case, depth, dx, t_end, qdx, qt) in CASES_RUN.items():
        if quick:
            dx, t_end = qdx, qt
        run_dir = out / f"{name}_dx{dx}"
        run_case(CASES / case, run_dir, spacing=dx, t_end=t_end)
        m = analyse(run_dir, depth, dx, t_end)
        m["noise_growth"] = noise_growth(run_dir)
        metrics[name] = m
        runs[name] = (run_dir, m)
        print(
            f"{name} dx={dx}: {m['steps']} steps, floor p {m['p_floor_mean']:.1f} Pa vs "
            f"rho0 g H {m['p_ref']:.1f} Pa -> {m['p_floor_error_pct']:+.2f} % (std "
            f"{m['p_floor_std']:.1f} Pa); level error {m['level_error'] * 1000:+.1f} mm; "
            f"displacement mean {m['disp_mean_dx']:.3f} dx, max {m['disp_max_dx']:.2f} dx; "
            f"volume drift final {100 * m['volume_drift_final']:+.3f} % (max |.| "
            f"{100 * m['volume_drift_maxabs']:.3f} %); u_max after settling max "
            f"{m['u_max_settled_max']:.3f} mean {m['u_max_settled_mean']:.3f} m/s; last snapshot "
            f"surface {m['speed_surface_max_last']:.3f}, interior "
            f"{m['speed_interior_max_last']:.3f} m/s",
            flush=True,
        )
    PLOTS.mkdir(parents=True, exist_ok=True)
    plot(runs, PLOTS / "still_water.png")
    plot_noise(runs, PLOTS / "still_water_noise.png")
    save_metrics("still_water", metrics)
    return metrics
