"""The bundled demo's town model run to 30 s (validation/demo_long.py) on 2 MPI ranks against
1 rank (issue 17, docs/scaling.md): the long town run's figures from a decomposed run.

Runs. The run case of the one-rank check (``demo_long.run_case_file``: the demo's model
prepared into validation/results/demo_long/full/prepare, named by its absolute path, to
``demo_long.END_TIME``) runs on ``RANKS`` = 2 ranks of one thread each into
validation/results/demo_ranks/full (``common.run_on_ranks``).

Measured as the one-rank check measures (``demo_long.analyse``): status, steps, |volume drift|
max, the largest particle speed against the Bernoulli bound, and the building loads of ``post``
(filtered force and its FEMA P-646 ratio) of every building the run wetted. Beside them, the
one-rank figures of validation/results/demo_long/metrics.json (the table names the build of
each). The multigrid across ranks splits its coarse sums among the ranks, so the two runs
differ by rounding within the first steps (docs/scaling.md): two runs of one flow.

``python -m validation.demo_ranks``; needs Open MPI and tsph_mpi_run (``bash scripts/setup.sh``).
The one-rank figures come from ``python -m validation.demo_long``.
"""

from __future__ import annotations

import json

from validation import demo_long
from validation.common import RESULTS, run_on_ranks, save_metrics, solver_build

RANKS = 2
CHECK = "demo_ranks"


def figures(m: dict) -> dict:
    """The compared figures of one ``demo_long.analyse`` result."""
    return {
        "status": m["status"],
        "t_reached": m["t_reached"],
        "steps": m["steps"],
        "n_removed": m["n_removed"],
        "volume_drift_maxabs": m["volume_drift_maxabs"],
        "u_max": m["u_max"],
        "u_max_time": m["u_max_time"],
        "u_bound": m["u_bound"],
        "loads": {
            r["name"]: {k: r[k] for k in ("max_force_kn", "t_max_force_s", "force_over_fema")}
            for r in m["loads"]
        },
        "wall_clock_s": m["wall_clock_s"],
    }


def main() -> dict:
    one = json.loads((RESULTS / "demo_long" / "metrics.json").read_text())
    if one.get("model") != "full":
        raise SystemExit("demo_long has no full-model run: run python -m validation.demo_long")
    case, prep, dx, end = demo_long.run_case_file(quick=False)
    d = run_on_ranks(case, RESULTS / CHECK / "full", RANKS)
    m = figures(demo_long.analyse(d, prep, dx, end, "full")) | {"solver_build": solver_build()}
    m["one_rank"] = figures(one) | {"solver_build": one.get("solver_build")}
    both = sorted(set(m["loads"]) & set(m["one_rank"]["loads"]))
    print(
        f"demo to {end} s on {RANKS} ranks: {m['status']}, {m['steps']} steps (1 rank "
        f"{m['one_rank']['steps']}), |volume drift| max {100 * m['volume_drift_maxabs']:.2f} % "
        f"(1 rank {100 * m['one_rank']['volume_drift_maxabs']:.2f} %), u_max {m['u_max']:.1f} "
        f"m/s (1 rank {m['one_rank']['u_max']:.1f}; bound {m['u_bound']}); "
        f"{len(m['loads'])} wet buildings (1 rank {len(m['one_rank']['loads'])}, {len(both)} in "
        "both)",
        flush=True,
    )
    metrics = {"ranks": RANKS, "full": m}
    save_metrics(CHECK, metrics)
    return metrics


if __name__ == "__main__":
    main()
