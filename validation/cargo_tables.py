"""Markdown tables of the figures that the Rust tests of crates/tsph-run/tests/ measure.

Run with ``TSUNAMISPH_RESULTS=validation/results`` set, a test writes its figures, the
tolerances it asserts and its build into validation/results/<check>/metrics.json (one entry per
test, tests/common.rs ``save_results``); the sections that use these renderers are listed in
validation/report.py (``SECTIONS``).
"""

from __future__ import annotations


def _pct(v: float, fmt: str = "+.2f") -> str:
    return f"{100 * v:{fmt}} %"


def inflow(m: dict) -> str:
    """The steady channel of docs/boundaries.md (tests/inflow.rs)."""
    c = m["steady_channel"]
    tol, h0, q0 = c["tolerance"], c["h0"], c["h0"] * c["u0"]
    depth_tol = f"{_pct(tol['depth'], '.0f')} ({tol['depth'] * h0 / c['dx']:g} dx)"
    probes = list(c["probes"].values())
    rows = [
        "| quantity | measured | error | tolerance |",
        "| --- | --- | --- | --- |",
    ]
    for k, p in enumerate(probes):
        what = f"depth at x = {p['x']} m" + (" (level probe, mean)" if k == 0 else "")
        rows.append(f"| {what} | {p['depth']:.4f} m | {_pct(p['depth'] / h0 - 1)} | {depth_tol} |")
    rows.append(
        "| discharge from the outlet count rate, removed x dx^2 / time | "
        f"{c['q_outlet']:.4f} m^2/s | {_pct(c['q_outlet'] / q0 - 1)} | "
        f"{_pct(tol['q_outlet'], '.0f')} |"
    )
    for k, p in enumerate(probes):
        what = (
            f"discharge depth x mean u of the particles within 0.05 m of x = {p['x']} m "
            f"(at {c['t2']:g} s)"
            if k == 0
            else f"same at x = {p['x']} m"
        )
        rows.append(
            f"| {what} | {p['q_velocity']:.4f} m^2/s | {_pct(p['q_velocity'] / q0 - 1)} | "
            f"{_pct(tol['q_velocity'], '.0f')} |"
        )
    pb = c.get("p_bed")
    if pb:
        rows.append(
            f"| bed pressure at x = {pb['x']:g} m ({pb['name']}), mean over [{c['t1']:g}, "
            f"{c['t2']:g}] s (smallest .. largest reading; std) | {pb['mean']:.0f} Pa "
            f"({pb['min']:.0f} .. {pb['max']:.0f}; {pb['std']:.0f}) | "
            f"{_pct(pb['mean'] / pb['hydrostatic'] - 1)} of rho0 g h0 = "
            f"{pb['hydrostatic']:.0f} Pa | not asserted |"
        )
    errors = " / ".join(str(e) for e in c["balance_error"])
    exact = "exact" if not any(c["balance_error"]) else "NOT exact"
    rows.append(
        f"| mass balance error at {c['t1']:g} s and at {c['t2']:g} s (after resume) | {errors} "
        f"| {exact} | 0 |"
    )
    r = m.get("resume")
    if r:
        same = [k for k, v in r["identical"].items() if v]
        differ = [k for k, v in r["identical"].items() if not v]
        measured = f"{', '.join(same)} identical" + (
            f"; {', '.join(differ)} differ" if differ else ""
        )
        rows.append(
            f"| resume (interrupted at step {r['interrupted_at_step']}, not a checkpoint step, "
            f"resumed) vs uninterrupted, {r['t_end']:g} s | {measured} | "
            f"{'bit-identical' if not differ else 'differs'} | identical |"
        )
    return "\n".join(rows)


def _still_water(r: dict) -> tuple[str, str]:
    t = r["tolerance"]
    asserts = (
        f"floor pressure within {_pct(t['floor_p'], '.0f')}, level within {t['level_dx']} dx, "
        f"volume drift < {_pct(t['volume_drift'], '.0f')}, mean displacement < "
        f"{t['mean_displacement_dx']} dx, every particle < {t['largest_displacement_dx']} dx"
    )
    measured = (
        f"floor p {_pct(r['floor_p_error'])}, level {r['level_error_dx']:+.3f} dx, volume drift "
        f"{_pct(r['volume_drift'], '+.3f')}, displacement mean {r['mean_displacement_dx']:.3f} "
        f"dx / largest {r['largest_displacement_dx']:.3f} dx"
    )
    return asserts, measured


def _model_walls(r: dict) -> tuple[str, str]:
    t = r["tolerance"]
    asserts = (
        "no water below the floor or in the building, floor pressure within "
        f"{_pct(t['floor_p'], '.0f')}, the most loaded wall patch within "
        f"{_pct(t['patch_p'], '.0f')}"
    )
    measured = (
        f"{r['below_floor']} below / {r['inside_building']} inside, floor p "
        f"{_pct(r['floor_p_error'])}, patch p {_pct(r['patch_p_error'])}, volume drift "
        f"{_pct(r['volume_drift'], '+.3f')}"
    )
    return asserts, measured


def _stair_step(r: dict) -> tuple[str, str]:
    probes = r["probes"]
    tols = [p["tolerance"] for p in probes.values()]
    worst = max(probes, key=lambda k: abs(probes[k]["error"]) / probes[k]["tolerance"])
    w = probes[worst]
    asserts = (
        f"no leak into the terrain or the building (every snapshot), pressure at {len(probes)} "
        f"probes within 0.5 dx / depth + 3 % ({_pct(min(tols), '.1f')} to "
        f"{_pct(max(tols), '.1f')}), volume drift < {_pct(r['tolerance']['volume_drift'], '.0f')}"
    )
    measured = (
        f"{r['leaks']} leaks (smallest clearance {r['smallest_clearance_dx']:.2f} dx), pressure "
        f"errors {_pct(min(p['error'] for p in probes.values()))} to "
        f"{_pct(max(p['error'] for p in probes.values()))} (nearest its tolerance: {worst}, "
        f"{_pct(w['error'])} of {_pct(w['tolerance'], '.1f')}), volume drift "
        f"{_pct(r['volume_drift'], '+.3f')}"
    )
    return asserts, measured


#: Test file -> the renderer of its entry, in the order of the table.
STILL_WATER_TESTS = {
    "still_water.rs": _still_water,
    "model_walls.rs": _model_walls,
    "stair_step.rs": _stair_step,
}


def still_water_tests(m: dict) -> str:
    """The still-water tests of the default suite (docs/validation/still-water.md)."""
    rows = ["| test | asserts | measured |", "|---|---|---|"]
    order = list(STILL_WATER_TESTS)
    entries = [(k, r) for k, r in m.items() if isinstance(r, dict) and r.get("file") in order]
    entries.sort(key=lambda e: (order.index(e[1]["file"]), e[1]["end_time"]))
    for name, r in entries:
        asserts, measured = STILL_WATER_TESTS[r["file"]](r)
        rows.append(
            f"| `{name}` ({r['file']}, {r['end_time']:g} s, dx = {r['dx']} m) | {asserts} | "
            f"{measured} |"
        )
    return "\n".join(rows)


def _ratio_pct(measured: float, expected: float) -> str:
    return _pct(measured / expected - 1, "+.1f")


#: The order of summary.json's ``mass_balance`` (metrics.json sorts its keys).
MASS_BALANCE_KEYS = (
    "initial",
    "injected",
    "withdrawn",
    "removed_outlets",
    "removed_lost",
    "present",
    "balance_error",
)


def inflow_mass_balance(m: dict) -> str:
    """summary.json's ``mass_balance`` of the steady channel at its end (tests/inflow.rs)."""
    c = m["steady_channel"]
    mb = c["mass_balance"]
    pad = " " * len('"mass_balance": {')
    counts = [f'"{k}": {mb[k]}' for k in MASS_BALANCE_KEYS]
    first, second = ", ".join(counts[:4]), ", ".join(counts[4:])
    inlets = ", ".join(
        f'{{"name": "{i["name"]}", "count": {i["count"]}, "withdrawn": {i["withdrawn"]}}}'
        for i in mb["inlets"]
    )
    outlets = ", ".join(f'{{"name": "{o["name"]}", "count": {o["count"]}}}' for o in mb["outlets"])
    return "\n".join(
        [
            f"summary.json of `cases/channel_2d.toml` at {c['t2']:g} s (the test's resumed run):",
            "",
            "```json",
            f'"mass_balance": {{{first},',
            f"{pad}{second},",
            f'{pad}"inlets": [{inlets}],',
            f'{pad}"outlets": [{outlets}]}}',
            "```",
        ]
    )


def long_wave_inlet(m: dict) -> str:
    """The long-wave inlet's tests of docs/boundaries.md (tests/long_wave_inlet.rs)."""
    i, w = m["inject"], m["withdraw"]
    rows = [
        "| test | expected | measured | tolerance |",
        "| --- | --- | --- | --- |",
    ]
    for r, what, got, tol in (
        (
            i,
            "injected",
            f"{i['injected']} (withdrawn {i['withdrawn']})",
            f"+- {i['tolerance']['injected']:g} (one per row)",
        ),
        (
            w,
            "withdrawn",
            f"{w['withdrawn']} ({w['withdrawn'] / w['expected']:.2f} x; injected {w['injected']})",
            "{:g} - {:g} x".format(*w["tolerance"]["ratio"]),
        ),
    ):
        rows.append(
            f"| eta' = {r['eta_above_level']:+g} m over h = {r['depth']:g} m, {r['time']:g} s: "
            f"particles {what} | {r['rows']:g} rows x abs(u) t / dx = {r['rows']:g} x "
            f"{abs(r['u']):.3f} m/s x {r['time']:g} s / dx = {r['expected']:.1f} | {got} | {tol} |"
        )
    rows.append(
        f"| mass balance error of both runs | 0 | {i['balance_error']} / {w['balance_error']} | "
        "exact |"
    )
    g = m.get("gauge_on_a_model")
    if g:
        rows.append(
            f"| surface-elevation gauge on a model, still water {g['depth']:g} m deep "
            f"({g['depth'] / g['dx']:g} spacings), {g['samples']} readings to {g['time']:g} s: "
            f"largest abs(eta) | 0 | {1000 * g['eta_max_abs']:.2f} mm | < "
            f"{g['tolerance']['eta_dx']:g} dx = {1000 * g['tolerance']['eta_dx'] * g['dx']:g} mm |"
        )
    return "\n".join(rows)


def absorbing_inlet(m: dict) -> str:
    """The absorbing inlet's tests of docs/boundaries.md (tests/absorbing_inlet.rs)."""
    rows = ["| test | measured | tolerance |", "| --- | --- | --- |"]
    balances = []
    sw = m.get("solitary_wave")
    if sw:
        a, w, s, t = sw["absorbing"], sw["wall"], sw["setup"], sw["tolerance"]

        def reflected(r: dict) -> str:
            return (
                f"{abs(r['reflected_eta']):.4f} / {r['incident']:.4f} m = {r['ratio']:.3f} (the "
                f"reflected reading: eta = {1000 * r['reflected_eta']:+.1f} mm at "
                f"{r['t_reflected']:.2f} s)"
            )

        rows += [
            f"| solitary wave H = {s['height']:g} m over h = {s['depth']:g} m (dx = h / "
            f"{s['depth'] / s['dx']:g}, crest at x = {s['x0']:g} m moving in -x, gauge at x = "
            f"{s['gauge']:g} m, tank {s['length']:g} m, {s['end_time']:g} s): reflected / "
            "incident height at the gauge, absorbing inlet (no incident wave, eta = level) | "
            f"{reflected(a)} | <= {t['reflect_absorbing_max']:g} |",
            f"| the same with a wall on x_min | {reflected(w)} | >= {t['reflect_wall_min']:g} |",
            f"| incident crest at the gauge against H, absorbing / wall | {a['incident']:.4f} m "
            f"({_ratio_pct(a['incident'], s['height'])}) at {a['t_incident']:.2f} s / "
            f"{w['incident']:.4f} m ({_ratio_pct(w['incident'], s['height'])}) at "
            f"{w['t_incident']:.2f} s | within "
            f"{_pct(t['incident'], '.0f')} of H |",
            "| particles out through the absorbing inlet (withdrawn - injected) / the wave's "
            "particles (the initial fluid less that of the tank without the wave) | "
            f"({a['withdrawn']} - {a['injected']}) / {a['wave_particles']:g} = "
            f"{(a['withdrawn'] - a['injected']) / a['wave_particles']:.3f} | "
            f"{1 - t['wave_volume']:g} - {1 + t['wave_volume']:g} |",
        ]
        balances.append(a["balance_error"])
    for i in (m.get("incident_wave"), m.get("incident_wave_large")):
        if not i:
            continue
        rows.append(
            f"| constant eta_I = {i['eta_incident']:+g} m over h = {i['depth']:g} m, "
            f"{i['time']:g} s: injected - withdrawn against {i['rows']:g} rows x u t / dx | "
            f"{i['injected'] - i['withdrawn']} vs {i['expected']:.1f} | "
            f"+- {i['tolerance']['net']:g} (one per row) |"
        )
        balances.append(i["balance_error"])
    st = m.get("still_water_off_the_lattice")
    if st:
        rows.append(
            f"| still water to {st['level']:g} m ({st['rows']} lattice rows, read at the face as "
            f"{st['rows']} spacings), {st['time']:g} s: net particles through the face | "
            f"{st['injected'] - st['withdrawn']} (injected {st['injected']}, withdrawn "
            f"{st['withdrawn']}) | <= {st['tolerance']['net']:g} |"
        )
        balances.append(st["balance_error"])
    s3 = m.get("still_water_3d")
    if s3:
        rows.append(
            f"| 3D still water of {s3['rows']} lattice rows (level {s3['level']:g} m, dx = "
            f"{s3['dx']:g} m, tank 2 x 1 m, "
            f"{s3['initial']} particles), {s3['time']:g} s: net particles through the face; lost "
            f"elsewhere | {s3['injected'] - s3['withdrawn']} (injected {s3['injected']}, "
            f"withdrawn {s3['withdrawn']}); {s3['lost']} | <= {s3['tolerance']['net']:g}; "
            f"{s3['tolerance']['lost']} |"
        )
        balances.append(s3["balance_error"])
    rows.append(
        f"| mass balance error in each run | {' / '.join(str(b) for b in balances)} | exact |"
    )
    if sw:
        rows += [
            "",
            f"The solitary-wave test: {sw['absorbing']['steps']} and {sw['wall']['steps']} steps, "
            f"{sw['absorbing']['wall_clock_s']:.0f} and {sw['wall']['wall_clock_s']:.0f} s of "
            "wall clock (absorbing inlet and wall).",
        ]
    return "\n".join(rows)


def _partial_corrector(p: dict) -> str:
    times = p.get("times")
    if times is not None:
        at = ", ".join(f"{t:.3g}" for t in times)
        return f"{p['count']} of {p['steps']} steps" + (f" (t = {at} s)" if times else "")
    return f"{p['count']} of {p['steps']} steps, t = {p['first']:.3g} .. {p['last']:.3g} s"


def _particles(r: dict) -> str:
    behind = r["water_behind"]
    return (
        f"lost {r['removed_lost']}, behind the paddle {behind}, paddle sites off the lattice "
        f"{r['paddle_misplaced']}; balance error {r['balance_error']}, present {r['present']} of "
        f"{r['initial']}; volume drift {_pct(r['volume_drift'])}"
    )


def wavemaker(m: dict) -> str:
    """The piston wavemaker's tests of docs/boundaries.md (tests/wavemaker.rs)."""
    rows = [
        "| test | expected | measured | tolerance |",
        "| --- | --- | --- | --- |",
    ]
    rest = m.get("at_rest")
    if rest:
        label = {"steps": "step count"}
        same = [label.get(k, k) for k, v in rest["identical"].items() if v]
        differ = [label.get(k, k) for k, v in rest["identical"].items() if not v]
        got = f"{', '.join(same)} identical" + (f"; {', '.join(differ)} differ" if differ else "")
        rows += [
            f"| paddle at rest (X = 0 throughout) against no paddle, still water "
            f"{rest['end_time']:g} s ({rest['steps']} steps) | the same outputs | {got} | "
            "identical |",
            f"| same, largest fluid speed | 0 | {rest['u_max']:.4f} m/s | "
            f"< {rest['tolerance']['u_max']:g} m/s |",
        ]
    p = m.get("piston")
    if p:
        c, fronts = p["celerity"], p["fronts"]
        xs = list(fronts)
        exp = " and ".join(f"{float(x) / c:.3f}" for x in xs)
        got = " and ".join(f"{fronts[x]:.3f}" for x in xs)
        errs = ", ".join(_ratio_pct(fronts[x], float(x) / c) for x in xs)
        a, b = p["plateau_window"]
        rows += [
            f"| piston at U = {p['speed']:g} m/s from t = 0 (U / sqrt(g d) = "
            f"{p['speed'] / c:.2f}), mean eta at x = {xs[0]} m over {a:g}-{b:g} s | linear U "
            f"sqrt(d / g) = {p['linear']:.5f} m (shallow-water simple wave U sqrt(d / g) + U^2 / "
            f"(4 g) = {p['simple_wave']:.5f} m) | {p['plateau']:.5f} m "
            f"({_ratio_pct(p['plateau'], p['linear'])} of linear) | "
            f"{_pct(p['tolerance']['plateau'], '.0f')} of linear |",
            f"| same, the front (eta = half of it) at x = {' and '.join(xs)} m | x / sqrt(g d) = "
            f"{exp} s | {got} s ({errs}) | {_pct(p['tolerance']['front'], '.0f')} |",
            f"| same, particles ({p['steps']} steps, {p['paddle_sites']} paddle sites) | none "
            f"lost, none behind the paddle, the paddle's sites at X = U t | {_particles(p)} | "
            "exact |",
        ]
    s = m.get("solitary_signal")
    if s:
        cr = s["crests"]
        xs = list(cr)
        h = s["height"]
        got = " and ".join(f"{cr[x]['eta']:.4f} m ({_ratio_pct(cr[x]['eta'], h)})" for x in xs)
        far = cr[xs[-1]]
        tol = s["tolerance"]
        rows += [
            f"| Goring signal H = {h:g} m (H / d = {h / s['depth']:g}), highest eta at x = "
            f"{' and '.join(xs)} m | H = {h:g} m | {got} | {_pct(tol['height'], '.0f')} |",
            f"| same, crest time at {xs[-1]} m | T / 2 + ({xs[-1]} - S / 2) / c = "
            f"{s['crest_time_expected']:.3f} s | {far['t']:.3f} s "
            f"({_ratio_pct(far['t'], s['crest_time_expected'])}) | "
            f"{_pct(tol['crest_time'], '.0f')} |",
            f"| same, particles ({s['steps']} steps) | none lost | lost {s['removed_lost']}, "
            f"balance error {s['balance_error']}; volume drift {_pct(s['volume_drift'])} | exact |",
        ]
    d = m.get("paddle_3d")
    if d:
        rows.append(
            f"| 3D tank 0.4 x 0.1 x 0.2 m with side walls, dx = {d['dx']:g} m, piston 0.1 m/s for "
            f"{d['end_time']:g} s ({d['steps']} steps) | {d['paddle_sites_expected']} paddle "
            f"sites between the side walls; none lost, none behind the paddle | "
            f"{d['paddle_sites']} sites; {_particles(d)} | exact |"
        )
    if p and s:
        rows.append(
            "| steps whose corrector took less than the whole corrected gradient (steps.csv "
            "`corrected_share` < 1), piston / Goring signal | n/a | "
            f"{_partial_corrector(p['partial_corrector'])} / "
            f"{_partial_corrector(s['partial_corrector'])} | not asserted |"
        )
    return "\n".join(rows)
