"""Generate ``docs/prepare-config.md`` from the configuration types (no hand-kept copy).

    PYTHONPATH=python python -m tsunamisph.prepare.schema > docs/prepare-config.md

The tests regenerate it and compare, so the reference cannot drift from the code.
"""

from __future__ import annotations

import enum
import types
import typing

from pydantic import BaseModel

from tsunamisph.prepare.config import (
    BoundaryConfig,
    BuildingsConfig,
    OutputConfig,
    PrepareConfig,
    RegionConfig,
    TerrainConfig,
    WaterBodyConfig,
    WaterConfig,
)

TABLES = [
    ("(top level)", PrepareConfig),
    ("[region]", RegionConfig),
    ("[terrain]", TerrainConfig),
    ("[buildings]", BuildingsConfig),
    ("[boundary]", BoundaryConfig),
    ("[water]", WaterConfig),
    ("[[water.bodies]]", WaterBodyConfig),
    ("[output]", OutputConfig),
]


def _type(annotation) -> str:
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return " / ".join(f'`"{m.value}"`' for m in annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    if args and typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return _type(args[0])
    text = str(annotation).replace("typing.", "").replace("pathlib.", "")
    return text if "[" in text else getattr(annotation, "__name__", text)


def is_table(annotation) -> bool:
    """A field that is a sub-table (documented in its own section)."""
    cands = [annotation, *typing.get_args(annotation)]
    return any(isinstance(c, type) and issubclass(c, BaseModel) for c in cands)


def _default(field) -> str:
    if field.is_required():
        return "required"
    d = field.get_default(call_default_factory=True)
    if isinstance(d, BaseModel):
        return "(table)"
    if isinstance(d, enum.Enum):
        return f'`"{d.value}"`'
    return f"`{d!r}`" if d not in (None, [], ()) else "-"


def render() -> str:
    lines = [
        "# `tsunamisph prepare` configuration reference",
        "",
        "Generated from `python/tsunamisph/prepare/config.py` by",
        "`python -m tsunamisph.prepare.schema`; do not edit by hand. Unknown keys are errors.",
        "Relative paths are relative to the configuration file. See docs/prepare.md.",
        "",
    ]
    for title, model in TABLES:
        lines += [
            f"## {title}",
            "",
            (model.__doc__ or "").strip(),
            "",
            "| key | type | default | meaning (unit) |",
            "| --- | --- | --- | --- |",
        ]
        for name, field in model.model_fields.items():
            if is_table(field.annotation):
                continue
            desc = (field.description or "").replace("|", "\\|")
            lines.append(f"| `{name}` | {_type(field.annotation)} | {_default(field)} | {desc} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(render(), end="")
