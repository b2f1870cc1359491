"""Bad case files: one clear message naming the field, exit status 2, no traceback, nothing run.

Every bad case is a small edit of cases/dam_break_2d.toml written into tmp_path as case.toml.
"""

from __future__ import annotations

import re

import pytest
from run_helpers import DAM_BREAK, with_sections, write_case

BASE = DAM_BREAK.read_text()
FLUID = '[[fluid]]\nname = "column"\nmin = [0.0, 0.0]\nmax = [0.146, 0.292]\n'
assert FLUID in BASE


def edit(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


# (id, case text, fragments the message must contain after the file name)
BAD_CASES = [
    ("wrong_type", edit("spacing = 0.00365", 'spacing = "a"'), ["spacing", "invalid type"]),
    (
        "negative_spacing",
        edit("spacing = 0.00365", "spacing = -0.01"),
        ["spacing", "positive"],
    ),
    ("unknown_top_level_key", "colour = 1\n" + BASE, ["unknown field `colour`"]),
    (
        "unknown_numerics_key",
        with_sections(BASE, "[numerics]\nkernal = 'cubic_spline'"),
        ["numerics.kernal", "unknown field `kernal`", "line 11"],
    ),
    (
        "overlapping_fluid",
        BASE + '\n[[fluid]]\nname = "second"\nmin = [0.1, 0.1]\nmax = [0.2, 0.2]\n',
        ["fluid[1] (second)", "overlaps fluid[0] (column)"],
    ),
    ("no_fluid", BASE.replace(FLUID, ""), ["fluid: the case has no water"]),
    (
        "fluid_thinner_than_spacing",
        edit("max = [0.146, 0.292]", "max = [0.146, 0.001]"),
        ["fluid[0] (column)", "thinner than one particle spacing"],
    ),
    (
        "probe_outside",
        edit("position = [0.584, 0.01]", "position = [0.9, 0.01]"),
        ["probe[0] (p_right_wall).position", "outside the tank"],
    ),
    ("malformed_toml", edit("dimension = 2", "dimension = = 2"), ["not valid TOML", "line 5"]),
    (
        "wrong_vector_length",
        edit("max = [0.146, 0.292]", "max = [0.146, 0.1, 0.292]"),
        ["fluid[0] (column).max", "has 3 components, a 2D case needs 2"],
    ),
    (
        "unknown_enum_value",
        with_sections(BASE, '[numerics]\nkernel = "gauss"'),
        ["kernel", "unknown variant `gauss`", "cubic_spline", "wendland_c2"],
    ),
    (
        "force_probe_missing_obstacle",
        BASE + '\n[[probe]]\ntype = "force"\nname = "f"\nbody = "pier"\n',
        ["probe[2] (f).body", "no obstacle", "named 'pier'"],
    ),
]
XFAIL_FIELD: dict[str, str] = {}


def one_line(text: str) -> str:
    return " ".join(text.split())


def run_bad(run_cli, tmp_path, text: str):
    case = write_case(tmp_path, text)
    out = tmp_path / "out"
    r = run_cli("run", case, "--out", out, "--spacing", 0.0146, "--t-end", 0.01)
    return r, case, out


@pytest.fixture(scope="module")
def refused(run_cli, tmp_path_factory):
    """Runs each bad case once (the CLI takes seconds to start), shared by the tests below."""
    cache: dict[str, tuple] = {}

    def get(name: str):
        if name not in cache:
            text = next(t for n, t, _ in BAD_CASES if n == name)
            cache[name] = run_bad(run_cli, tmp_path_factory.mktemp(name), text)
        return cache[name]

    return get


def assert_refused(r, case, out) -> str:
    """Exit 2, no traceback, nothing run; returns the message after 'error: <file>: '."""
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr, r.stderr
    assert not (out / "summary.json").exists()
    assert not (out / "snapshots").exists()
    assert not (out / "case.toml").exists()
    text = one_line(r.stderr)
    prefix = f"error: {case}: "
    assert prefix in text, text
    return text.split(prefix, 1)[1]


@pytest.mark.parametrize(
    ("name", "fragments"),
    [
        pytest.param(
            name,
            fragments,
            id=name,
            marks=[pytest.mark.xfail(strict=True, reason=XFAIL_FIELD[name])]
            if name in XFAIL_FIELD
            else [],
        )
        for name, _, fragments in BAD_CASES
    ],
)
def test_bad_case_names_the_field(refused, name, fragments):
    r, case, out = refused(name)
    message = assert_refused(r, case, out)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


@pytest.mark.parametrize("name", [n for n, _, _ in BAD_CASES])
def test_bad_case_is_refused_before_running(refused, name):
    """Whatever the message, the refusal itself works for every bad case (also the xfailed
    ones above): exit 2, one error line, no traceback, no output folder content."""
    r, case, out = refused(name)
    message = assert_refused(r, case, out)
    assert message.count("error:") == 0
    if name == "malformed_toml" or name in XFAIL_FIELD:
        assert re.search(r"\(line \d+\)", message), message


def test_missing_case_file(run_cli, tmp_path):
    case = tmp_path / "nowhere.toml"
    out = tmp_path / "out"
    r = run_cli("run", case, "--out", out)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert f"error: {case}: the case file does not exist" in one_line(r.stderr)
    assert not out.exists()


def test_override_making_the_fluid_empty(run_cli, tmp_path):
    out = tmp_path / "out"
    r = run_cli("run", DAM_BREAK, "--out", out, "--spacing", 0.5)
    message = assert_refused(r, DAM_BREAK, out)
    assert "fluid[0] (column): is thinner than one particle spacing" in message
    assert "after the --spacing/--t-end overrides" in message


def test_python_api_raises_input_error(tmp_path):
    from tsunamisph.errors import InputError
    from tsunamisph.run import load_case, run

    case = write_case(tmp_path, edit("spacing = 0.00365", "spacing = -0.01"))
    with pytest.raises(InputError) as info:
        run(case, tmp_path / "out")
    assert info.value.field == "spacing"
    assert info.value.file == str(case)
    assert not (tmp_path / "out").exists()
    with pytest.raises(InputError, match="spacing"):
        load_case(case)
    with pytest.raises(InputError, match="does not exist"):
        load_case(tmp_path / "missing.toml")


def test_fix_hint_keeps_brackets(refused):
    r, case, out = refused("wrong_vector_length")
    message = assert_refused(r, case, out)
    assert "(fix: write it as [x, z])" in message


def test_refusal_prints_only_the_error(refused):
    r, _, _ = refused("negative_spacing")
    assert r.returncode == 2
    assert r.stderr.strip().startswith("error:"), r.stderr
