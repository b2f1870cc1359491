"""``tsunamisph report DIR``: the run folder's report as one HTML file (docs/report.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from tsunamisph.messages import say


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        help="one self-contained HTML report of a run folder (maps, loads, probes, 3D view)",
        description="Write DIR/report.html: the run's facts and warnings, the hazard maps, the "
        "evacuation sites, the sortable building-load table, the probe plots and a 3D view of "
        "the last snapshot, all inside one file that opens offline. Parts the folder lacks "
        "(no post, no render) are stated on the page. See docs/report.md.",
    )
    p.add_argument("dir", type=Path, help="run folder (written by `tsunamisph run`)")
    p.add_argument("--out", type=Path, help="the HTML file to write (default DIR/report.html)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from tsunamisph.report.page import DEFAULT_NAME, write_report

    out = args.out / DEFAULT_NAME if args.out is not None and args.out.is_dir() else args.out
    path = write_report(args.dir, out)
    size = path.stat().st_size / 1e6
    say(Console(), f"wrote {path} ({size:.1f} MB)", "report", "bold")
    return 0
