"""Shared fixtures of all test folders: the repository root, a runner of the CLI and the tiny
demo's output (prepared, run, post-processed, rendered, reported)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def run_cli() -> Callable[..., subprocess.CompletedProcess]:
    """``run_cli("run", CASE, "--out", DIR)``: ``python -m tsunamisph ...`` with this interpreter
    (the .venv one), output captured as text. Wide ``COLUMNS`` so that Rich does not wrap
    messages."""

    def run(
        *args: str | Path, cwd: Path | None = None, timeout: float = 120
    ) -> subprocess.CompletedProcess:
        env = {**os.environ, "COLUMNS": "1000"}
        return subprocess.run(
            [sys.executable, "-m", "tsunamisph", *map(str, args)],
            cwd=cwd or ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    return run


@pytest.fixture(scope="session")
def tiny_demo(tmp_path_factory) -> tuple[Path, dict]:
    """``tsunamisph demo --tiny`` run once for the session: (output folder, its result)."""
    pytest.importorskip("tsunamisph._core")
    from tsunamisph.demo import run_demo

    out = tmp_path_factory.mktemp("demo")
    result = run_demo(out, tiny=True, threads=2)
    assert result["status"] == "completed"
    return out, result
