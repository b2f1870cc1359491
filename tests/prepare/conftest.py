"""Fixtures of the prepare tests (helpers live in prepare_helpers.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from prepare_helpers import shared_data

sys.path.insert(0, str(Path(__file__).parent / "fixtures"))  # make_gsi_fixtures (GSI plane)


@pytest.fixture(scope="session")
def gis():
    path = shared_data() / "gis"
    if not path.is_dir():
        pytest.skip(f"shared GIS data not found at {path} (set TSUNAMISPH_SHARED_DATA)")
    return path


@pytest.fixture(scope="session")
def load():
    from tsunamisph.model.writer import read_model

    return read_model
