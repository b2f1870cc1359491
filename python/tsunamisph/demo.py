"""``tsunamisph demo``: the whole chain on the bundled Merewether clip.

prepare (``data/demo_merewether/prepare.toml``) -> ``DIR/prepare``; a run case referencing it
(``[model]``, probes at the seaward buildings, two illustrative evacuation sites) ->
``DIR/run/case.toml``, run into ``DIR/run``; the hazard products -> ``DIR/run/post``; a
pressure-contour picture, the 3D scene and the draped depth map of the last snapshot ->
``DIR/run/render``; the report (docs/report.md) -> ``DIR/run/report.html``.

Sizes (the module constants): the full demo keeps the configuration's 1 m spacing and simulates
``FULL_END_TIME`` seconds (its particles, steps and run time: the town-model table of
docs/kochi-reference.md); ``--tiny`` cuts the region to an 80 m x 60 m strip on the sea side at
2 m spacing and simulates ``TINY_END_TIME`` seconds (seconds of wall clock, for the test suite).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from tsunamisph.errors import InputError
from tsunamisph.messages import missing_module_message, say

DATA = Path(__file__).resolve().parent / "data" / "demo_merewether"
CONFIG = DATA / "prepare.toml"

#: Simulated time (s) and snapshot interval (s) of the full demo: the 4 m block runs about 30 m
#: inland in 5 s (the run's cost: docs/kochi-reference.md).
FULL_END_TIME = 5.0
FULL_OUTPUT_INTERVAL = 0.5
#: --tiny: spacing (m), simulated time (s), snapshot interval (s), region and water strip
#: (EPSG:32756, like the bundled configuration: the east (sea) side of the clip).
TINY_SPACING = 2.0
TINY_END_TIME = 0.6
TINY_OUTPUT_INTERVAL = 0.2
TINY_REGION = (382489.0, 6354471.0, 382569.0, 6354531.0)
TINY_WATER = (382549.0, 6354471.0, 382569.0, 6354531.0)
#: Pressure/level/force probes at the seaward fronts of this many buildings.
N_PROBED = 3
#: Width (m) of the two illustrative evacuation sites: one on the shore just landward of the
#: water, one at the landward edge of the region.
SITE_WIDTH = 10.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="prepare, run, post-process and render the bundled Merewether demo and write its "
        "report (a few minutes on 2 cores)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("out/demo"), help="output folder (default: out/demo)"
    )
    p.add_argument(
        "--tiny", action="store_true", help="a tiny version that runs in seconds (for tests)"
    )
    p.add_argument("--threads", type=int, help="worker threads (default: all cores)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    console = Console(stderr=True)
    result = run_demo(args.out, tiny=args.tiny, threads=args.threads, console=console)
    out = Console()
    out.print(f"[bold]demo finished[/bold] in {result['wall_seconds']:.0f} s")
    for key, label in [
        ("prepare", "analysis model"),
        ("case", "run case"),
        ("run", "run folder (summary.json, probes.csv, particles.pvd)"),
        ("picture", "pressure contours"),
        ("frame", "photorealistic frame"),
        ("hazard_maps", "hazard maps (GeoTIFF + PNG)"),
        ("buildings", "building loads"),
        ("report", "report (one HTML file, opens offline)"),
    ]:
        if result.get(key):
            say(out, f"  {label}: {result[key]}")
    if result.get("hazard"):
        from tsunamisph.post.api import print_report

        print_report(result["hazard"], out)
    return 0 if result["status"] == "completed" else 1


def _config(tiny: bool):
    from tsunamisph.prepare.config import load_config

    cfg = load_config(CONFIG)
    if tiny:
        cfg.spacing = TINY_SPACING
        cfg.region.bbox = TINY_REGION
        cfg.water.bodies[0].bbox = TINY_WATER
        cfg.output.preview = False
    return cfg


def _front_probes(prep: Path, dx: float) -> list[dict[str, Any]]:
    """Pressure (1 m above the ground), level and force probes in front of the seaward (east,
    +x) wall of the N_PROBED buildings nearest the sea: the probe sits one spacing in front of
    the middle of that wall's surface points."""
    info = json.loads((prep / "model" / "model.json").read_text())
    b = prep / "model" / "boundary"
    sp = np.load(b / "surface_point.npy")
    nrm = np.load(b / "normal.npy")
    body = np.load(b / "body.npy")
    fronts = []
    for k, entry in enumerate(info["bodies"]):
        if entry.get("kind") != "building":
            continue
        east = (body == k) & (nrm[:, 0] > 0.9)
        if not east.any():
            continue
        pts = sp[east]
        x = pts[:, 0].max()
        y = float(np.median(pts[:, 1]))
        fronts.append((x, y, entry))
    fronts.sort(key=lambda f: -f[0])
    probes = []
    for x, y, entry in fronts[:N_PROBED]:
        name = entry["name"]
        ground = float(entry.get("ground", 0.0))
        top = float(entry.get("top", ground + 10.0))
        px = float(x) + dx
        probes.append({"type": "pressure", "name": f"p_{name}", "position": [px, y, ground + 1.0]})
        probes.append(
            {"type": "level", "name": f"level_{name}", "position": [px, y, ground], "top": top}
        )
        probes.append({"type": "force", "name": f"force_{name}", "body": name})
    return probes


def _demo_sites(prep: Path, water_bbox: tuple[float, ...]) -> list[tuple[str, list]]:
    """Two square-ish evacuation sites (model coordinates) over the middle third of the region
    in y: "shore", just landward (west) of the water block, and "inland", at the west edge."""
    info = json.loads((prep / "model" / "model.json").read_text())
    grid = json.loads((prep / "model" / "land_grid.json").read_text())
    x0, y0 = grid["origin"]
    x1, y1 = x0 + grid["nx"] * grid["cell_size"], y0 + grid["ny"] * grid["cell_size"]
    margin = grid["cell_size"]
    ya, yb = y0 + (y1 - y0) / 3, y0 + 2 * (y1 - y0) / 3
    shore = water_bbox[0] - info["origin"][0]
    sites = []
    for name, xa in (("shore", shore - SITE_WIDTH), ("inland", x0 + margin)):
        xa = max(xa, x0 + margin)
        xb = min(xa + SITE_WIDTH, x1 - margin)
        sites.append((name, [[xa, ya], [xb, ya], [xb, yb], [xa, yb]]))
    return sites


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


#: Manning coefficient of the demo's ground (s/m^(1/3)): the usual value for tsunami
#: inundation over built-up land without a land-use map.
MANNING_N = 0.025


def manning_roughness(n: float, g: float = 9.81) -> float:
    """Sand roughness k_s (m) of a Manning coefficient n, Strickler's n = k_s^(1/6) / (8.1
    sqrt(g)) (the `physics.wall_roughness` of a case, docs/boundaries.md)."""
    return (8.1 * math.sqrt(g) * n) ** 6


def write_case(
    path: Path,
    prep: Path,
    *,
    spacing: float,
    end_time: float,
    interval: float,
    probes: list[dict[str, Any]],
    sites: Sequence[tuple[str, list]] = (),
) -> None:
    """The run case: the prepared model's walls and water inside a tank whose four side faces
    are walls (docs/case-reference-model.md): the clip's edges are closed, so no water runs off
    them; the top is open. The tank's x/y faces are the model region's edges (lattice planes),
    its floor is below the lowest model particle, its top 3 m above the highest water."""
    b = prep / "model"
    pos = np.load(b / "boundary" / "position.npy")
    water = np.load(b / "fluid" / "position.npy")
    dx = spacing
    lo = np.floor((pos.min(axis=0) - 0.5 * dx) / dx) * dx
    hi = np.ceil((pos.max(axis=0) + 0.5 * dx) / dx) * dx
    top = np.ceil((max(water[:, 2].max(), lo[2]) + 3.0) / dx) * dx
    tank_min = [float(lo[0]), float(lo[1]), float(lo[2])]
    tank_max = [float(hi[0]), float(hi[1]), float(max(top, lo[2] + dx))]
    lines = [
        "# tsunamisph demo: run case written by `tsunamisph demo`",
        'name = "demo-merewether"',
        "dimension = 3",
        f"spacing = {_toml_value(spacing)}   # m, the prepare configuration's",
        f"end_time = {_toml_value(end_time)}   # s",
        f"output_interval = {_toml_value(interval)}   # s",
        "",
        "[model]",
        f"path = {_toml_value(str(prep.resolve()))}",
        "fluid = true",
        "",
        "[physics]",
        f"wall_roughness = {_toml_value(round(manning_roughness(MANNING_N), 4))}"
        f"   # m, ground and buildings: Manning n = {MANNING_N} (docs/boundaries.md)",
        "",
        "[tank]",
        f"min = {_toml_value(tank_min)}",
        f"max = {_toml_value(tank_max)}",
        'walls = ["x_min", "x_max", "y_min", "y_max"]',
        "",
        "[run]",
        "checkpoint_every_steps = 0",
        "checkpoint_every_minutes = 5.0",
    ]
    for p in probes:
        lines += ["", "[[probe]]"] + [f"{k} = {_toml_value(v)}" for k, v in p.items()]
    if sites:
        lines += ["", "# Illustrative evacuation sites (not designated ones), model coordinates."]
    for name, polygon in sites:
        lines += ["", "[[evacuation_site]]", f"name = {_toml_value(name)}"]
        lines += [f"polygon = {_toml_value(polygon)}"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _clear(folder: Path, marker: str) -> None:
    """Remove an earlier demo product (only a folder that holds the demo's marker file)."""
    if folder.exists():
        if not (folder / marker).exists() and any(folder.iterdir()):
            raise InputError(
                "exists and is not a demo output folder",
                file=folder,
                fix="choose another --out or remove the folder",
            )
        shutil.rmtree(folder)


def _photoreal_frame(run_dir: Path, prep: Path, console: Console) -> Path | None:
    """One small photorealistic frame (Blender Cycles) of the last snapshot; without bpy a note
    names the install command (`make demo` installs it first). Returns the picture, if made."""
    from tsunamisph.render.api import render_demo

    console.print("[bold]demo[/bold] photorealistic frame (Blender Cycles, small)")
    try:
        render_demo(run_dir, prep, console=console, what="photoreal")
    except InputError as exc:
        say(console, exc.format(), "no photorealistic frame", "yellow")
        return None
    frames = sorted((run_dir / "render" / "photoreal").rglob("*.png"))
    return frames[-1] if frames else None


def _report(run_dir: Path, console: Console) -> Path | None:
    """The run's HTML report (docs/report.md), or None with the reason printed."""
    from tsunamisph.report import write_report

    say(console, f"report -> {run_dir / 'report.html'}", "demo", "bold")
    try:
        return write_report(run_dir)
    except InputError as exc:
        say(console, exc.format(), "no report", "yellow")
        return None


def run_demo(
    out: str | Path,
    *,
    tiny: bool = False,
    threads: int | None = None,
    console: Console | None = None,
) -> dict[str, Any]:
    """Prepare, run and render the demo into ``out``; returns paths, status and timings."""
    from tsunamisph.prepare import prepare
    from tsunamisph.run.api import run

    console = console or Console(stderr=True)
    out = Path(out)
    prep, run_dir = out / "prepare", out / "run"
    t0 = time.perf_counter()
    cfg = _config(tiny)
    _clear(prep, "model/model.json")
    _clear(run_dir, "case.toml")
    say(console, f"1/3 prepare {CONFIG.name} (dx = {cfg.spacing} m) -> {prep}", "demo", "bold")
    report = prepare(cfg, prep, overwrite=True)
    t_prep = time.perf_counter() - t0

    end_time = TINY_END_TIME if tiny else FULL_END_TIME
    interval = TINY_OUTPUT_INTERVAL if tiny else FULL_OUTPUT_INTERVAL
    case_path = run_dir / "case.toml"
    probes = _front_probes(prep, cfg.spacing)
    # The run writes its own case.toml into the run folder: keep the written one next to it.
    src_case = out / "case.toml"
    write_case(
        src_case,
        prep,
        spacing=cfg.spacing,
        end_time=end_time,
        interval=interval,
        probes=probes,
        sites=_demo_sites(prep, tuple(cfg.water.bodies[0].bbox)),
    )
    say(console, f"2/3 run {end_time} s -> {run_dir}", "demo", "bold")
    last = [time.perf_counter()]

    def progress(info: dict[str, Any]) -> None:
        now = time.perf_counter()
        if now - last[0] > 10.0:
            last[0] = now
            console.print(
                f"  t = {info['time']:.3f} / {info['end_time']:.3f} s, step {info['step']}, "
                f"{info['n_fluid']} water particles, {info['wall_seconds']:.0f} s"
            )

    t1 = time.perf_counter()
    summary = run(src_case, run_dir, threads=threads, progress=progress)
    t_run = time.perf_counter() - t1
    hazard = None
    if summary["status"] == "completed":
        from tsunamisph.post.api import post_run

        say(console, f"hazard maps and building loads -> {run_dir / 'post'}", "demo", "bold")
        hazard = post_run(run_dir)

    say(
        console, f"3/3 render (pressure contours, 3D scene) -> {run_dir / 'render'}", "demo", "bold"
    )
    t2 = time.perf_counter()
    picture = frame = None
    try:
        from tsunamisph.render.api import render_run

        manifest = render_run(
            run_dir,
            console=console,
            size="960x540",
            model_dir=prep,
            what="contour,scene,drape" if hazard else "contour,scene",
            snapshots="last",
            cameras=["oblique"],
        )
        pictures = sorted((run_dir / "render" / "contour").rglob("*.png"))
        picture = pictures[-1] if pictures else None
        (run_dir / "render" / "demo.json").write_text(json.dumps(manifest, default=str))
        if not tiny:
            frame = _photoreal_frame(run_dir, prep, console)
    except InputError as exc:
        say(console, exc.format(), "no picture", "yellow")
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.split(".")[0] == "tsunamisph":
            raise
        say(console, missing_module_message("demo", exc.name or "?"), "no picture", "yellow")
    t_render = time.perf_counter() - t2
    page = _report(run_dir, console)
    result = {
        "status": summary["status"],
        "prepare": str(prep),
        "case": str(case_path),
        "run": str(run_dir),
        "picture": str(picture) if picture else None,
        "frame": str(frame) if frame else None,
        "hazard_maps": str(run_dir / "post") if hazard else None,
        "buildings": str(run_dir / "post" / "buildings.csv") if hazard else None,
        "report": str(page) if page else None,
        "hazard": hazard,
        "prepare_counts": report.get("counts") if isinstance(report, dict) else None,
        "n_fluid": summary["n_fluid"],
        "n_wall": summary["n_wall"],
        "n_removed": summary["n_removed"],
        "steps": summary["steps"],
        "seconds": {"prepare": t_prep, "run": t_run, "render": t_render},
        "wall_seconds": time.perf_counter() - t0,
    }
    (out / "demo.json").write_text(json.dumps(result, indent=2, default=str))
    return result
