"""2D dam break: surge-front position against Martin & Moyce (1952) and Koshizuka & Oka (1996).

Case: cases/dam_break_2d.toml (column L = 0.146 m wide, 2L high, n^2 = 2) with the tank lengthened
from 4L to 6L (``tank.max[0] = 0.876``) so that the front runs freely over the whole range of the
experiments (up to Z/L ~ 4.9), and snapshots every 0.01 s.

Axes: T = t sqrt(2 g / L), Z/L = x_front / L. Simulated front: ``x_front = max_i x_i + dx / 2``
over the fluid particles of a snapshot (the particle's own half-spacing, so that the front is at
Z/L = 1 at t = 0).

Reference data (../shared/data/dambreak, headers checked):

- ``mm_data_1_pysph.txt``, ``mm_data_2_pysph.txt``: Martin & Moyce, n^2 = 2, a = 1.125 and 2.25 in,
  columns T, Z/a.
- ``ko_data_pysph.txt``: Koshizuka & Oka, columns T, Z/L.
- ``koshizuka_oka_1996_front_DualSPHysics.txt``: Koshizuka & Oka, t (s), x (m) for a column scaled
  to L = 1 m, converted with T = t sqrt(2 g / 1 m), Z/L = x / 1 m.
- ``martin_moyce_1952_front_lethe.txt``: columns T, Z/L (the Lethe header calls its case the square
  column, so this series may be n^2 = 1: shown, but not in the pass/fail reading).

Error of one series: e_k = Z_sim(T_k) - Z_exp(T_k) at the experiment's points T_k that lie inside
the simulated range (Z_sim linearly interpolated in T); reported RMS = sqrt(mean e_k^2), max |e_k|,
mean e_k (positive = the simulated front runs ahead), and the relative error at the point nearest
T = 2.
"""

from __future__ import annotations

import math

import numpy as np

from validation.common import (
    CASES,
    PLOTS,
    RESULTS,
    G,
    figure,
    read_snapshot,
    run_case,
    save_metrics,
    shared_data,
    snapshots,
)

L = 0.146
TANK_X = 6 * L
SPACINGS = {"L/40": L / 40, "L/20": L / 20}
T_END = 0.35


def load_reference() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Experiment name -> (T, Z/L)."""
    d = shared_data() / "dambreak"
    out = {}
    for name, fname in [
        ("Martin & Moyce a=1.125in", "mm_data_1_pysph.txt"),
        ("Martin & Moyce a=2.25in", "mm_data_2_pysph.txt"),
        ("Koshizuka & Oka (PySPH)", "ko_data_pysph.txt"),
        ("Martin & Moyce (Lethe)", "martin_moyce_1952_front_lethe.txt"),
    ]:
        a = np.loadtxt(d / fname, comments="#")
        out[name] = (a[:, 0], a[:, 1])
    a = np.loadtxt(d / "koshizuka_oka_1996_front_DualSPHysics.txt", skiprows=2, encoding="latin-1")
    out["Koshizuka & Oka (DualSPHysics)"] = (a[:, 0] * math.sqrt(2 * G / 1.0), a[:, 1])
    return out


def front(run_dir, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Simulated (T, Z/L) from the snapshots."""
    ts, zs = [], []
    for p in snapshots(run_dir):
        s = read_snapshot(p)
        x = s["points"][s["kind"] == 0, 0]
        ts.append(s["time"])
        zs.append((x.max() + dx / 2) / L)
    return np.array(ts) * math.sqrt(2 * G / L), np.array(zs)


def errors(t_sim, z_sim, t_exp, z_exp) -> dict:
    """RMS, max |.|, mean of Z_sim - Z_exp at the experiment points inside the simulated range."""
    m = (t_exp >= t_sim[0]) & (t_exp <= t_sim[-1])
    e = np.interp(t_exp[m], t_sim, z_sim) - z_exp[m]
    k = int(np.argmin(np.abs(t_exp - 2.0)))
    rel2 = (np.interp(t_exp[k], t_sim, z_sim) - z_exp[k]) / z_exp[k]
    return {
        "n": int(m.sum()),
        "rms": float(np.sqrt(np.mean(e**2))),
        "max_abs": float(np.max(np.abs(e))),
        "mean": float(np.mean(e)),
        "T_near_2": float(t_exp[k]),
        "rel_err_near_T2_pct": float(100 * rel2),
    }


def run_spacing(dx: float, t_end: float = T_END):
    """Run the lengthened case at spacing dx; returns (run folder, T, Z/L)."""
    run_dir = RESULTS / "dam_break_2d" / f"dx{dx:.5f}"
    run_case(
        CASES / "dam_break_2d.toml",
        run_dir,
        spacing=dx,
        t_end=t_end,
        edits={"": {"output_interval": 0.01}, "tank": {"max": [TANK_X, 0.438]}},
    )
    t, z = front(run_dir, dx)
    return run_dir, t, z


def main(quick: bool = False) -> dict:
    ref = load_reference()
    spacings = {"L/20": SPACINGS["L/20"]} if quick else SPACINGS
    metrics, curves = {}, {}
    for label, dx in spacings.items():
        _, t, z = run_spacing(dx)
        curves[label] = (t, z)
        metrics[label] = {"dx": dx, "series": {}}
        for name, (te, ze) in ref.items():
            e = errors(t, z, te, ze)
            metrics[label]["series"][name] = e
            print(
                f"dam break 2D {label} (dx={dx:.5f}) vs {name}: n={e['n']}, RMS {e['rms']:.3f}, "
                f"max {e['max_abs']:.3f}, mean {e['mean']:+.3f} (Z/L); at T={e['T_near_2']:.2f} "
                f"{e['rel_err_near_T2_pct']:+.1f} %",
                flush=True,
            )
    plt = figure()
    fig, ax = plt.subplots(figsize=(7, 5))
    marks = "osd^v"
    for (name, (te, ze)), mk in zip(ref.items(), marks, strict=False):
        ax.plot(te, ze, mk, mfc="none", label=name)
    for label, (t, z) in curves.items():
        ax.plot(t, z, "-", lw=1.5, label=f"tsunamisph {label}")
    ax.set(xlabel="T = t sqrt(2g/L)", ylabel="Z/L (surge front)", title="2D dam break, n^2 = 2")
    ax.set_xlim(0, 4.2)
    ax.set_ylim(0.9, 6)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    PLOTS.mkdir(parents=True, exist_ok=True)
    fig.savefig(PLOTS / "dam_break_2d.png", dpi=110)
    plt.close(fig)
    save_metrics("dam_break_2d", metrics)
    return metrics
