"""``preview.png``: terrain coloured by elevation, buildings, water, rendered offscreen.

PyVista/VTK renders an oblique 3D view offscreen. Where VTK cannot render (no OpenGL/OSMesa on the
machine, or pyvista not installed) a matplotlib plan view is drawn instead, with a warning.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

_MAX_POINTS = 400_000


def _subsample(p: np.ndarray, n: int = _MAX_POINTS) -> np.ndarray:
    if len(p) <= n:
        return p
    return p[np.linspace(0, len(p) - 1, n).astype(np.int64)]


def _render_vtk(path: Path, terrain, buildings, water: np.ndarray, size) -> None:
    if not os.environ.get("DISPLAY"):  # headless: go straight to EGL/OSMesa, not X first
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    pv.OFF_SCREEN = True
    tv, tf = terrain
    surf = pv.PolyData(tv, np.hstack([np.full((len(tf), 1), 3), tf]).ravel())
    surf["elevation (m)"] = tv[:, 2]
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    pl.set_background("white")
    zmin, zmax = float(tv[:, 2].min()), float(tv[:, 2].max())
    pl.add_mesh(
        surf,
        scalars="elevation (m)",
        cmap="terrain",
        clim=(zmin - 1.0, zmax + 1.0) if zmax - zmin < 1.0 else (zmin, zmax),
        smooth_shading=True,
        scalar_bar_args={"title": "elevation (m)", "color": "black"},
    )
    if buildings:
        v = np.vstack([b[0] for b in buildings])
        offs = np.cumsum([0] + [len(b[0]) for b in buildings[:-1]])
        f = np.vstack([b[1] + o for b, o in zip(buildings, offs, strict=True)])
        pl.add_mesh(
            pv.PolyData(v, np.hstack([np.full((len(f), 1), 3), f]).ravel()),
            color="#d9d4c7",
            show_edges=False,
        )
    if len(water):
        pl.add_points(
            _subsample(water),
            color="#1f78d1",
            point_size=3,
            render_points_as_spheres=False,
            opacity=0.8,
        )
    pl.view_vector((-0.5, -1.0, 0.9), viewup=(0, 0, 1))
    pl.reset_camera()
    pl.camera.zoom(1.15)
    pl.screenshot(str(path))
    pl.close()


def _render_matplotlib(path: Path, terrain, buildings, water: np.ndarray, size) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    tv, tf = terrain
    fig, ax = plt.subplots(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    t = ax.tripcolor(tv[:, 0], tv[:, 1], tf, tv[:, 2], cmap="terrain", shading="gouraud")
    fig.colorbar(t, ax=ax, label="elevation (m)")
    polys = []
    for v, f in buildings:
        top = v[:, 2].max()
        polys += [v[tri, :2] for tri in f if np.allclose(v[tri, 2], top)]
    if polys:
        ax.add_collection(PolyCollection(polys, facecolor="#d9d4c7", edgecolor="none"))
    if len(water):
        w = _subsample(water, 100_000)
        ax.scatter(w[:, 0], w[:, 1], s=0.5, c="#1f78d1", alpha=0.3, linewidths=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.savefig(path)
    plt.close(fig)


def render_preview(
    path: Path, terrain, buildings, water: np.ndarray, size, warnings: list[str]
) -> str:
    """Write the preview; returns the renderer used (``vtk`` or ``matplotlib``)."""
    try:
        _render_vtk(path, terrain, buildings, water, size)
        return "vtk"
    except Exception as exc:  # no GL context, missing pyvista, ...: fall back, say so
        warnings.append(f"3D preview unavailable ({type(exc).__name__}: {exc}); drew a plan view")
        _render_matplotlib(path, terrain, buildings, water, size)
        return "matplotlib"
