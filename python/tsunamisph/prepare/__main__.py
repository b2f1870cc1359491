"""``python -m tsunamisph.prepare CONFIG --out DIR``: the prepare stage alone.

Same behaviour as ``tsunamisph prepare`` (one-line error, exit status 2, no traceback), usable
without the other stages installed.
"""

from __future__ import annotations

import argparse
import sys

from rich.console import Console

from tsunamisph.errors import InputError
from tsunamisph.messages import say
from tsunamisph.prepare.cli import add_parser


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tsunamisph.prepare")
    sub = parser.add_subparsers(dest="command")
    add_parser(sub)
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(["prepare", *argv])
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        say(Console(stderr=True), exc.format(), "error")
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
