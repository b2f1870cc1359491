"""Fixtures of the render tests: synthetic run folders (see render_fixtures.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("pyvista")
pytest.importorskip("pysplashsurf")

from render_fixtures import build_tank_run, build_town_model, build_town_run  # noqa: E402


@pytest.fixture(scope="session")
def town_model(tmp_path_factory) -> Path:
    return build_town_model(tmp_path_factory.mktemp("town") / "prepared")


@pytest.fixture()
def town_run(tmp_path, town_model) -> Path:
    """A fresh town run folder (3 snapshots) referencing the prepared model in case.toml."""
    return build_town_run(tmp_path / "run", town_model)


@pytest.fixture()
def tank_run(tmp_path) -> Path:
    return build_tank_run(tmp_path / "tank")
