"""Markdown tables of docs/performance/step.md and ppe.md from the Rust bench examples.

``ops_bench CASE --json FILE`` and ``step_bench CASE STEPS WARMUP --json FILE``
(crates/tsph-run/examples/) append one JSON line per run (examples/record/mod.rs) to
validation/results/step/ops_bench.jsonl and step_bench.jsonl; a table shows the latest record
of each case size and thread count. The sections that use these renderers are listed in
validation/report.py (``SECTIONS``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from validation.perf_tables import _build, latest


def latest_runs(records: list[dict]) -> list[dict]:
    """The latest record of each (case file, particles, threads, steps), largest case first."""
    key = lambda r: (r["case_file"], r["particles"], r["threads"], r.get("steps"))  # noqa: E731
    return sorted(latest(records, key), key=lambda r: (-r["particles"], -r["threads"]))


def _threads(r: dict) -> str:
    return f"{r['threads']} thread{'s' if r['threads'] != 1 else ''}"


def _head(first: str, records: list[dict]) -> list[str]:
    cells = [f"{r['particles']:,} particles, {_threads(r)}" for r in records]
    return [f"| {first} | {' | '.join(cells)} |", "|---" * (len(records) + 1) + "|"]


def _row(rows: list[str], records: list[dict], label: str, cell: Callable[[dict], str]) -> None:
    rows.append(f"| {label} | " + " | ".join(cell(r) for r in records) + " |")


def _runs(records: list[dict], command: str) -> list[str]:
    """One line per record: the command, the pair counts, the load average and the build."""
    out = []
    for r in records:
        la = r["load_average"]
        out.append(
            f"- `{command} {r['case_file']}{r.get('_args', '')}`, {_threads(r)}: "
            f"{r['particles']:,} particles ({r['n_fluid']:,} fluid), "
            f"{r['fluid_pairs_per_particle']:.1f} fluid-list pairs and "
            f"{r['marker_pairs_per_particle']:.1f} marker pairs per particle; load average "
            f"{la[0]:.1f} before, {la[1]:.1f} after; solver build {_build(r)} "
            f"({r['solver_build']['file']})"
        )
    return out


#: ops_bench ``pass_ms`` keys -> the rows of the step table.
PASSES = [
    ("refresh", "the refresh as the step runs it (`Solver::refresh`, from a moved state)"),
    ("neighbour_lists", "fluid neighbour lists"),
    ("markers", "wall markers"),
    ("laplacian_coefficients", "L_ij of all pairs"),
    ("viscous", "viscous term from L_ij"),
    ("divergence", "divergence (kernel gradients recovered from L_ij)"),
    ("gradient_b", "gradient B (kept for the corrector's near-singular rows)"),
    ("corrected_gradient", "corrected pressure gradient (the corrector)"),
    ("surface_zone", "particle shifting: the free-surface zone"),
    ("shifts", "particle shifting: the shifts (W per pair, kernel gradients from L_ij)"),
    ("position_correction", "position correction of compressed water (gradients from L_ij)"),
    ("ppe_product", "PPE: one fine product"),
    ("preconditioner", "PPE: one preconditioner application"),
]


def _ms(v: float | None) -> str:
    """A pass time (ms); "-" for a pass the record's build did not time."""
    return "-" if v is None else f"{v:.1f}"


def ops_bench(records: list[dict]) -> str:
    rows = _head("pass (ms, best of 10)", records)
    for key, label in PASSES:
        _row(rows, records, label, lambda r, key=key: _ms(r["pass_ms"].get(key)))
    return "\n".join([*rows, "", *_runs(records, "ops_bench")])


def ppe_ops(records: list[dict]) -> str:
    rows = _head("PPE piece (ms, best of 10; builds best of 3)", records)
    row = partial(_row, rows, records)

    def ms(label: str, key: str) -> None:
        row(label, lambda r: f"{r['pass_ms'][key]:.1f}")

    row("fluid matrix values (f32 value, u32 index each)", lambda r: f"{r['ppe_fluid_values']:,}")
    ms("one fine-level product", "ppe_product")
    ms("the values and indices streamed once (the read bound)", "stream")
    ms("one preconditioner application", "preconditioner")
    row(
        "one BiCGSTAB iteration (2 products, 2 preconditioner applications: the sum)",
        lambda r: f"{2 * (r['pass_ms']['ppe_product'] + r['pass_ms']['preconditioner']):.0f}",
    )
    ms("hierarchy build", "hierarchy_build")
    ms("fine map of a kept hierarchy", "fine_map")
    return "\n".join([*rows, "", *_runs(records, "ops_bench")])


def _with_args(records: list[dict]) -> list[dict]:
    return [dict(r, _args=f" {r['steps']} {r['warmup']}") for r in records]


#: step_bench ``detail_seconds_per_step`` keys (``StepDetail``) -> rows, in the step's order.
DETAIL = [
    ("refresh", "refresh"),
    ("markers", "wall markers"),
    ("laplacian_coefficients", "L_ij"),
    ("predictor", "predictor"),
    ("mirror_divergence", "wall mirror and divergence"),
    ("assembly", "PPE assembly"),
    ("ppe", "PPE solve"),
    ("corrector", "corrector"),
    ("wall_limit", "wall safeguards"),
    ("move_eject", "shifting, move and put-back"),
]


def step_bench(records: list[dict]) -> str:
    records = _with_args(records)
    rows = _head("`step_bench`", records)
    row = partial(_row, rows, records)

    row("timed steps (after warm-up)", lambda r: f"{r['steps']} (after {r['warmup']})")
    row("s / step", lambda r: f"{r['seconds_per_step']:.3f}")
    row("particle-steps / s", lambda r: f"{r['particle_steps_per_second'] / 1e6:.3f} M")
    row("PPE iterations", lambda r: f"{r['ppe_iterations_mean']:.1f}")
    for k in ("neighbours", "operators", "assembly", "ppe"):
        row(f"phase {k} (s / step)", lambda r, k=k: f"{r['phase_seconds_per_step'][k]:.3f}")
    for k, label in DETAIL:
        row(f"{label} (s / step)", lambda r, k=k: f"{r['detail_seconds_per_step'][k]:.3f}")
    row("peak RSS / particle", lambda r: f"{r['bytes_per_particle']:.0f} B")
    row(
        "wall particles at the end: all / marker with fluid neighbours / wet marker",
        lambda r: (
            f"{r['walls_end']:,} / {r['walls_marker_with_fluid_end']:,} / {r['walls_wet_end']:,}"
            if "walls_end" in r
            else "-"
        ),
    )
    row("state digest", lambda r: f"`{r['state_digest']}`")
    return "\n".join([*rows, "", *_runs(records, "step_bench")])


def ppe_rebuilds(records: list[dict]) -> str:
    rows = [
        "| `step_bench` | particles | steps (simulated s) | hierarchy builds | PPE iterations |",
        "|---|---|---|---|---|",
    ]
    for r in _with_args(records):
        rows.append(
            f"| `{r['case_file']}{r['_args']}` | {r['particles']:,} | {r['steps']} "
            f"({r['simulated_seconds']:.2f} s) | {r['hierarchy_builds']} "
            f"({100 * r['hierarchy_builds'] / r['steps']:.0f} %) | {r['ppe_iterations_mean']:.1f} |"
        )
    return "\n".join(rows)
