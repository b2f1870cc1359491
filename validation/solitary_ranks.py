"""The solitary-wave run-up of validation/solitary_runup.py on 2 MPI ranks against 1 rank (issue
17, docs/scaling.md): the run-up R/d of a wave tank from a decomposed run.

Runs. For each height of ``HEIGHTS`` at ``PER_HEIGHT`` particles per wave height, the one-rank
run of the check (``solitary_runup.run_one``, cached in validation/results/solitary_runup/) and
the same case (its run folder's case.toml, as that run wrote it) on ``RANKS`` = 2 ranks of one
thread each into validation/results/solitary_ranks/H<h>_n<n> (``common.run_on_ranks``).

Measured: status, steps, the run-up R/d (summary.json ``max_runup``: each rank's highest wet
bed point over its owned particles, the highest of the ranks) and where, |volume drift| max,
u_max, against the one-rank figures. The multigrid across ranks splits its coarse sums among
the ranks, so the two runs differ by rounding from the first step (docs/scaling.md). So that
a difference of the run-up can be told from an error of its reduction, the smallest case
(``JACOBI_HEIGHT``) also runs with the Jacobi preconditioner on 1 and on 2 MPI ranks, whose
iterates are the one-rank iterates bit for bit: the two steps.csv must be the same bytes and
the two run-ups the same number (``jacobi``).

``python -m validation.solitary_ranks``; needs Open MPI and tsph_mpi_run (``bash
scripts/setup.sh``).
"""

from __future__ import annotations

from validation import solitary_runup
from validation.common import RESULTS, run_on_ranks, save_metrics, solver_build
from validation.common import jacobi_pair as jacobi_pair_runs

RANKS = 2
CHECK = "solitary_ranks"
#: The height of the Jacobi pair.
JACOBI_HEIGHT = 0.6
#: The heights (H / d) and resolution of the runs: the ones of the check that take a minute here.
HEIGHTS = (0.3, 0.45, 0.6)
PER_HEIGHT = 4


def figures(run_dir, h: float) -> dict:
    """The compared figures of the run of height ``h`` in ``run_dir`` (solitary_runup.analyse)."""
    m = solitary_runup.analyse(run_dir, h, PER_HEIGHT)
    keys = ("status", "steps", "R_over_d", "max_runup_at", "volume_drift_maxabs", "u_max")
    return {k: m[k] for k in keys} | {"wall_clock_s": m["wall_clock_s"]}


def jacobi_pair(h: float) -> dict:
    """The case of height ``h`` with the Jacobi preconditioner on 1 and on ``RANKS`` MPI ranks:
    whether their steps.csv are the same bytes, and both run-ups."""
    runs, identical = jacobi_pair_runs(
        solitary_runup.run_dir(h, PER_HEIGHT) / "case.toml",
        RESULTS / CHECK / f"H{h}_n{PER_HEIGHT}_jacobi",
        RANKS,
    )
    out = {"H_over_d": h, "steps_csv_identical": identical}
    for n, d in runs.items():
        out[f"R_over_d_np{n}"] = figures(d, h)["R_over_d"]
    print(
        f"solitary run-up H/d={h}, Jacobi: 1 rank R/d {out['R_over_d_np1']!r}, {RANKS} ranks "
        f"{out[f'R_over_d_np{RANKS}']!r}; steps.csv identical: {out['steps_csv_identical']}",
        flush=True,
    )
    return out


def main() -> dict:
    metrics: dict = {"ranks": RANKS, "per_height": PER_HEIGHT}
    for h in HEIGHTS:
        solitary_runup.run_one(h, PER_HEIGHT)
        one = solitary_runup.run_dir(h, PER_HEIGHT)
        name = one.name
        d = run_on_ranks(one / "case.toml", RESULTS / CHECK / name, RANKS)
        m = figures(d, h) | {"H_over_d": h, "one_rank": figures(one, h)}
        m["solver_build"] = solver_build()
        print(
            f"solitary run-up H/d={h} on {RANKS} ranks: {m['status']}, R/d {m['R_over_d']:.4f} "
            f"(1 rank {m['one_rank']['R_over_d']:.4f}), {m['steps']} steps (1 rank "
            f"{m['one_rank']['steps']}), |volume drift| max {100 * m['volume_drift_maxabs']:.2f} %"
            f" (1 rank {100 * m['one_rank']['volume_drift_maxabs']:.2f} %)",
            flush=True,
        )
        metrics[name] = m
    metrics["jacobi"] = jacobi_pair(JACOBI_HEIGHT)
    save_metrics(CHECK, metrics)
    return metrics


if __name__ == "__main__":
    main()
