"""Render docs/case-reference.md from the case-file JSON schema (`tsunamisph schema`).

The schema is generated from the Rust types in crates/tsph-run/src/case.rs, so the reference
follows the code: every section and key with its type, default, unit and description (the doc
comments), and the values of every enumeration.

    .venv/bin/python scripts/gen_case_reference.py            # rewrite docs/case-reference.md
    .venv/bin/python scripts/gen_case_reference.py --check    # exit 1 if it is out of date

tests/run/test_case_reference.py fails when the committed file differs from what this renders.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OUTPUT = ROOT / "docs" / "case-reference.md"
COMMAND = ".venv/bin/python scripts/gen_case_reference.py"

Schema = dict[str, Any]

# A unit is the first parenthesised token of SI symbols in a number's description: "(m)",
# "(kg/m^3)", "(-)" (dimensionless); "(x-z plane)" or "(wet)" are prose, not units.
UNIT = re.compile(r"\(([-A-Za-z0-9^/*.]+)\)")
SI_SYMBOLS = {"m", "s", "kg", "Pa", "N", "J", "W", "K", "rad", "Hz"}
INTEGER_FORMATS = {"uint": "integer >= 0", "uint32": "integer >= 0", "uint64": "integer >= 0"}


def load_schema() -> Schema:
    """The schema exactly as `tsunamisph schema` prints it (with this interpreter's package)."""
    out = subprocess.run(
        [sys.executable, "-m", "tsunamisph", "schema"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out)


def prose(text: str) -> str:
    """A doc comment as Markdown: rustdoc links "[`Name`]" become plain code "`Name`"."""
    return re.sub(r"\[(`[^`]+`)\](?![(\[])", r"\1", text)


def cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return " ".join(prose(text).split()).replace("|", "\\|")


def unit_of(description: str) -> str:
    for m in UNIT.finditer(description):
        token = m.group(1)
        if (
            token == "-"
            or set(re.findall(r"[A-Za-z]+", token)) <= SI_SYMBOLS
            and any(c.isalpha() for c in token)
        ):
            return token
    return ""


def has_unit(node: Schema) -> bool:
    """Only numbers and vectors of numbers carry a unit."""
    types = node.get("type")
    types = set(types) if isinstance(types, list) else {types}
    if "number" in types:
        return True
    return "array" in types and node.get("items", {}).get("type") == "number"


class Renderer:
    def __init__(self, schema: Schema) -> None:
        self.schema = schema
        self.defs: dict[str, Schema] = schema.get("definitions", {}) or schema.get("$defs", {})

    # -- schema helpers ------------------------------------------------------------------------

    def ref_name(self, node: Schema) -> str | None:
        """The definition a property points to (directly or through allOf: [$ref])."""
        if "$ref" in node:
            return node["$ref"].rsplit("/", 1)[-1]
        all_of = node.get("allOf")
        if isinstance(all_of, list) and len(all_of) == 1 and "$ref" in all_of[0]:
            return all_of[0]["$ref"].rsplit("/", 1)[-1]
        # Option<T>: anyOf [{$ref: T}, {type: null}]
        refs = [v for v in node.get("anyOf", []) if "$ref" in v]
        if len(refs) == 1 and len(node["anyOf"]) == 2 and self.nullable(node):
            return refs[0]["$ref"].rsplit("/", 1)[-1]
        return None

    @staticmethod
    def nullable(node: Schema) -> bool:
        types = node.get("type")
        if isinstance(types, list) and "null" in types:
            return True
        return any(v.get("type") == "null" for v in node.get("anyOf", []))

    def is_enum(self, name: str) -> bool:
        return bool(self.enum_values(self.defs[name]))

    def is_object(self, name: str) -> bool:
        d = self.defs[name]
        return d.get("type") == "object" or (
            "oneOf" in d and all(v.get("type") == "object" for v in d["oneOf"])
        )

    @staticmethod
    def enum_values(node: Schema) -> list[tuple[str, str]]:
        """(value, description) of a string enum, plain (`enum`) or documented (`oneOf`)."""
        if node.get("type") == "string" and "enum" in node:
            return [(str(v), "") for v in node["enum"]]
        if "oneOf" in node and all(
            v.get("type") == "string" and len(v.get("enum", [])) == 1 for v in node["oneOf"]
        ):
            return [(str(v["enum"][0]), v.get("description", "")) for v in node["oneOf"]]
        return []

    def type_of(self, node: Schema) -> str:
        name = self.ref_name(node)
        if name is not None:
            optional = " (optional)" if self.nullable(node) else ""
            if self.is_enum(name):
                values = ", ".join(f'`"{v}"`' for v, _ in self.enum_values(self.defs[name]))
                return f"string, one of {values} ([{name}](#{name.lower()})){optional}"
            return f"table ({name}){optional}"
        if "enum" in node and node.get("type") == "string":
            return "string: " + ", ".join(f'`"{v}"`' for v in node["enum"])
        types = node.get("type")
        optional = False
        if isinstance(types, list):
            optional = "null" in types
            rest = [t for t in types if t != "null"]
            types = rest[0] if len(rest) == 1 else " or ".join(rest)
        if types == "number":
            text = "float"
        elif types == "integer":
            text = INTEGER_FORMATS.get(node.get("format", ""), "integer")
        elif types == "boolean":
            text = "boolean"
        elif types == "string":
            text = "string"
        elif types == "array":
            items = node.get("items", {})
            item_ref = self.ref_name(items)
            if item_ref is not None and self.is_object(item_ref):
                text = f"array of tables ({item_ref})"
            elif item_ref is not None:
                text = f"array of {self.type_of(items)}"
            elif items.get("type") == "number":
                text = "vector of floats"
            else:
                text = f"array of {self.type_of(items)}"
        else:
            text = str(types)
        return text + (" (optional)" if optional else "")

    @staticmethod
    def default_of(node: Schema, required: bool) -> str:
        if required:
            return "**required**"
        if "default" not in node:
            return "-"
        value = node["default"]
        if value is None:
            return "absent" if "anyOf" in node else "unset"
        if value == []:
            return "none"
        if isinstance(value, dict):
            return "see the section"
        if isinstance(value, bool):
            return f"`{str(value).lower()}`"
        if isinstance(value, str):
            return f'`"{value}"`'
        return f"`{json.dumps(value)}`"

    # -- rendering -----------------------------------------------------------------------------

    def key_table(
        self, node: Schema, lines: list[str], *, first: tuple[str, ...] = (), parent: str = ""
    ) -> None:
        props: dict[str, Schema] = node.get("properties", {})
        required = set(node.get("required", []))
        order = [k for k in first if k in props]
        order += sorted(k for k in props if k in required and k not in order)
        order += sorted(k for k in props if k not in order)
        lines.append("| key | type | default | unit | description |")
        lines.append("| --- | --- | --- | --- | --- |")
        for key in order:
            prop = props[key]
            description = prop.get("description", "")
            name = self.ref_name(prop)
            if not description and name is not None:
                description = self.defs[name].get("description", "")
            target = self.section_of(key, prop, parent)
            if target:
                description = (description + f" See [`{target}`](#{anchor(target)}).").strip()
            lines.append(
                f"| `{key}` | {cell(self.type_of(prop))} | "
                f"{cell(self.default_of(prop, key in required))} | "
                f"{cell(unit_of(description) if has_unit(prop) else '')} | {cell(description)} |"
            )
        lines.append("")

    def section_of(self, key: str, prop: Schema, parent: str = "") -> str | None:
        """`[key]` / `[[key]]` when a key is a table or an array of tables (`[parent.key]` for
        a table inside the section `parent`)."""
        dotted = f"{parent}.{key}" if parent else key
        name = self.ref_name(prop)
        if name is not None and self.is_object(name):
            return f"[{dotted}]"
        items = prop.get("items", {})
        item = self.ref_name(items) if prop.get("type") == "array" else None
        if item is not None and self.is_object(item):
            return f"[[{dotted}]]"
        return None

    def subsections(self, parent: str, node: Schema, lines: list[str]) -> None:
        """`### [parent.key]` for every table key of the section `parent`."""
        for key, prop in sorted(node.get("properties", {}).items()):
            section = self.section_of(key, prop, parent)
            name = self.ref_name(prop)
            if section is None or name is None or not section.startswith("[") or "[[" in section:
                continue
            d = self.defs[name]
            lines += [f"### {section}", ""]
            if d.get("description"):
                lines += [prose(d["description"]), ""]
            if self.nullable(prop):
                lines += ["The table is optional (absent by default).", ""]
            self.key_table(d, lines, first=("name", "min", "max"))

    def render(self) -> str:
        s = self.schema
        lines = [
            "# Case file reference",
            "",
            "Generated from the case-file JSON schema (`tsunamisph schema`, built from the Rust",
            f"types in `crates/tsph-run/src/case.rs`) by `{COMMAND}`;",
            "do not edit by hand (tests/run/test_case_reference.py checks it for drift).",
            "",
            "A case is a TOML file run with `tsunamisph run CASE.toml --out DIR`. Unknown keys are",
            "errors, enumerations are written as strings. Vectors have as many components as",
            "the case has dimensions: `[x, z]` in 2D (the x-z plane, z up), `[x, y, z]` in 3D.",
            "Units are SI; `-` is dimensionless. Examples: `cases/*.toml`; the output files:",
            "docs/formats.md.",
            "",
            "## Top level",
            "",
            s.get("description", ""),
            "",
        ]
        self.key_table(
            s, lines, first=("name", "dimension", "spacing", "end_time", "output_interval")
        )
        props: dict[str, Schema] = s.get("properties", {})
        required = set(s.get("required", []))
        keys = sorted(props, key=lambda k: (k not in required, k))
        for key in keys:
            section = self.section_of(key, props[key])
            if section is None:
                continue
            prop = props[key]
            name = self.ref_name(prop) or self.ref_name(prop["items"])
            d = self.defs[name]
            lines += [f"## {section}", ""]
            if prop.get("description"):
                lines += [prose(prop["description"]), ""]
            if d.get("description") and d.get("description") != prop.get("description"):
                lines += [prose(d["description"]), ""]
            if section.startswith("[["):
                lines += [f"Repeat `{section}` once per item; it may be absent (none).", ""]
            elif self.nullable(prop):
                lines += ["The section is optional (absent by default).", ""]
            elif key not in required:
                lines += ["The whole section is optional; every key has a default.", ""]
            if "oneOf" in d:
                tags = [v for v in d["oneOf"] if "type" in v.get("properties", {})]
                lines += [
                    "The key `type` selects the kind: "
                    + ", ".join(f'`"{v["properties"]["type"]["enum"][0]}"`' for v in tags)
                    + ".",
                    "",
                ]
                for variant in d["oneOf"]:
                    tag = variant.get("properties", {}).get("type", {}).get("enum", ["?"])[0]
                    lines += [f'### {section} with type = "{tag}"', ""]
                    if variant.get("description"):
                        lines += [prose(variant["description"]), ""]
                    self.key_table(variant, lines, first=("type", "name"))
            else:
                self.key_table(d, lines, first=("name", "min", "max"), parent=key)
                self.subsections(key, d, lines)
        enums = sorted(n for n in self.defs if self.is_enum(n))
        if enums:
            lines += ["## Enumerations", ""]
        for name in enums:
            d = self.defs[name]
            lines += [f"### {name}", ""]
            if d.get("description"):
                lines += [prose(d["description"]), ""]
            lines += ["| value | meaning |", "| --- | --- |"]
            for value, description in self.enum_values(d):
                lines.append(f'| `"{value}"` | {cell(description) or "-"} |')
            lines.append("")
        return "\n".join(lines).rstrip("\n") + "\n"


def anchor(title: str) -> str:
    """GitHub's heading anchor: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[^\w\- ]", "", title.lower())
    return text.replace(" ", "-")


def render(schema: Schema) -> str:
    return Renderer(schema).render()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is stale")
    parser.add_argument("--schema", type=Path, help="render this schema JSON file instead")
    parser.add_argument("--out", type=Path, default=OUTPUT, help=f"default: {OUTPUT}")
    args = parser.parse_args(argv)
    schema = json.loads(args.schema.read_text()) if args.schema else load_schema()
    text = render(schema)
    if args.check:
        if not args.out.is_file() or args.out.read_text() != text:
            print(f"{args.out} is out of date; regenerate it with: {COMMAND}", file=sys.stderr)
            return 1
        return 0
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
