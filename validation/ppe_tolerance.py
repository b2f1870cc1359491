"""The PPE tolerance (numerics.ppe_tolerance, BiCGSTAB's |b - A x| <= tol |b|): what a looser or
tighter solve changes in still water and in SPHERIC test 2, and what it saves in iterations.

``python -m validation.ppe_tolerance`` runs, for each tolerance of TOLERANCES (temporary case
copies in validation/results/ppe_tolerance/):

- still water 2D (cases/still_water_2d.toml, dx = 0.02 m, 5 s) and 3D (still_water_3d.toml,
  dx = 0.02 m, 2 s) with the metrics of validation/still_water.py (floor-pressure error and noise,
  mean particle displacement, volume drift);
- SPHERIC test 2 at dx = 0.055 m to 2 s: RMS of H2 and H4 and the P1 impact impulse and peak of
  10 ms means against the experiment (validation/spheric_test2.py's ``compare``);

and the mean BiCGSTAB iterations per step of each run (steps.csv); then the 2D tank alone at
SPREAD_TOLERANCES, tolerances near 1e-6 and above it, which show how far the 2D metrics scatter
between runs that differ only a little (the chaos of a long noisy run). Metrics go to
validation/results/ppe_tolerance/metrics.json (docs/validation/ppe-tolerance.md). The question it
answers: is the solver error of a tolerance small against the discretisation error, i.e. do the
metrics move less between tolerances than between the two spacings of the main checks, and do
they move systematically or only as much as a rounding-level perturbation moves a chaotic run.
"""

from __future__ import annotations

import numpy as np

from validation.common import CASES, RESULTS, read_csv, run_case, save_metrics
from validation.spheric_test2 import compare_probe, load_experiment
from validation.still_water import CASES_RUN, analyse

TOLERANCES = [1e-7, 1e-6, 3e-6, 1e-5, 3e-5]
SPREAD_TOLERANCES = [5e-7, 8e-7, 1.2e-6, 2e-6, 6e-6, 1.5e-5]
SPHERIC_DX = 0.055
SPHERIC_END = 2.0


def iterations(run_dir) -> float:
    """Mean BiCGSTAB iterations per step of a run."""
    return float(np.mean(read_csv(run_dir / "steps.csv")["ppe_iterations"]))


def still_water(tol: float, names: tuple[str, ...] = tuple(CASES_RUN)) -> dict:
    out = {}
    for name in names:
        case, depth, dx, t_end, _, _ = CASES_RUN[name]
        run_dir = RESULTS / "ppe_tolerance" / f"{name}_tol{tol:g}"
        edits = {"numerics": {"ppe_tolerance": tol}}
        run_case(CASES / case, run_dir, spacing=dx, t_end=t_end, edits=edits)
        m = analyse(run_dir, depth, dx, t_end)
        m["ppe_iterations_mean"] = iterations(run_dir)
        out[name] = m
        print(
            f"tol {tol:g} {name}: PPE {m['ppe_iterations_mean']:.2f} it; floor p "
            f"{m['p_floor_error_pct']:+.2f} % (std {m['p_floor_std']:.1f} Pa); displacement mean "
            f"{m['disp_mean_dx']:.3f} dx, max {m['disp_max_dx']:.2f} dx; volume drift final "
            f"{100 * m['volume_drift_final']:+.3f} %",
            flush=True,
        )
    return out


def spheric(tol: float, exp: dict) -> dict:
    run_dir = RESULTS / "ppe_tolerance" / f"spheric_test2_dx{SPHERIC_DX}_tol{tol:g}"
    edits = {"numerics": {"ppe_tolerance": tol}}
    run_case(
        CASES / "spheric_test2.toml", run_dir, spacing=SPHERIC_DX, t_end=SPHERIC_END, edits=edits
    )
    pr = read_csv(run_dir / "probes.csv")
    m = {"ppe_iterations_mean": iterations(run_dir), "probes": {}}
    for name in ("H2", "H4", "P1"):
        m["probes"][name] = compare_probe(pr, exp, name, SPHERIC_END)
    h2, h4, p1 = (m["probes"][k] for k in ("H2", "H4", "P1"))
    print(
        f"tol {tol:g} SPHERIC 2 dx={SPHERIC_DX}: PPE {m['ppe_iterations_mean']:.2f} it; H2 RMS "
        f"{h2['rms']:.4f} m, H4 RMS {h4['rms']:.4f} m; P1 impact impulse {p1['impulse_sim']:.0f} "
        f"Pa s (exp {p1['impulse_exp']:.0f}), peak of 10 ms means {p1['peak10_sim']:.0f} Pa",
        flush=True,
    )
    return m


def main() -> dict:
    exp = load_experiment()
    metrics = {}
    for tol in TOLERANCES:
        metrics[f"{tol:g}"] = {"still_water": still_water(tol), "spheric_test2": spheric(tol, exp)}
    only_2d = ("still_water_2d",)
    metrics["spread_2d"] = {f"{t:g}": still_water(t, only_2d) for t in SPREAD_TOLERANCES}
    save_metrics("ppe_tolerance", metrics)
    return metrics


if __name__ == "__main__":
    main()
