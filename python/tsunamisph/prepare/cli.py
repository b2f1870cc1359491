"""``tsunamisph prepare CONFIG.toml --out DIR``: the command line of the ``prepare`` stage."""

from __future__ import annotations

import argparse

from rich.console import Console

from tsunamisph.messages import say


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "prepare",
        help="GIS data (DEM + building footprints) -> terrain/building STL -> particle model",
        description="Turn a DEM and building footprints into the analysis model: STL geometry, "
        "boundary particles with nearest wall point/normal/body id, initial water, report.json "
        "and a preview picture. Configuration reference: docs/prepare-config.md.",
    )
    p.add_argument("config", help="prepare configuration (TOML)")
    p.add_argument("--out", required=True, help="output folder (written atomically)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    # Imported here: the GIS stack (GDAL, trimesh, pyvista) takes most of a second to load and
    # every other sub-command would pay for it at start-up.
    from tsunamisph.prepare.pipeline import prepare

    report = prepare(args.config, args.out, overwrite=args.overwrite, progress=not args.quiet)
    console = Console(stderr=True)
    n = report["particles"]
    buildings = sum(b["kind"] == "building" for b in report["bodies"])
    walls = f", {n['side_walls']:,} side walls" if n["side_walls"] else ""
    console.print(
        f"prepared {args.out}: {n['boundary']:,} boundary particles ({n['terrain']:,} terrain, "
        f"{n['buildings']:,} buildings{walls}), {n['fluid']:,} water particles, "
        f"{buildings} buildings, {report['crs']}, dx = {report['spacing']} m",
        highlight=False,
    )
    for w in report["warnings"]:
        say(console, w, "warning", "yellow")
    return 0
