"""docs/case-reference.md is generated from the case schema; it must not drift from the code."""

from __future__ import annotations

import importlib.util
import json
import sys

import pytest

FIX = ".venv/bin/python scripts/gen_case_reference.py"


@pytest.fixture(scope="module")
def gen(repo_root):
    path = repo_root / "scripts" / "gen_case_reference.py"
    spec = importlib.util.spec_from_file_location("gen_case_reference", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def schema(run_cli):
    r = run_cli("schema")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_case_reference_is_up_to_date(repo_root, gen, schema):
    doc = repo_root / "docs" / "case-reference.md"
    assert doc.is_file(), f"docs/case-reference.md is missing; generate it with: {FIX}"
    expected = gen.render(schema)
    assert doc.read_text() == expected, (
        f"docs/case-reference.md differs from the case schema (`tsunamisph schema`); "
        f"regenerate it with: {FIX}"
    )


def test_reference_lists_every_key_and_enum_value(gen, schema):
    text = gen.render(schema)
    defs = schema["definitions"]
    objects = [schema, *defs.values()]
    for variant in defs["Probe"]["oneOf"]:
        objects.append(variant)
    for node in objects:
        for key in node.get("properties", {}):
            assert f"| `{key}` |" in text, f"key {key} missing from the reference"
    for node in defs.values():
        for value, _ in gen.Renderer.enum_values(node):
            assert f'`"{value}"`' in text, f"enum value {value} missing from the reference"
    for section in ("[tank]", "[[fluid]]", "[numerics]", "[physics]", "[run]", "[[probe]]"):
        assert f"## {section}" in text


def test_reference_shows_defaults_and_units(gen, schema):
    text = gen.render(schema)
    rows = {
        line.split("|")[1].strip(): line for line in text.splitlines() if line.startswith("| `")
    }
    assert "**required**" in rows["`spacing`"] and "| m |" in rows["`spacing`"]
    assert "`9.81`" in rows["`gravity`"] and "m/s^2" in rows["`gravity`"]
    assert '`"cubic_spline"`' in rows["`kernel`"] and "wendland_c2" in rows["`kernel`"]
    default = schema["definitions"]["Numerics"]["properties"]["force_number"]["default"]
    assert f"`{json.dumps(default)}`" in rows["`force_number`"]
