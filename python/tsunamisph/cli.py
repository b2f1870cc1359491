"""The ``tsunamisph`` command line: one sub-command per stage, plus ``demo``, ``bench``, ``schema``.

Each sub-command lives in its stage's module and registers itself through ``add_parser``; this
file only wires them together and turns :class:`InputError` into one clear message (exit 2).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from rich.console import Console

from tsunamisph.errors import InputError
from tsunamisph.messages import missing_module_message, say

# (sub-command, module that provides ``add_parser(subparsers)`` and ``main(args) -> int``)
COMMANDS: list[tuple[str, str]] = [
    ("prepare", "tsunamisph.prepare.cli"),
    ("run", "tsunamisph.run.cli"),
    ("post", "tsunamisph.post.cli"),
    ("render", "tsunamisph.render.cli"),
    ("demo", "tsunamisph.demo"),
    ("report", "tsunamisph.report.cli"),
    ("bench", "tsunamisph.bench"),
    ("schema", "tsunamisph.run.schema_cli"),
]


def version_text() -> str:
    """``tsunamisph X.Y.Z`` from the installed package's metadata, with the Rust core's."""
    from importlib import metadata

    try:
        version = metadata.version("tsunamisph")
    except metadata.PackageNotFoundError:
        from tsunamisph import __version__ as version
    try:
        from tsunamisph import _core
    except ImportError:
        return f"tsunamisph {version} (Rust core tsunamisph._core: not built)"
    core = getattr(_core, "__version__", None)
    return f"tsunamisph {version}" + (f" (Rust core {core})" if core else "")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tsunamisph",
        description="3D tsunami run-up simulation of real towns (stabilized ISPH).",
    )
    parser.add_argument("--version", action="version", version=version_text())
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
        say(console, missing_module_message(args.command, args._missing), "error")
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        say(console, exc.format(), "error")
        return 2
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.split(".")[0] == "tsunamisph":
            raise
        say(console, missing_module_message(args.command, exc.name or "?"), "error")
        return 2
    except KeyboardInterrupt:
        console.print("[yellow]interrupted[/yellow]")
        return 130


if __name__ == "__main__":
    sys.exit(main())
