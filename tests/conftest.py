"""Shared fixtures of all test folders: the repository root and a runner of the CLI."""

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
