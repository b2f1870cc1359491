"""``tsunamisph schema``: print the case-file JSON schema (generated from the Rust types)."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("schema", help="print the JSON schema of the case file")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from tsunamisph.run.api import _core

    sys.stdout.write(_core().case_schema() + "\n")
    return 0
