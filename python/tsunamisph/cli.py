"""The ``tsunamisph`` command line: one sub-command per stage, plus ``demo``, ``bench``, ``schema``.

Each sub-command lives in its stage's module and registers itself through ``add_parser``; this
file only wires them together and turns :class:`InputError` into one clear message (exit 2).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from rich.console import Console
from rich.markup import escape

from tsunamisph.errors import InputError

# (sub-command, module that provides ``add_parser(subparsers)`` and ``main(args) -> int``)
COMMANDS: list[tuple[str, str]] = [
    ("prepare", "tsunamisph.prepare.cli"),
    ("run", "tsunamisph.run.cli"),
    ("post", "tsunamisph.post.cli"),
    ("render", "tsunamisph.render.cli"),
    ("demo", "tsunamisph.demo"),
    ("bench", "tsunamisph.bench"),
    ("schema", "tsunamisph.run.schema_cli"),
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tsunamisph",
        description="3D tsunami run-up simulation of real towns (stabilized ISPH).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module_name in COMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.split(".")[0] == "tsunamisph":
                raise
            # A stage whose optional dependencies are not installed still shows in --help.
            p = sub.add_parser(name, help=f"(unavailable: {exc.name} is not installed)")
            p.set_defaults(_missing=exc.name, _module=module_name)
            continue
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    console = Console(stderr=True)
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_missing", None):
        console.print(
            f"[red]error:[/red] `tsunamisph {args.command}` needs the Python package "
            f"'{args._missing}'; install it with: pip install -e '.[gis,render]'"
        )
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        console.print(f"[red]error:[/red] {escape(exc.format())}", highlight=False)
        return 2
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.split(".")[0] == "tsunamisph":
            raise
        console.print(
            f"[red]error:[/red] `tsunamisph {args.command}` needs the Python package "
            f"'{exc.name}'; install it with: pip install -e '.[gis,render]'"
        )
        return 2
    except KeyboardInterrupt:
        console.print("[yellow]interrupted[/yellow]")
        return 130


if __name__ == "__main__":
    sys.exit(main())
