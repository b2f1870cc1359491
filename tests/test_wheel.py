"""The package as a user installs it: a wheel built by ``maturin build --release``, installed with
its dependencies into a fresh virtual environment, runs ``tsunamisph demo --tiny`` (prepare, run,
post, render, report) outside the source tree.

Slow (a release build and a pip install of the dependencies): not in the default suite; run it
with ``.venv/bin/python -m pytest -m slow tests/test_wheel.py`` (scripts/validate.sh runs it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def _run(cmd: list[str], cwd: Path, timeout: float, env: dict | None = None) -> str:
    r = subprocess.run(
        cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env, check=False
    )
    assert r.returncode == 0, f"{' '.join(cmd)}\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}"
    return r.stdout


def test_wheel_installs_and_runs_the_demo(repo_root: Path, tmp_path: Path) -> None:
    bin_dir = Path(sys.executable).parent
    _run(["bash", "scripts/vendor-js.sh"], repo_root, 600)
    wheels = tmp_path / "wheels"
    _run([str(bin_dir / "maturin"), "build", "--release", "--out", str(wheels)], repo_root, 3600)
    (wheel,) = wheels.glob("tsunamisph-*.whl")

    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "-q", str(wheel)], tmp_path, 3600)

    # Outside the repository, with a clean environment: only the installed package counts.
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["COLUMNS"] = "1000"
    cli = str(env_dir / "bin" / "tsunamisph")
    assert _run([cli, "--version"], tmp_path, 60, env).startswith("tsunamisph 0.1.0")
    out = tmp_path / "demo"
    stdout = _run([cli, "demo", "--tiny", "--out", str(out)], tmp_path, 900, env)
    where = _run([str(python), "-c", "import tsunamisph; print(tsunamisph.__file__)"], tmp_path, 60)
    assert str(env_dir) in where, "the wheel's package, not the source tree"

    summary = json.loads((out / "run" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert (out / "run" / "post" / "max_depth.tif").is_file()
    assert list((out / "run" / "render" / "contour").rglob("*.png"))
    assert list((out / "run" / "render" / "scene").glob("*.glb"))
    report = out / "run" / "report.html"
    assert str(report) in stdout
    text = report.read_text()
    assert "TSPH_THREE" in text, "the wheel carries the three.js bundle"
    assert 'data-missing="scene"' not in text
