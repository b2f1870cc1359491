"""``tsunamisph post DIR``: hazard products of a run folder into ``DIR/post/`` (docs/post.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "post",
        help="hazard maps (GeoTIFF + PNG), building loads, gauges and evacuation sites of a run",
    )
    p.add_argument("run", type=Path, help="run folder (written by `tsunamisph run`)")
    p.add_argument("--no-maps", action="store_true", help="GeoTIFFs and tables only, no PNGs")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    # Imported here so that other sub-commands do not load matplotlib and rasterio at start-up.
    from tsunamisph.post.api import post_run, print_report

    result = post_run(args.run, maps=not args.no_maps)
    print_report(result, Console())
    return 0
