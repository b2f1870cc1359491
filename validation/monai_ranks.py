"""Monai valley (validation/monai_valley.py, NTHMP BP07) on 2 MPI ranks against 1 rank (issue
17, docs/scaling.md): the gauges and the run-up of a prepared 3D model with an absorbing inlet
from a decomposed run.

Runs. At ``DX`` the case the one-rank check ran (validation/results/monai_valley/dx<dx>/
case.toml, as that run wrote it; its model is the prepare folder of that run, named by its
absolute path) runs on ``RANKS`` = 2 ranks of one thread each into
validation/results/monai_ranks/dx<dx> (``common.run_on_ranks``).

Measured as the one-rank check measures (``monai_valley.analyse``): status, steps, the mass
balance (injected, withdrawn, lost), u_max, the main peak of each gauge, the run-up over the
land and in the valley (from the hazard maps rank 0 writes), against the one-rank figures.
The multigrid across ranks splits its coarse sums among the ranks, so the two runs differ by
rounding from the first step (docs/scaling.md): two runs of one flow. So that the share of
that rounding in a difference can be told, the same case also runs with the Jacobi
preconditioner on 1 and on 2 MPI ranks (``common.jacobi_pair``), whose iterates do not depend
on the partition; whether their steps.csv are the same bytes, and the figures of both
(``jacobi``). Here they are not the same bytes: the absorbing inlet's face level is summed
over the ranks (docs/scaling.md).

``python -m validation.monai_ranks``; needs Open MPI and tsph_mpi_run (``bash
scripts/setup.sh``) and the one-rank run (``python -m validation.monai_valley``).
"""

from __future__ import annotations

from validation import monai_valley
from validation.common import RESULTS, jacobi_pair, run_on_ranks, save_metrics, solver_build

RANKS = 2
CHECK = "monai_ranks"
#: The spacing (m) and end time (s) of the compared run: the check's coarsest.
DX, T_END = 0.05, 25.0


def figures(m: dict) -> dict:
    """The compared figures of one ``monai_valley.analyse`` result."""
    return {
        "status": m["status"],
        "steps": m["steps"],
        "injected": m["injected"],
        "withdrawn": m["withdrawn"],
        "removed_lost": m["removed_lost"],
        "u_max": m["u_max"],
        "peaks": {g: v["peak"] for g, v in m["gauges"].items()},
        "peak_t": {g: v["peak_t"] for g, v in m["gauges"].items()},
        "runup": m["runup"],
        "runup_valley": m["runup_valley"],
        "wall_clock_s": m["wall_clock_s"],
    }


def main() -> dict:
    one = monai_valley.run_dir(DX, T_END)
    if not (one / "summary.json").is_file():
        raise SystemExit(f"{one}: run python -m validation.monai_valley first")
    d = run_on_ranks(one / "case.toml", RESULTS / CHECK / f"dx{DX}", RANKS)
    m = figures(monai_valley.analyse(d, DX, T_END)) | {"dx": DX, "solver_build": solver_build()}
    m["one_rank"] = figures(monai_valley.analyse(one, DX, T_END))
    print(
        f"Monai dx={DX} on {RANKS} ranks: {m['status']}, {m['steps']} steps (1 rank "
        f"{m['one_rank']['steps']}); peaks "
        + ", ".join(
            f"{g} {1000 * v:+.1f} mm (1 rank {1000 * m['one_rank']['peaks'][g]:+.1f})"
            for g, v in m["peaks"].items()
        )
        + f"; valley run-up {1000 * m['runup_valley']['z']:.1f} mm (1 rank "
        f"{1000 * m['one_rank']['runup_valley']['z']:.1f})",
        flush=True,
    )
    runs, identical = jacobi_pair(one / "case.toml", RESULTS / CHECK / f"dx{DX}_jacobi", RANKS)
    jac = {n: figures(monai_valley.analyse(d, DX, T_END)) for n, d in runs.items()}
    m_jacobi = {"steps_csv_identical": identical, **{f"np{n}": f for n, f in jac.items()}}
    print(
        f"Monai dx={DX}, Jacobi: steps.csv identical on 1 and {RANKS} ranks: {identical}; valley "
        f"run-up {1000 * jac[1]['runup_valley']['z']:.1f} / "
        f"{1000 * jac[RANKS]['runup_valley']['z']:.1f} mm, land "
        f"{1000 * jac[1]['runup']['z']:.1f} / {1000 * jac[RANKS]['runup']['z']:.1f} mm",
        flush=True,
    )
    metrics = {"ranks": RANKS, f"dx{DX}": m, "jacobi": m_jacobi}
    save_metrics(CHECK, metrics)
    return metrics


if __name__ == "__main__":
    main()
