"""What the command line says about itself: ``--version``, and the message for a missing package
(the requirement and a pip command that works as printed, no console markup lost)."""

from __future__ import annotations

import io
import shlex
import subprocess
import sys
from importlib import metadata

import pytest
from rich.console import Console

from tsunamisph.messages import install_command, missing_module_message, requirement_for, say


def test_version(run_cli):
    r = run_cli("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"tsunamisph {metadata.version('tsunamisph')}")
    # The built extension reports its crate version beside the package's.
    core = pytest.importorskip("tsunamisph._core")
    assert f"(Rust core {core.__version__})" in r.stdout


def test_say_prints_brackets_verbatim():
    out = io.StringIO()
    say(Console(file=out, width=40), "pip install '.[gis,render]' [red]x[/red] " + "y" * 80, "e")
    assert out.getvalue() == "e: pip install '.[gis,render]' [red]x[/red] " + "y" * 80 + "\n"


def test_requirements_of_the_package():
    assert requirement_for("pyproj") == "pyproj>=3.6"
    assert requirement_for("mapbox_earcut") == "mapbox-earcut>=1.0"
    assert requirement_for("PIL.Image") == "pillow>=10.1"
    assert requirement_for("pytest") is None, "an extra's requirement is not a dependency"
    assert requirement_for("bpy") is None
    assert shlex.split(install_command("pyproj")) == [
        sys.executable,
        "-m",
        "pip",
        "install",
        "pyproj>=3.6",
    ]
    assert "pip check" in missing_module_message("render", "somethingelse")


def test_missing_dependency_end_to_end(tmp_path, repo_root):
    """`tsunamisph prepare` with pyproj unimportable: one line naming it and the pip command."""
    code = (
        "import sys; sys.modules['pyproj'] = None\n"
        "from tsunamisph.cli import main\n"
        f"sys.exit(main(['prepare', {str(repo_root / 'cases' / 'prepare_merewether.toml')!r}, "
        f"'--out', {str(tmp_path / 'out')!r}, '--quiet']))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: `tsunamisph prepare` needs the Python package 'pyproj'")
    assert lines[0].endswith(f"{sys.executable} -m pip install 'pyproj>=3.6'")
