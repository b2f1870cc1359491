"""Size, memory and run time of two town models, for docs/kochi-reference.md:
``python -m validation.town_models [--quick]``.

- ``demo``: the bundled demo (python/tsunamisph/data/demo_merewether/prepare.toml, a clip of
  Merewether at 1 m, prepared as validation.demo_long does) with the run case of ``tsunamisph
  demo`` (``tsunamisph.demo.write_case``, its probes) to the demo's 5 s;
- ``merewether``: the whole Merewether DEM (cases/prepare_merewether.toml, the shared GIS data)
  in the same kind of run case, to 0.3 s.

Each runs by ``tsunamisph bench --case``'s ``run_case`` in a fresh process (its record: water
and wall particles, steps, the stepping time, PPE iterations, the peak RSS of the run process,
the load average before and after), with the model's plan size and building count beside it.
Written to validation/results/town_models/metrics.json with the solver build; this is a
timing: run it on a quiet machine. ``--quick``: the demo's tiny model alone to 0.6 s, into
validation/results/quick/town_models/ (a smoke check of the pipeline).

``table`` renders the table of the page and the extrapolation to the Kochi box from it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from validation import common

#: name -> (simulated seconds, snapshot interval); the demo's are tsunamisph.demo's.
END_TIMES = {"demo": (5.0, 0.5), "merewether": (0.3, 0.3)}
QUICK_END_TIME = 0.6

#: The Kochi box of the reference system and what is assumed of it (docs/kochi-reference.md).
KOCHI_AREA_M2 = 800.0 * 1000.0
KOCHI_SPACING = 2.0
KOCHI_SIMULATED_S = 150.0
#: Boundary particles per m^2 of plan at 2 m: Kochi's buildings are denser and taller than
#: Merewether's houses.
KOCHI_BOUNDARY_PER_M2 = (1.0, 1.5)
#: Water: the river at rest (about 100 m x 1000 m x 2 m) and the 4 m block (about 200 m x 400 m).
KOCHI_WATER = (40_000, 70_000)
#: A PPE with up to this many times the iterations (larger connected water bodies).
KOCHI_PPE_FACTOR = 3.0
#: The reference's inflow speed (m/s), for the CFL limit.
INFLOW_U = 9.0


def _model(name: str, quick: bool) -> tuple[Path, float]:
    """(prepare folder, spacing) of model ``name``."""
    if name == "demo":
        from validation.demo_long import prepared

        return prepared(tiny=quick)
    from tsunamisph.prepare.config import load_config

    path = common.CASES / "prepare_merewether.toml"
    cfg = load_config(path)
    return common.prepared_model(cfg, path.read_text(), common.RESULTS / "town_models" / name), 1.0


def _plan(prep: Path) -> dict:
    info = json.loads((prep / "model" / "model.json").read_text())
    (x0, y0, _), (x1, y1, _) = info["bounds"]
    return {
        "plan_m": [x1 - x0, y1 - y0],
        "buildings": sum(b.get("kind") == "building" for b in info["bodies"]),
        "model_boundary": info["n_boundary"],
    }


def run_model(name: str, quick: bool = False) -> dict:
    from tsunamisph import bench, demo

    prep, dx = _model(name, quick)
    end, interval = (QUICK_END_TIME, QUICK_END_TIME) if quick else END_TIMES[name]
    case = prep.parent / "case.toml"
    probes = demo._front_probes(prep, dx) if name == "demo" else []
    demo.write_case(case, prep, spacing=dx, end_time=end, interval=interval, probes=probes)
    common.log(f"town model {name}: {case}, dx = {dx} m, to {end} s")
    record = bench._in_fresh_process(bench.run_case, name, str(case), dx, end, common.THREADS)
    common.log(bench.case_report({"case": name, **record}))
    return {**record, **_plan(prep)}


def main(quick: bool = False) -> dict:
    if quick:
        common.RESULTS = common.RESULTS / "quick"
    names = ["demo"] if quick else list(END_TIMES)
    m = {name: run_model(name, quick) for name in names}
    common.save_metrics("town_models", m)
    return m


LABELS = {
    "demo": "bundled demo (`tsunamisph demo`, Merewether clip, {buildings} houses, 4 m block)",
    "merewether": "Merewether, whole DEM ({buildings} houses, 4 m block; "
    "`cases/prepare_merewether.toml`)",
}


def _step(r: dict) -> float:
    return r["stepping_seconds"] / r["steps"]


def table(m: dict) -> str:
    rows = [
        "| model | spacing | plan | particles (water + walls) | steps (simulated s) | s / step | "
        "particle-steps / s | PPE it | peak RSS / particle | load average before / after |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in m.items():
        if not (isinstance(r, dict) and "steps" in r):
            continue
        la = r["load_average"]
        rows.append(
            f"| {LABELS.get(name, name).format(**r)} | {r['spacing']:g} m | {r['plan_m'][0]:.0f} m "
            f"x {r['plan_m'][1]:.0f} m | {r['n_fluid'] + r['n_wall']:,} ({r['n_fluid']:,} + "
            f"{r['n_wall']:,}) | {r['steps']} ({r['t_end']:g} s) | {_step(r):.2f} | "
            f"{r['particle_steps_per_second'] / 1e6:.2f} M | {r['ppe_iterations_mean']:.1f} | "
            f"{r['bytes_per_particle'] / 1e3:.2f} KB | {la[0]:.1f} / {la[1]:.1f} |"
        )
    mw = m.get("merewether")
    if mw:
        rows += ["", *extrapolation(mw)]
    return "\n".join(rows)


def extrapolation(r: dict) -> list[str]:
    """The Kochi box at 2 m from the Merewether run ``r`` and the assumptions above."""
    area = r["plan_m"][0] * r["plan_m"][1]
    per_m2 = r["model_boundary"] / area * (r["spacing"] / KOCHI_SPACING) ** 2
    walls = [KOCHI_AREA_M2 * d for d in KOCHI_BOUNDARY_PER_M2]
    n = [w + q for w, q in zip(walls, KOCHI_WATER, strict=True)]
    n_m = r["n_fluid"] + r["n_wall"]
    h_over_dx, force_number, cfl, dt_max = common.default_numerics(
        "h_over_dx", "force_number", "cfl", "dt_max"
    )
    h = h_over_dx * KOCHI_SPACING
    cfl_name = f"the CFL number at {INFLOW_U:g} m/s"
    limits = {
        "the force number": force_number * math.sqrt(h / common.G),
        cfl_name: cfl * KOCHI_SPACING / INFLOW_U,
        "dt_max": dt_max,
    }
    binding = min(limits, key=limits.get)
    dt = limits[binding]
    steps = KOCHI_SIMULATED_S / dt
    ppe = r["time_split"]["ppe"]
    step = [_step(r) * n[0] / n_m, _step(r) * n[1] / n_m * (1 + (KOCHI_PPE_FACTOR - 1) * ppe)]
    hours = [steps * s / 3600 for s in step]
    lo, hi = (f"{x / 1e6:.1f}" for x in walls)
    return [
        f"Extrapolation to the Kochi box at {KOCHI_SPACING:g} m, from the Merewether row "
        "(validation/town_models.py `extrapolation`):",
        f"- **particles**: Merewether's model has {r['model_boundary'] / area:.2f} boundary "
        f"particles per m^2 of plan at {r['spacing']:g} m (3 terrain layers and the building "
        "shells; the run adds the tank walls), "
        f"i.e. {per_m2:.2f} per m^2 at {KOCHI_SPACING:g} m; with Kochi's denser and taller "
        f"buildings take {KOCHI_BOUNDARY_PER_M2[0]}-{KOCHI_BOUNDARY_PER_M2[1]} per m^2: "
        f"**{lo}-{hi} M boundary particles** for {KOCHI_AREA_M2:,.0f} m^2; water: the river at "
        "rest (about 100 m x 1000 m x 2 m) and the 4 m block (about 200 m x 400 m) make "
        f"**{KOCHI_WATER[0] // 1000}-{KOCHI_WATER[1] // 1000} k water particles** at "
        f"{KOCHI_SPACING**3:g} m^3 each.",
        f"- **memory**: the Merewether run's {r['bytes_per_particle'] / 1e3:.2f} KB per particle: "
        f"**{n[0] * r['bytes_per_particle'] / 1e9:.1f}-{n[1] * r['bytes_per_particle'] / 1e9:.1f}"
        " GB**.",
        f"- **time step**: adaptive, at the default numerics limited by {binding}, "
        f"{1e3 * dt:.0f} ms (the force number {force_number} sqrt(h/g) at h = {h:g} m: "
        f"{1e3 * limits['the force number']:.0f} ms; the CFL limit {cfl} dx/u at "
        f"{INFLOW_U:g} m/s: {1e3 * limits[cfl_name]:.0f} ms; dt_max "
        f"{1e3 * dt_max:.0f} ms): about **{round(steps, -2):,.0f} steps** for "
        f"{KOCHI_SIMULATED_S:g} s.",
        f"- **run time**: the Merewether step ({_step(r):.2f} s for {n_m / 1e6:.2f} M particles) "
        f"scaled by the particle count, and at the high end by a PPE ({100 * ppe:.0f} % of the "
        f"Merewether step) taking {KOCHI_PPE_FACTOR:g} times the iterations: "
        f"**{step[0]:.1f}-{step[1]:.1f} s per step, {hours[0]:.0f}-{hours[1]:.0f} hours on "
        f"{r['threads']} threads**. An extrapolation, not a measurement.",
    ]


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m validation.town_models", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="the tiny demo model alone to 0.6 s")
    main(quick=ap.parse_args().quick)
