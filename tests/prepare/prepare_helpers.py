"""Helpers of the prepare tests: where the shared data is, running prepare on a dict."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).parent / "fixtures"


def shared_data() -> Path:
    env = os.environ.get("TSUNAMISPH_SHARED_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


def run(cfg: dict, out: Path, base: Path | None = None, **kw) -> dict:
    """Validate a config dict (paths relative to ``base``) and run prepare into ``out``."""
    from tsunamisph.prepare.config import parse_config
    from tsunamisph.prepare.pipeline import prepare

    config = parse_config(cfg, base=base or REPO)
    return prepare(config, out, **kw)


def flat_config(**over) -> dict:
    """A small flat-ground model in UTM coordinates (no files needed)."""
    cfg = {
        "spacing": 1.0,
        "crs": "EPSG:32756",
        "region": {"crs": "EPSG:32756", "bbox": [500000.0, 6300000.0, 500040.0, 6300030.0]},
        "terrain": {"source": "flat", "elevation": 2.0},
        "output": {"preview": False, "building_files": False},
    }
    cfg.update(over)
    return cfg


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=1, keepdims=True)
