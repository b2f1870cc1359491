"""Writers of the analysis model (docs/formats.md, "prepare output").

``model/model.json`` plus ``model/boundary/{position,surface_point,normal,body}.npy`` and
``model/fluid/{position,velocity}.npy``: little-endian ``.npy`` arrays (float64, body int32).
The caller writes into a temporary folder that is renamed into place at the end.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tsunamisph.model.particles import Boundary, Fluid

FORMAT = "tsunamisph-model"
VERSION = 1


def _save(path: Path, array: np.ndarray, dtype: str) -> None:
    np.save(path, np.ascontiguousarray(array, dtype=np.dtype(dtype)))


def write_model(folder: Path, description: dict, boundary: Boundary, fluid: Fluid) -> Path:
    """Write the particle model below ``folder`` (``folder/model``); returns its path."""
    model = folder / "model"
    (model / "boundary").mkdir(parents=True, exist_ok=True)
    (model / "fluid").mkdir(parents=True, exist_ok=True)
    _save(model / "boundary" / "position.npy", boundary.position, "<f8")
    _save(model / "boundary" / "surface_point.npy", boundary.surface_point, "<f8")
    _save(model / "boundary" / "normal.npy", boundary.normal, "<f8")
    _save(model / "boundary" / "body.npy", boundary.body, "<i4")
    _save(model / "fluid" / "position.npy", fluid.position, "<f8")
    _save(model / "fluid" / "velocity.npy", fluid.velocity, "<f8")
    doc = {
        "format": FORMAT,
        "version": VERSION,
        **description,
        "n_boundary": len(boundary),
        "n_fluid": len(fluid),
    }
    (model / "model.json").write_text(json.dumps(doc, indent=2) + "\n")
    return model


def read_model(folder: Path) -> tuple[dict, Boundary, Fluid]:
    """Read a model written by :func:`write_model` (``folder`` is the prepare output)."""
    model = Path(folder) / "model"
    doc = json.loads((model / "model.json").read_text())
    b = Boundary(
        *(
            np.load(model / "boundary" / f"{n}.npy")
            for n in ("position", "surface_point", "normal", "body")
        )
    )
    pos = np.load(model / "fluid" / "position.npy")
    fl = Fluid(pos, np.load(model / "fluid" / "velocity.npy"), np.zeros(len(pos), np.int32))
    return doc, b, fl


def write_land_grid(model: Path, z: np.ndarray, x0: float, y0: float, res: float) -> None:
    """The land grid the solver's hazard maxima live on (docs/formats.md): ``land_grid.json``
    and ``ground.npy``.

    The cells are the pixels of ``terrain.tif``: cell ``(i, j)`` is centred on the DEM node
    ``(x0 + i res, y0 + j res)`` (model coordinates), so cell (0, 0) has its lower-left corner at
    ``(x0 - res/2, y0 - res/2)``. ``ground.npy`` is ``z`` as (ny, nx) float64, row j from the
    south, NaN outside the data.
    """
    ny, nx = z.shape
    doc = {
        "format": "tsunamisph-land-grid",
        "version": 1,
        "origin": [x0 - res / 2, y0 - res / 2],
        "cell_size": res,
        "nx": int(nx),
        "ny": int(ny),
    }
    (model / "land_grid.json").write_text(json.dumps(doc, indent=2) + "\n")
    _save(model / "ground.npy", z, "<f8")
