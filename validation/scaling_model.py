"""A model of the step time on N ranks: ``python -m validation.scaling_model``.

Inputs, all measured here (docs/scaling.md says how each was made):

- validation/results/scaling/partition_model.jsonl: the demo town's model with its water at
  t = 5 s (1 x 1) and at t = 15 s tiled 7 x 6 (5.3 M particles) and 16 x 10 (20 M),
  partitioned as a decomposed run starts (`partition_model`, tsph-run examples): per N the
  largest owned particle count P_max and the largest halo H_max of a rank;
- validation/results/scaling/demo_town.jsonl: the demo town to 5 s on one process of 2 threads
  (its summary.json) and on 2 ranks of 1 thread (``tsph_mpi_run``'s communication.json), with
  their commands;
- validation/results/scaling/mpi_bench.jsonl: ``tsph_mpi_bench`` on 2 ranks (latencies, the
  all-to-all's rate);
- validation/results/step/ops_bench.jsonl: one preconditioner application per fluid row
  (100k bench case, 1 thread).

The model of one step on N ranks (seconds), each term the busiest rank's:

- compute  (c_w + o_w) W_max(N) + (c_d + o_d) D_max(N): W the rank's work (the particles
  of its cells that hold water: fluid and the walls beside it, which the partition balances),
  D its other particles (dry walls, which cost only the refresh's passes over every particle: sort,
  permutation, cell grid); c_d those passes' time per particle-step per core (``ops_bench`` on
  the demo's model), c_w the rest of the one-process demo step per unit of work;
  on N ranks both carry the decomposed path's own bookkeeping, o_d per particle (its
  refresh: migration, halo requests) and o_w per unit of work (its distributed PPE), measured
  as the decomposed loop on one rank against the one-process loop on the demo (same 2 threads);
- halo     b_h H_max(N) / R + m_a N l_1: b_h the bytes sent per halo copy per step (the
  2-rank demo's all-to-all bytes over its halo from the partition at 5 s), R the all-to-all's
  large-message rate, m_a all-to-all calls per step, l_1 the latency of a one-value
  all-to-all between 2 ranks, paid per peer (MPI_Alltoallv visits every rank);
- collectives  m_c l_max log2(N): m_c all-gathers and reductions per step, l_max a one-value
  max between 2 ranks per level of a tree;
- coarse   a c_row F / 7 + a (F / 8) 8 B / R: the first coarse level and those below it (about
  F / 7 rows for F fluid rows) replicated on every rank (across.rs, "Cost"), a = 2 x PPE
  iterations preconditioner applications per step (BiCGSTAB), c_row the cost of one
  application per fine row, and the first coarse level's vector gathered at each application.

Efficiency E(N) = (c_w W + c_d D) / (N T(N)), W and D the model's (the one-process time of
the same work over N times the step). The further columns add, one after the other: the coarse
levels distributed (a rank cycles its F / (7 N) rows and a gathered level of at most 10^4
rows) with the halo exchanged with the neighbouring ranks only (8 peers instead of N); dry
walls that cost nothing (D out of the step and of the one-process time it is compared with);
the decomposed path's bookkeeping at the one-process cost (o_w = o_d = 0).
"""

from __future__ import annotations

import json
import math

from validation.common import RESULTS

SCALING = RESULTS / "scaling"


def _jsonl(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def inputs() -> dict:
    """The measured constants of the model (module doc), from the result files."""
    runs = {r["run"]: r for r in _jsonl(SCALING / "demo_town.jsonl")}
    one, two = runs["one"]["summary"], runs["two"]["communication"]
    ops = runs["ops_bench"]["record"]
    parts = _jsonl(SCALING / "partition_model.jsonl")
    demo = next(r for r in parts if r["tiles"] == [1, 1])
    row2 = next(row for row in demo["rows"] if row["ranks"] == 2)
    halo2 = row2["halo_max"]
    every = sum(ops["pass_ms"][k] for k in ("refresh_sort", "refresh_permute", "refresh_grid"))
    c_d = every * 1e-3 * ops["threads"] / ops["particles"]
    step_core = one["wall_clock_seconds"] / one["steps"] * one["threads"]
    work = 2 * row2["work_mean"]
    c_w = (step_core - c_d * (one["n_fluid"] + one["n_wall"])) / work
    # The decomposed path's own bookkeeping (the decomposed loop on one rank against the
    # one-process loop, the same 2 threads): its refresh over every particle, its PPE per row.
    np1 = runs["np1"]["summary"]
    extra = {
        k: (np1["timing"][k] - one["timing"][k]) / one["steps"] * 2 for k in ("neighbours", "ppe")
    }
    kinds = {k["kind"]: k for k in two["kinds"]}
    steps = two["steps"]
    a2a = kinds["all_to_all"]
    busier = max(range(2), key=lambda r: a2a["bytes_sent_per_rank"][r])
    bench = next(r for r in reversed(_jsonl(SCALING / "mpi_bench.jsonl")) if r["ranks"] == 2)
    a2a_bench = {c["values"]: c for c in bench["all_to_all_f64"]}
    prec = [r for r in _jsonl(RESULTS / "step" / "ops_bench.jsonl") if r["threads"] == 1][-1]
    return {
        "c_w": c_w,
        "c_d": c_d,
        "o_w": extra["ppe"] / work,
        "o_d": extra["neighbours"] / (one["n_fluid"] + one["n_wall"]),
        "b_h": a2a["bytes_sent_per_rank"][busier] / steps / halo2,
        "m_a": a2a["calls_per_rank"][busier] / steps,
        "m_c": (
            kinds["all_gather"]["calls_per_rank"][busier]
            + kinds["reduction"]["calls_per_rank"][busier]
        )
        / steps,
        "l_1": a2a_bench[1]["seconds"],
        "l_max": bench["max_seconds"],
        "rate": a2a_bench[max(a2a_bench)]["bytes_per_second"],
        "c_row": prec["pass_ms"]["preconditioner"] * 1e-3 / prec["n_fluid"],
        "applications": 2 * one["ppe_iterations_mean"],
    }


def step_time(k: dict, n: int, row: dict, fluid: int, changes: int = 0) -> dict:
    """The terms of the model (module doc) for the partition ``row`` of one rank count, in
    seconds, with the first ``changes`` of: 1 the coarse levels distributed and the halo
    exchanged with the neighbouring ranks only, 2 dry walls that cost nothing, 3 the decomposed
    path's bookkeeping at the one-process cost."""
    h_max = row["halo_max"]
    peers = min(8, n - 1) if changes >= 1 else n - 1
    coarse_rows = fluid / 7 / n + 1e4 if changes >= 1 else fluid / 7
    gathered = min(1e4, fluid / 8) if changes >= 1 else fluid / 8
    o_w, o_d = (0.0, 0.0) if changes >= 3 else (k["o_w"], k["o_d"])
    dry = 0.0 if changes >= 2 else (k["c_d"] + o_d) * row["dry_max"]
    terms = {
        "compute": (k["c_w"] + o_w) * row["work_max"] + dry,
        "halo": k["b_h"] * h_max / k["rate"] + k["m_a"] * peers * k["l_1"],
        "collectives": k["m_c"] * k["l_max"] * math.log2(max(n, 2)),
        "coarse": k["applications"] * (k["c_row"] * coarse_rows + 8 * gathered / k["rate"]),
    }
    terms["total"] = sum(terms.values())
    return terms


def table(partitions: list[dict] | None = None) -> str:
    """The model's table for the records of partition_model.jsonl (read here if not given)."""
    k = inputs()
    if partitions is None:
        partitions = _jsonl(SCALING / "partition_model.jsonl")
    lines = [
        "| model | ranks | W_max / D_max / H_max | compute / halo / collectives / coarse (ms) | "
        "step (ms) | efficiency | with the coarse levels distributed and a neighbour-only "
        "halo | and dry walls free | and the decomposed path's bookkeeping at the one-process "
        "cost |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for rec in partitions:
        if rec["tiles"] == [1, 1]:
            continue
        name = f"demo town x {rec['tiles'][0] * rec['tiles'][1]} ({rec['particles'] / 1e6:.1f} M)"
        for row in rec["rows"]:
            n = row["ranks"]
            # The one-process time of the same work: with dry walls, and without them.
            serial = n * (k["c_w"] * row["work_mean"] + k["c_d"] * row["dry_mean"])
            free = n * k["c_w"] * row["work_mean"]
            t = [step_time(k, n, row, rec["fluid"], c) for c in range(4)]
            eff = [(serial if c < 2 else free) / (n * t[c]["total"]) for c in range(4)]
            ms = " / ".join(
                f"{1e3 * t[0][x]:.1f}" for x in ("compute", "halo", "collectives", "coarse")
            )
            lines.append(
                f"| {name} | {n} | {row['work_max']:.0f} / {row['dry_max']:.0f} / "
                f"{row['halo_max']:.0f} | {ms} | {1e3 * t[0]['total']:.1f} | "
                + " | ".join(f"{e:.2f}" for e in eff)
                + " |"
            )
    consts = ", ".join(f"{key} = {v:.3g}" for key, v in k.items())
    return "\n".join(lines) + f"\n\nInputs: {consts}.\n"


if __name__ == "__main__":
    print(table())
