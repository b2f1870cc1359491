"""Wall time of ``tsunamisph render`` on the synthetic town of tests/render, for
docs/performance/render.md: ``python -m validation.render_times [--quick]``.

The town (tests/render/render_fixtures.py ``build_town_model`` and ``build_town_run``: 60 x 30 m,
two box buildings, a water block 15 x 30 x 4 m moving landward over 3 snapshots, the ground a
lattice of wall particles 1 m thick) is built at dx 0.5 and 0.25 m in a temporary folder, and
``tsunamisph render DIR --quality preview`` runs on it in a child process: the seconds
per product that render.json records (contour pictures, free surface, merged scene, videos,
photoreal frames when Blender's bpy is installed), its wall clock, the wall time of the command
(interpreter start included), the peak RSS of the child (``os.wait4``), the particle counts of
the first snapshot and the load average before and after.

Written to validation/results/render_times/metrics.json with the build; this is a timing: run
it on a quiet machine. ``--quick``: dx 1 m alone into validation/results/quick/render_times/.

``table`` renders the table of the page (validation/report.py section ``render_times``).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from validation import common
from validation.prepare_times import _child

SPACINGS = (0.5, 0.25)
QUICK_SPACINGS = (1.0,)
QUALITY = "preview"


def _town(root: Path, dx: float) -> Path:
    """The tests' town run folder at spacing ``dx`` (with its prepared model)."""
    sys.path.insert(0, str(common.REPO / "tests" / "render"))
    try:
        import render_fixtures as fx
    finally:
        sys.path.pop(0)
    fx.TOWN_SPACING = dx
    model = fx.build_town_model(root / "prepared")
    return fx.build_town_run(root / "run", model)


def _counts(run: Path) -> tuple[int, int]:
    import pyvista as pv

    kind = pv.read(next(iter(sorted((run / "snapshots").glob("*.vtu"))))).point_data["kind"]
    return int((kind == 0).sum()), int((kind != 0).sum())


def measure(dx: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        run = _town(Path(tmp), dx)
        n_fluid, n_wall = _counts(run)
        cmd = [sys.executable, "-m", "tsunamisph", "render", str(run), "--quality", QUALITY]
        common.log(f"tsunamisph render (town, dx = {dx} m) --quality {QUALITY}")
        wall, peak, load = _child(cmd)
        manifest = json.loads((run / "render" / "render.json").read_text())
    files = manifest["files"]
    return {
        "spacing": dx,
        "quality": QUALITY,
        "n_fluid": n_fluid,
        "n_wall": n_wall,
        "snapshots": len(manifest["snapshots"]),
        "cameras": manifest["cameras"],
        "size": [manifest["quality"]["width"], manifest["quality"]["height"]],
        "surface_settings": {k: manifest["quality"][k] for k in ("cube_size", "smoothing_iters")},
        "seconds": manifest["seconds"],
        "counts": {k: len(v) for k, v in files.items()},
        "render_wall_clock_seconds": manifest["wall_clock_seconds"],
        "command_seconds": wall,
        "peak_rss_mib": peak,
        "notes": manifest["notes"],
        "load_average": load,
    }


def main(quick: bool = False) -> dict:
    if quick:
        common.RESULTS = common.RESULTS / "quick"
    m = {f"dx_{dx:g}": measure(dx) for dx in (QUICK_SPACINGS if quick else SPACINGS)}
    common.save_metrics("render_times", m)
    return m


def _per(r: dict, product: str, per: str) -> str:
    """Seconds of ``product`` per ``per`` ("file", "snapshot" or "" for the total)."""
    s = r["seconds"].get(product)
    if s is None:
        return "not made"
    n = {"file": r["counts"].get(product, 1), "snapshot": r["snapshots"], "": 1}[per]
    return f"{s / max(n, 1):.2f} s" + (f" / {per}" if per == "snapshot" else "")


def table(m: dict) -> str:
    runs = [r for r in m.values() if isinstance(r, dict) and "seconds" in r]
    if not runs:
        return ""
    w, h = runs[0]["size"]
    head = " | ".join(
        f"dx {r['spacing']:g} m: {r['n_fluid']:,} fluid + {r['n_wall']:,} wall" for r in runs
    )
    rows = [f"| work | {head} |", "| --- |" + " --- |" * len(runs)]

    def row(label: str, cell) -> None:
        rows.append(f"| {label} | " + " | ".join(cell(r) for r in runs) + " |")

    r0 = runs[0]
    n_cam = len(r0["cameras"]["contour"])
    row(
        f"contour picture, {w} x {h} (per camera and snapshot)",
        lambda r: _per(r, "contour", "file"),
    )
    q = r0["surface_settings"]
    row(
        f"free surface, splashsurf (voxel {q['cube_size']:g} r, {q['smoothing_iters']} smoothing "
        "steps), STL + PLY",
        lambda r: _per(r, "surface", "snapshot"),
    )
    row("merged glTF scene", lambda r: _per(r, "scene", "snapshot"))
    row(
        f"MP4 of {r0['snapshots']} frames, {w} x {h} (per video)",
        lambda r: _per(r, "video", "file"),
    )
    if any("photoreal" in r["seconds"] for r in runs):
        row(f"photoreal frame, {QUALITY}", lambda r: _per(r, "photoreal", "file"))
    row(
        f"all products, {r0['snapshots']} snapshots x {n_cam} cameras: render.json wall clock / "
        "command (interpreter start included)",
        lambda r: f"{r['render_wall_clock_seconds']:.1f} s / {r['command_seconds']:.1f} s",
    )
    row("peak RSS of the command", lambda r: f"{r['peak_rss_mib']:.0f} MiB")
    row(
        "load average before / after",
        lambda r: f"{r['load_average'][0]:.1f} / {r['load_average'][1]:.1f}",
    )
    return "\n".join(rows)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m validation.render_times", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="dx 1 m alone (a smoke check)")
    main(quick=ap.parse_args().quick)
