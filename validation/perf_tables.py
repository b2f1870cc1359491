"""Markdown tables of docs/performance/*.md: the bench records and the times to solution of
SPHERIC test 2 and of the wave-tank benchmarks.

The bench records are the JSON lines of ``tsunamisph bench --json FILE`` (one record per case,
python/tsunamisph/bench.py ``make_record``), kept in validation/results/bench/*.jsonl; the time to
solution comes from the SPHERIC check's validation/results/spheric_test2/metrics.json; the
column case's time to solution from the ``--case column`` records; the wave tanks' from the
metrics of validation/solitary_runup.py and validation/monai_valley.py. The
sections that use these renderers are listed in validation/report.py (``SECTIONS``).
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from typing import Any

#: Published throughput of other SPH codes (the figures quoted by the project's performance
#: target): code, method, particles, M particle-steps/s, time step (s), particle x simulated s
#: per wall s. The reference machines are not known.
REFERENCE_CODES = [
    ("DualSPHysics (CPU)", "WCSPH", "459 k", "0.39", "~6e-5", "23"),
    ("SPlisHSPlasH", "DFSPH", "118 k", "0.55", "~1.9e-3", "1,045"),
    ("SPlisHSPlasH", "IISPH", "", "0.26", "", ""),
]


def bench_command(r: dict) -> str:
    """The ``tsunamisph bench`` options that made record ``r``."""
    size = r.get("size") or f"{r['particles']}"
    steps = r["steps"] if "steps" in r else r["steps_timed"]
    cmd = f"--sizes {size} --steps {steps}"
    if "warmup" in r and r["warmup"] != 3:
        cmd += f" --warmup {r['warmup']}"
    if r.get("threads", 2) != 2:
        cmd += f" --threads {r['threads']}"
    return cmd


def _build(r: dict) -> str:
    b = r.get("solver_build")
    return b["sha256"] if b else "not recorded"


def _order(records: list[dict]) -> list[dict]:
    """The ``--sizes`` records (``--case`` ones carry a ``case``), largest first; records of one
    size in the order of their files."""
    return sorted((r for r in records if "case" not in r), key=lambda r: -r["particles"])


def bench(records: list[dict]) -> str:
    rows = [
        "| `tsunamisph bench` | particles | s / step | particle-steps / s | per CPU second | "
        "CPU use / threads | PPE it | dt (s) | peak RSS / particle | load average before / "
        "after | solver build |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in _order(records):
        la = r.get("load_average", [float("nan")] * 2)
        rows.append(
            f"| `{bench_command(r)}` | {r['particles']:,} | {r['seconds_per_step']:.3f} | "
            f"{r['particle_steps_per_second'] / 1e6:.3f} M | "
            f"{r['particle_steps_per_cpu_second'] / 1e6:.3f} M | "
            f"{r['cpu_utilisation']:.2f} / {r['threads']} | {r['ppe_iterations_mean']:.1f} | "
            f"{r['dt_seconds']:.2e} | {r['bytes_per_particle']:,.0f} B | {la[0]:.1f} / "
            f"{la[1]:.1f} | {_build(r)} |"
        )
    return "\n".join(rows)


PHASES = ("neighbours", "operators", "assembly", "ppe")


def bench_split(records: list[dict]) -> str:
    rows = [
        "| `tsunamisph bench` | neighbours | operators | assembly | PPE |",
        "|---|---|---|---|---|",
    ]
    for r in _order(records):
        sec, share = r["phase_seconds_per_step"], r["time_split"]
        cells = " | ".join(f"{sec[k]:.3f} s ({100 * share[k]:.0f} %)" for k in PHASES)
        rows.append(f"| `{bench_command(r)}` | {cells} |")
    return "\n".join(rows)


def reference_comparison(records: list[dict]) -> str:
    rows = [
        "| code | method | particles | M particle-steps / s | dt (s) | particle x simulated s "
        "/ wall s |",
        "|---|---|---|---|---|---|",
    ]
    rows += [f"| {' | '.join(c)} |" for c in REFERENCE_CODES]
    for r in _order(records):
        psps, dt = r["particle_steps_per_second"], r["dt_seconds"]
        rows.append(
            f"| tsunamisph (`{bench_command(r)}`) | stabilized ISPH, multigrid PPE | "
            f"{r['particles'] / 1e3:.0f} k | {psps / 1e6:.3f} | {dt:.1e} | {psps * dt:,.0f} |"
        )
    return "\n".join(rows)


def spheric_time(m: dict) -> str:
    rows = [
        "| dx (m) | particles (fluid + wall) | simulated (s) | steps | wall clock (s) | wall s "
        "per simulated s | particle-steps / s |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in m.values():
        if not (isinstance(r, dict) and "probes" in r):
            continue
        n = r.get("n_fluid_start", r["n_fluid"]) + r["n_wall"]
        wall, t = r["wall_clock_s"], r["t_reached"]
        rows.append(
            f"| {r['dx']} | {n:,} ({r.get('n_fluid_start', r['n_fluid']):,} + {r['n_wall']:,}) | "
            f"{t:.2f} | {r['steps']} | {wall:.1f} | {wall / t:.1f} | "
            f"{n * r['steps'] / wall / 1e6:.2f} M |"
        )
    return "\n".join(rows)


def latest(records: list[dict], key: Callable[[dict], Any]) -> list[dict]:
    """The last record of each ``key(record)`` (the files are appended to or rewritten, so the
    last is the current one), in the order the keys first appear."""
    out: dict[Any, dict] = {}
    for r in records:
        out[key(r)] = r
    return list(out.values())


def column_records(records: list[dict]) -> list[dict]:
    """The latest ``--case column`` record of each spacing, finest last."""
    runs = latest([r for r in records if r.get("case") == "column"], lambda r: r["spacing"])
    return sorted(runs, key=lambda r: -r["spacing"])


def column(records: list[dict]) -> str:
    from tsunamisph import bench

    rows = [
        "| `tsunamisph bench --case column` | fluid + wall | steps | mean dt (s), set by | PPE "
        "it | wall s per simulated s: whole run / stepping | target | other solvers (wall s per "
        "simulated s, bench.py `COLUMN_REFERENCE`) | particle-steps / s: fluid / total | load "
        "average before / after | solver build |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        ref = bench._reference_spacing(r["spacing"])
        others = "; ".join(
            f"{name} {lo:g}" + (f"-{hi:g}" if hi != lo else "") + (f" ({what})" if what else "")
            for name, lo, hi, what in bench.COLUMN_REFERENCE.get(ref, [])
        )
        target = f"<= {bench.COLUMN_TARGET[ref]:g}" if ref in bench.COLUMN_TARGET else ""
        la = r.get("load_average", [float("nan")] * 2)
        rows.append(
            f"| `--spacings {r['spacing']:g} --t-end {r['t_end']:g}` | {r['n_fluid']:,} + "
            f"{r['n_wall']:,} | {r['steps']} | {r['dt_mean']:.2g}, "
            f"{bench._share_text(r['dt_limit_share'])} | {r['ppe_iterations_mean']:.1f} | "
            f"**{r['wall_seconds_per_simulated_second']:.0f}** / "
            f"{r['stepping_seconds_per_simulated_second']:.0f} | {target} | {others} | "
            f"{r['fluid_particle_steps_per_second'] / 1e6:.3f} M / "
            f"{r['particle_steps_per_second'] / 1e6:.3f} M | {la[0]:.1f} / {la[1]:.1f} | "
            f"{_build(r)} |"
        )
    return "\n".join(rows)


def mpi_bench(records: list[dict]) -> str:
    """docs/scaling.md: the latest ``tsph_mpi_bench`` record of each rank count
    (validation/results/scaling/mpi_bench.jsonl): the time per call of the communicator's
    all-to-all by message size, of a global max and of a global sum."""
    latest: dict[int, dict] = {}
    for r in records:
        latest[r["ranks"]] = r
    rows = [
        "| `mpirun -np N tsph_mpi_bench` | values to each other rank | time per call (us) | "
        "bytes sent per rank / time (GB/s) |",
        "|---|---|---|---|",
    ]
    for n, r in sorted(latest.items()):
        for e in r["all_to_all_f64"]:
            rows.append(
                f"| N = {n}, `all_to_all_f64` | {e['values']:,} | {e['seconds'] * 1e6:.2f} | "
                f"{e['bytes_per_second'] / 1e9:.3f} |"
            )
        rows.append(f"| N = {n}, `max` of one f64 | 1 | {r['max_seconds'] * 1e6:.2f} | |")
        rows.append(
            f"| N = {n}, `BlockLayout::sum` (the rank's own `reduce::sum`) | "
            f"{r['block_sum_values']:,} in all | {r['block_sum_seconds'] * 1e6:.1f} "
            f"({r['local_sum_seconds'] * 1e6:.1f}) | |"
        )
    loads = ", ".join(
        f"N = {n}: {r['load_before']:.2f} / {r['load_after']:.2f}"
        for n, r in sorted(latest.items())
    )
    return "\n".join([*rows, "", f"Load average before / after the run: {loads}."])


def mpi_compare(records: list[dict]) -> str:
    """docs/scaling.md: the latest ``tsph_mpi_compare`` record of each case, spacing, rank
    count and preconditioner (validation/results/scaling/mpi_compare.jsonl): N ranks against
    one rank over the first steps of a case, particle by particle."""
    latest: dict[tuple, dict] = {}
    for r in records:
        latest[(r["case"], r["spacing"], r["preconditioner"], r["ranks"])] = r
    rows = [
        "| case | dx (m) | fluid / wall | PPE preconditioner | ranks | steps (t, s) | "
        "particle-steps with other bits than one rank's (first at step) | max \\|dp\\| (Pa) "
        "after steps 1 / 10 / last (max \\|p\\|) | max \\|dx\\| (m), \\|du\\| (m/s) | "
        "surface flags differing at the end | step statistics equal | PPE iterations a step, "
        "1 rank / N ranks | migrated, rebalances, halo copies max |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (case, dx, pre, n), r in sorted(latest.items()):
        first = r["first_differing_step"]
        wrong = f"{r['differing_particle_steps']:,}" + (f" ({first})" if first else "")
        dps = " / ".join(f"{dp:.2g}" for _, dp in r["max_dp_pa_after_step"])
        rows.append(
            f"| {case} | {dx:g} | {r['fluid']:,} / {r['wall']:,} | {pre} | {n} | "
            f"{r['steps']} ({r['t']:.3f}) | {wrong} | {dps} ({r['p_max_pa']:.0f}) | "
            f"{r['max_dx_m']:.1e}, {r['max_du_m_s']:.1e} | "
            f"{r['surface_flags_differing_at_end']} | "
            f"{'yes' if r['statistics_equal'] else 'no'} | {r['ppe_iterations_one_rank']:.2f} / "
            f"{r['ppe_iterations_ranks']:.2f} | {r['migrated']:,}, {r['rebalances']}, "
            f"{r['halo_copies_max']:,} |"
        )
    return "\n".join(rows)


def _rank_pairs(m: dict, order=None):
    """(key, entry, ranks, run) of a ranks check's metrics (validation/*_ranks.py): for each
    compared entry, in key order (``order(key)`` if given), its one-rank figures (ranks 1), then
    its own (``m["ranks"]``)."""
    for key, r in sorted(m.items(), key=lambda kv: order(kv[0]) if order else kv[0]):
        if isinstance(r, dict) and "one_rank" in r:
            yield key, r, 1, r["one_rank"]
            yield key, r, m["ranks"], r


def _rels(acc: dict) -> str:
    """The relative errors of one impact's acceptance items (signals.acceptance), "a / b / c"."""
    return " / ".join(f"{100 * a['rel']:+.0f} %" for a in acc.values())


def spheric_ranks(m: dict) -> str:
    """docs/scaling.md: SPHERIC test 2 on N ranks against 1 rank (validation/spheric_ranks.py):
    the validation's acceptance figures of both runs."""

    def probe(p: dict) -> str:
        return _rels(p["acceptance"]) if p["acceptance"] else "n/a"

    def noise(r: dict) -> str:
        return " / ".join(f"{r['probes'][n]['noise']['early']['sim']:.0f}" for n in ("P1", "P3"))

    rows = [
        "| dx (m) | ranks | status | steps | abs volume drift max | u_max (m/s) | P1 against the "
        "experiment: peak of 1 ms / 10 ms means / impulse | P3 the same | noise 1.5-2.0 s, "
        "P1 / P3 (Pa) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r, n, run in _rank_pairs(m):
        rows.append(
            f"| {r['dx']} | {n} | {run['status']} | {run['steps']} | "
            f"{100 * run['volume_drift_maxabs']:.2f} % | {run['u_max']:.2f} | "
            f"{probe(run['probes']['P1'])} | {probe(run['probes']['P3'])} | {noise(run)} |"
        )
    b = m.get("one_rank_build") or {}
    return "\n".join(
        [
            *rows,
            "",
            f"The 1-rank rows are validation/results/spheric_test2/metrics.json (solver build "
            f"{b.get('sha256', 'n/a')}); each {m['ranks']}-rank run is `tsph_mpi_run` of the "
            "commit of its own build (the builds are named above).",
        ]
    )


def violent_ranks(m: dict) -> str:
    """docs/scaling.md: the closed-tank dam breaks on N ranks against 1 rank
    (validation/violent_ranks.py): the violent-flow check's figures of both runs."""

    def buchner(run: dict) -> str:
        acc = run.get("acceptance") or {}
        return "; ".join(_rels(acc[w]) for w in acc) if acc else "n/a"

    rows = [
        "| run | ranks | status | steps | abs volume drift max | u_max after the impact / "
        "sqrt(gH) | largest energy increase (% of available PE) | Buchner's sensor, first; "
        "second impact: peak of 1 ms / 10 ms means / impulse against the experiment |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def by_resolution(key: str) -> tuple:
        g, _, n = key.partition("_H")
        return (g, int(n)) if n.isdigit() else (key, 0)

    for key, _, n, run in _rank_pairs(m, by_resolution):
        rows.append(
            f"| {key} | {n} | {run['status']} | {run['steps']} | "
            f"{100 * run['volume_drift_maxabs']:.2f} % | "
            f"{run['u_max_after_impact_over_U']:.2f} | "
            f"{100 * run['energy_increase_max']:.3g} | {buchner(run)} |"
        )
    fallback = (m.get("one_rank_build") or {}).get("sha256", "n/a")
    builds = sorted(
        {
            (r["one_rank"].get("solver_build") or {}).get("sha256", fallback)
            for r in m.values()
            if isinstance(r, dict) and "one_rank" in r
        }
    )
    return "\n".join(
        [
            *rows,
            "",
            f"The 1-rank rows are validation/results/violent_2d/metrics.json (solver build "
            f"{', '.join(builds)}); each {m['ranks']}-rank run is `tsph_mpi_run` of the commit "
            "of its own build (the builds are named above).",
        ]
    )


def solitary_ranks(m: dict) -> str:
    """docs/scaling.md: the solitary-wave run-up on N ranks against 1 rank
    (validation/solitary_ranks.py)."""
    rows = [
        "| H / d | ranks | status | steps | R / d | where (x, z m) | abs volume drift max | "
        "u_max (m/s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for _, r, n, run in _rank_pairs(m):
        at = run.get("max_runup_at") or []
        rows.append(
            f"| {r['H_over_d']} | {n} | {run['status']} | {run['steps']} | "
            f"{run['R_over_d']:.4f} | {', '.join(f'{v:.3f}' for v in at)} | "
            f"{100 * run['volume_drift_maxabs']:.2f} % | {run['u_max']:.3f} |"
        )
    j = m.get("jacobi")
    if j:
        n = m["ranks"]
        rows += [
            "",
            f"With the Jacobi preconditioner (iterates bit for bit those of one rank), H / d = "
            f"{j['H_over_d']}: R / d {j['R_over_d_np1']:.6f} on 1 rank and "
            f"{j[f'R_over_d_np{n}']:.6f} on {n} (`mpirun -np 1` and `-np {n}`), steps.csv "
            f"{'the same bytes' if j['steps_csv_identical'] else 'different'}.",
        ]
    return "\n".join(rows)


def monai_ranks(m: dict) -> str:
    """docs/scaling.md: Monai valley on N ranks against 1 rank (validation/monai_ranks.py)."""
    rows = [
        "| dx (m) | ranks | status | steps | injected / withdrawn / lost | u_max (m/s) | main "
        "peak ch5 / ch7 / ch9 (mm) | run-up, land / valley (mm) |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def row(label: str, n: int, run: dict) -> None:
        peaks = " / ".join(f"{1000 * v:+.1f}" for v in run["peaks"].values())
        rows.append(
            f"| {label} | {n} | {run['status']} | {run['steps']} | {run['injected']} / "
            f"{run['withdrawn']} / {run['removed_lost']} | {run['u_max']:.2f} | {peaks} | "
            f"{1000 * run['runup']['z']:.1f} / {1000 * run['runup_valley']['z']:.1f} |"
        )

    dx = None
    for _, r, n, run in _rank_pairs(m):
        dx = r["dx"]
        row(str(dx), n, run)
    jac = m.get("jacobi")
    if jac:
        for key in sorted(k for k in jac if k.startswith("np")):
            row(f"{dx}, Jacobi", int(key[2:]), jac[key])
        same = "the same bytes" if jac["steps_csv_identical"] else "not the same bytes"
        rows += ["", f"With Jacobi, the steps.csv of 1 and {m['ranks']} ranks are {same}."]
    return "\n".join(rows)


def demo_ranks(m: dict) -> str:
    """docs/scaling.md: the demo town to 30 s on N ranks against 1 rank
    (validation/demo_ranks.py): the long town run's figures and the building loads."""
    rows = [
        "| run | ranks | status (t reached, s) | steps | abs volume drift max | u_max (m/s, at "
        "t s; bound) | wet buildings | largest filtered force (kN): building, F / FEMA | "
        "solver build |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, _, n, run in _rank_pairs(m):
        loads = run["loads"]
        top = max(loads, key=lambda b: loads[b]["max_force_kn"]) if loads else None
        force = (
            f"{loads[top]['max_force_kn']:.0f}: {top}, {loads[top]['force_over_fema']:.2f}"
            if top
            else "n/a"
        )
        build = (run.get("solver_build") or {}).get("sha256", "n/a")
        rows.append(
            f"| {key} | {n} | {run['status']} ({run['t_reached']:.2f}) | {run['steps']} | "
            f"{100 * run['volume_drift_maxabs']:.2f} % | {run['u_max']:.1f} "
            f"({run['u_max_time']:.2f}; {run['u_bound']:g}) | {len(loads)} | {force} | {build} |"
        )
    rows.append("")
    rows.append(
        f"Filtered building forces of the buildings wet in both runs, {m['ranks']} ranks against "
        "1 rank: " + _force_ratios(m)
    )
    return "\n".join(rows)


def _force_ratios(m: dict) -> str:
    """The spread of F(N ranks) / F(1 rank) over the buildings both runs wetted."""
    parts = []
    for key, r, n, run in _rank_pairs(m):
        if n == 1:
            continue
        one = r["one_rank"]["loads"]
        common = sorted(b for b in set(run["loads"]) & set(one) if one[b]["max_force_kn"] > 0)
        q = [run["loads"][b]["max_force_kn"] / one[b]["max_force_kn"] for b in common]
        parts.append(
            f"{key}: {len(common)} buildings, ratio {min(q):.2f}-{max(q):.2f}, median "
            f"{statistics.median(q):.2f}"
            if q
            else f"{key}: no building loaded in both"
        )
    return "; ".join(parts) + "."


def solitary_runs(m: dict) -> list[dict]:
    """The time-to-solution rows of validation/solitary_runup.py's metrics, by H / d and
    spacing (2D: particles per metre of width)."""
    runs = [r for k, r in m.items() if k.startswith("H") and isinstance(r, dict)]
    return [
        {
            "run": f"BP04 H/d {r['H_over_d']}, {r['per_height']} per height",
            "dx": r["dx"],
            "n_fluid": r["n_fluid"],
            "n_wall": r.get("n_wall"),
            "t": r["t_reached"],
            "steps": r["steps"],
            "wall": r["wall_clock_s"],
            "threads": r.get("threads"),
            "build": (r.get("solver_build") or m.get("solver_build") or {}).get("sha256", "-"),
        }
        for r in sorted(runs, key=lambda r: (r["H_over_d"], r["per_height"]))
    ]


def monai_runs(m: dict) -> list[dict]:
    """The time-to-solution rows of validation/monai_valley.py's metrics, coarsest first."""
    runs = [r for k, r in m.items() if k.startswith("dx") and isinstance(r, dict)]
    build = (m.get("solver_build") or {}).get("sha256", "-")
    return [
        {
            "run": "Monai valley (BP07), 3D",
            "dx": r["dx"],
            "n_fluid": r["n_fluid_start"],
            "n_wall": r["n_wall"],
            "t": r["t_reached"],
            "steps": r["steps"],
            "wall": r["wall_clock_s"],
            "threads": r.get("threads"),
            "build": (r.get("solver_build") or {}).get("sha256", build),
        }
        for r in sorted(runs, key=lambda r: -r["dx"])
    ]


def wave_tank_time(runs: list[dict]) -> str:
    """Wall seconds per simulated second and particle counts of the wave-tank benchmarks (rows
    of :func:`solitary_runs` or :func:`monai_runs`); the fluid count is the one at the start (an
    inlet changes it during the run), a missing wall or thread count (runs recorded before the
    checks kept them) is "-"."""
    rows = [
        "| run | dx (m) | fluid (at start) | wall | threads | simulated (s) | steps | "
        "wall clock (s) | wall s per simulated s | fluid particle-steps / s | solver build |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        wall = "-" if r["n_wall"] is None else f"{r['n_wall']:,}"
        threads = "-" if r.get("threads") is None else str(r["threads"])
        rows.append(
            f"| {r['run']} | {r['dx']:g} | {r['n_fluid']:,} | {wall} | {threads} | {r['t']:.2f} | "
            f"{r['steps']:,} | {r['wall']:.0f} | {r['wall'] / r['t']:.1f} | "
            f"{r['n_fluid'] * r['steps'] / r['wall'] / 1e6:.3f} M | {r['build']} |"
        )
    return "\n".join(rows)
