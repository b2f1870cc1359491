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

- compute  c_p P_max(N): c_p the one-process seconds per particle-step per core of the demo
  (all particles count: the town is mostly wall, whose refresh dominates);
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

Efficiency E(N) = c_p P / (N T(N)), P the model's particles. The second efficiency column is
the same model with the two changes docs/scaling.md names: the coarse levels distributed (a
rank cycles its F / (7 N) rows and a gathered level of at most 10^4 rows) and the halo
exchanged with the neighbouring ranks only (8 peers instead of N); the third adds particles
balanced over the ranks (P_max = the mean: the partition's weights count the wet work only, while
every particle, dry walls included, costs c_p in the refresh).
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
    parts = _jsonl(SCALING / "partition_model.jsonl")
    demo = next(r for r in parts if r["tiles"] == [1, 1])
    halo2 = next(row for row in demo["rows"] if row["ranks"] == 2)["halo_max"]
    kinds = {k["kind"]: k for k in two["kinds"]}
    steps = two["steps"]
    a2a = kinds["all_to_all"]
    busier = max(range(2), key=lambda r: a2a["bytes_sent_per_rank"][r])
    bench = next(r for r in reversed(_jsonl(SCALING / "mpi_bench.jsonl")) if r["ranks"] == 2)
    a2a_bench = {c["values"]: c for c in bench["all_to_all_f64"]}
    ops = [r for r in _jsonl(RESULTS / "step" / "ops_bench.jsonl") if r["threads"] == 1][-1]
    return {
        "c_p": one["wall_clock_seconds"]
        / one["steps"]
        * one["threads"]
        / (one["n_fluid"] + one["n_wall"]),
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
        "c_row": ops["pass_ms"]["preconditioner"] * 1e-3 / ops["n_fluid"],
        "applications": 2 * one["ppe_iterations_mean"],
    }


def step_time(k: dict, n: int, p_max: float, h_max: float, fluid: int, improved: bool) -> dict:
    """The terms of the model (module doc) for one rank count, in seconds."""
    peers = min(8, n - 1) if improved else n - 1
    coarse_rows = fluid / 7 / n + 1e4 if improved else fluid / 7
    gathered = min(1e4, fluid / 8) if improved else fluid / 8
    terms = {
        "compute": k["c_p"] * p_max,
        "halo": k["b_h"] * h_max / k["rate"] + k["m_a"] * peers * k["l_1"],
        "collectives": k["m_c"] * k["l_max"] * math.log2(max(n, 2)),
        "coarse": k["applications"] * (k["c_row"] * coarse_rows + 8 * gathered / k["rate"]),
    }
    terms["total"] = sum(terms.values())
    return terms


def table() -> str:
    k = inputs()
    lines = [
        "| model | ranks | P_max / H_max | compute / halo / collectives / coarse (ms) | "
        "step (ms) | efficiency | with distributed coarse levels and neighbour-only halo | "
        "and the particles balanced too |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for rec in _jsonl(SCALING / "partition_model.jsonl"):
        if rec["tiles"] == [1, 1]:
            continue
        name = f"demo town x {rec['tiles'][0] * rec['tiles'][1]} ({rec['particles'] / 1e6:.1f} M)"
        serial = k["c_p"] * rec["particles"]
        for row in rec["rows"]:
            n = row["ranks"]
            t = step_time(k, n, row["particles_max"], row["halo_max"], rec["fluid"], False)
            u = step_time(k, n, row["particles_max"], row["halo_max"], rec["fluid"], True)
            b = step_time(k, n, row["particles_mean"], row["halo_max"], rec["fluid"], True)
            ms = " / ".join(
                f"{1e3 * t[x]:.1f}" for x in ("compute", "halo", "collectives", "coarse")
            )
            lines.append(
                f"| {name} | {n} | {row['particles_max']:.0f} / {row['halo_max']:.0f} | {ms} | "
                f"{1e3 * t['total']:.1f} | {serial / (n * t['total']):.2f} | "
                f"{serial / (n * u['total']):.2f} | {serial / (n * b['total']):.2f} |"
            )
    consts = ", ".join(f"{key} = {v:.3g}" for key, v in k.items())
    return "\n".join(lines) + f"\n\nInputs: {consts}.\n"


if __name__ == "__main__":
    print(table())
