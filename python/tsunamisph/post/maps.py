"""PNG maps of the hazard grids over the terrain: colour bar, building outlines and a scale bar
(matplotlib).

Axes are easting/northing of the model CRS (m), or x/y of the laboratory frame (m) for a local
model. Under the hazard layer lies a grey hillshade of
the run's ground grid (``RunInputs.ground``, the terrain under every land cell), so cells never
wet (maximum depth at or below the arrival threshold) show the terrain; cells outside the data
are left white.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LightSource  # noqa: E402

from tsunamisph.post.rasters import PRODUCTS, inundated, products  # noqa: E402
from tsunamisph.post.runfolder import RunInputs  # noqa: E402

CMAPS = {
    "max_depth": "Blues",
    "max_speed": "viridis",
    "max_momentum_flux": "magma_r",
    "arrival_time": "plasma",
    "inundated": "Blues",
    "max_depth_raw": "Blues",
    "max_momentum_flux_raw": "magma_r",
}


def _rings(geom: dict) -> list[np.ndarray]:
    polys = geom["coordinates"] if geom["type"] == "MultiPolygon" else [geom["coordinates"]]
    return [np.asarray(ring) for poly in polys for ring in poly]


def footprints(model_dir: Path) -> list[dict]:
    path = model_dir / "model" / "buildings.geojson"
    if not path.is_file():
        return []
    return json.loads(path.read_text())["features"]


def _nice(length: float) -> float:
    """The largest 1/2/5 x 10^k not above ``length``."""
    k = 10 ** math.floor(math.log10(length))
    return max(m * k for m in (1, 2, 5) if m * k <= length)


def scale_bar(ax, extent: tuple[float, float, float, float]) -> float:
    """Draw a scale bar of a round length (about a fifth of the width) at the lower left."""
    x0, x1, y0, y1 = extent
    length = _nice(0.2 * (x1 - x0))
    bx, by = x0 + 0.05 * (x1 - x0), y0 + 0.06 * (y1 - y0)
    ax.plot([bx, bx + length], [by, by], color="black", linewidth=3, solid_capstyle="butt")
    label = f"{length:g} m" if length < 1000 else f"{length / 1000:g} km"
    ax.text(bx + length / 2, by + 0.02 * (y1 - y0), label, ha="center", va="bottom", fontsize=8)
    return length


def hillshade(ground: np.ndarray, cell: float) -> np.ndarray:
    """Grey hillshade in [0, 1] of a (ny, nx) elevation grid (row 0 at the south edge), lit from
    the north-west at 45 degrees (matplotlib's LightSource); NaN where the ground is NaN."""
    z = np.asarray(ground, dtype=float)
    ok = np.isfinite(z)
    if not ok.any():
        return np.full(z.shape, np.nan)
    # Holes take their nearest valid value (no false cliffs at their edges); LightSource reads
    # row 0 as the top (north): flip in and out of it.
    from scipy.ndimage import distance_transform_edt

    nearest = distance_transform_edt(~ok, return_distances=False, return_indices=True)
    filled = np.flipud(z[tuple(nearest)])
    shade = np.flipud(LightSource(azdeg=315, altdeg=45).hillshade(filled, dx=cell, dy=cell))
    return np.where(ok, shade, np.nan)


def axis_labels(inp: RunInputs) -> tuple[str, str]:
    """The x and y axis labels: the model CRS's easting/northing, or the local frame's x/y."""
    if inp.local:
        return "x (m, local frame)", "y (m, local frame)"
    return f"easting ({inp.crs}) (m)", "northing (m)"


def write_map(path: Path, inp: RunInputs, name: str, features: list[dict]) -> None:
    g = inp.land
    e0, n0, _ = inp.origin
    x0, y0 = g.origin[0] + e0, g.origin[1] + n0
    extent = (x0, x0 + g.nx * g.cell_size, y0, y0 + g.ny * g.cell_size)
    # Cells never wet show the terrain: by the raw depth on the raw maps, else the filtered one.
    wet = inp.grids["max_depth_raw" if name.endswith("_raw") else "max_depth"] > inp.threshold
    if name == "inundated":
        data = np.where(inundated(inp) == 1, 1.0, np.nan)
    else:
        data = np.where(wet, inp.grids[name], np.nan)
    desc, unit = PRODUCTS[name]
    aspect = (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9)
    fig, ax = plt.subplots(figsize=(8, max(3.0, min(10.0, 8 * aspect)) + 0.6), dpi=120)
    finite = data[np.isfinite(data)]
    vmax = float(finite.max()) if finite.size else 1.0
    vmin = float(finite.min()) if (finite.size and name == "arrival_time") else 0.0
    # The terrain under everything, light grey so the hazard colours stay readable.
    ax.imshow(
        0.55 + 0.4 * hillshade(inp.ground, g.cell_size),
        origin="lower",
        extent=extent,
        cmap="gray",
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
    )
    im = ax.imshow(
        data,
        origin="lower",
        extent=extent,
        cmap=CMAPS[name],
        vmin=vmin,
        vmax=vmax if vmax > vmin else vmin + 1.0,
        interpolation="nearest",
    )
    for f in features:
        for ring in _rings(f["geometry"]):
            ax.plot(ring[:, 0], ring[:, 1], color="black", linewidth=0.6)
    scale_bar(ax, extent)
    if name != "inundated":
        cb = fig.colorbar(im, ax=ax, shrink=0.8)
        cb.set_label(f"{desc} ({unit})" if unit else desc)
    ax.set_title(f"{desc}" + (f" (> {inp.threshold:g} m)" if name == "inundated" else ""))
    xlabel, ylabel = axis_labels(inp)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)


def write_maps(inp: RunInputs, out: Path) -> dict[str, Path]:
    features = footprints(inp.model_dir)
    paths = {}
    for name in products(inp):
        paths[name] = out / f"{name}.png"
        write_map(paths[name], inp, name, features)
    return paths
