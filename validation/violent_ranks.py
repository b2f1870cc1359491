"""The closed-tank dam breaks of validation/violent_2d.py on 2 MPI ranks against 1 rank (issue
17, docs/scaling.md): the figures of the violent-flow check from a decomposed run.

Runs. For each geometry and resolution of ``RUNS`` the case the one-rank check ran
(validation/results/violent_2d/<G>_H<n>/case.toml, as that run wrote it) runs on ``RANKS`` = 2
ranks of one thread each into validation/results/violent_ranks/<G>_H<n> (cached as
``common.run_on_ranks`` says).

Measured as the one-rank check measures (``violent_2d.analyse``): status, steps, |volume
drift| max, u_max after the first impact over sqrt(g H), the largest energy increase; for B the
acceptance of Buchner's sensor (peaks of 1 ms and 10 ms means and impulse of the first and
second impact). The highest fluid particle is not compared (a decomposed run writes its
snapshots as .pvtu pieces). Beside them, the one-rank figures of
validation/results/violent_2d/metrics.json. As for SPHERIC (validation/spheric_ranks.py), the
multigrid across ranks splits its coarse sums among the ranks, so the two runs differ from the
first step by rounding that the flow amplifies: two runs of one flow.

``python -m validation.violent_ranks``; needs Open MPI and tsph_mpi_run (``bash
scripts/setup.sh``) and the one-rank runs (``python -m validation.violent_2d``).
"""

from __future__ import annotations

import json

from validation.common import RESULTS, kept_runs, run_on_ranks, save_metrics, solver_build
from validation.violent_2d import GEOMETRIES, U_BOUND, analyse, load_buchner

RANKS = 2
CHECK = "violent_ranks"
#: (geometry, H / dx) of the runs: every run of the one-rank check (those at H / dx = 150 take
#: 20-40 minutes each here).
RUNS = [("A", 40), ("B", 40), ("A", 80), ("B", 80), ("A", 150), ("B", 150)]


def figures(m: dict) -> dict:
    """The compared figures of one ``violent_2d.analyse`` result."""
    return {
        "status": m["status"],
        "tau_reached": m["tau_reached"],
        "steps": m["steps"],
        "volume_drift_maxabs": m["volume_drift_maxabs"],
        "u_max_after_impact_over_U": m["u_max_after_impact_over_U"],
        "energy_increase_max": m["energy_increase_max"],
        "acceptance": m.get("acceptance", {}),
        "wall_clock_s": m["wall_clock_s"],
    }


def main() -> dict:
    exp = load_buchner()
    one = json.loads((RESULTS / "violent_2d" / "metrics.json").read_text())
    metrics = kept_runs(CHECK, "A") | kept_runs(CHECK, "B")
    metrics.update({"ranks": RANKS, "one_rank_build": one.get("solver_build")})
    for g, n in RUNS:
        name = f"{g}_H{n}"
        geom = GEOMETRIES[g]
        if name not in one.get("runs", {}):
            raise SystemExit(f"violent_2d has no {name} entry: run python -m validation.violent_2d")
        source = RESULTS / "violent_2d" / name / "case.toml"
        d = run_on_ranks(source, RESULTS / CHECK / name, RANKS)
        m = figures(analyse(d, geom, n, exp if g == "B" else None))
        m["solver_build"] = solver_build()
        m["one_rank"] = figures(one["runs"][name])
        m["one_rank"]["solver_build"] = one["runs"][name].get("solver_build")
        print(
            f"violent 2D {name} on {RANKS} ranks: {m['status']}, {m['steps']} steps (1 rank "
            f"{m['one_rank']['steps']}), |volume drift| max {100 * m['volume_drift_maxabs']:.2f} % "
            f"(1 rank {100 * m['one_rank']['volume_drift_maxabs']:.2f} %), u_max after the "
            f"impact {m['u_max_after_impact_over_U']:.2f} U (1 rank "
            f"{m['one_rank']['u_max_after_impact_over_U']:.2f}; bound {U_BOUND})",
            flush=True,
        )
        metrics[name] = m
    save_metrics(CHECK, metrics)
    return metrics


if __name__ == "__main__":
    main()
