"""Free-surface reconstruction with splashsurf (pysplashsurf) and the mesh files it yields.

Only the fluid particles (``kind == 0``) are surfaced. Lengths given to splashsurf are in
multiples of the particle radius, ``r = spacing / 2`` (the convention of the splashsurf CLI).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import meshio
import numpy as np
import pyvista as pv

from tsunamisph.render.atomic import atomic_path


@dataclass(frozen=True)
class SurfaceSettings:
    """splashsurf parameters. ``radius`` in m; the other lengths in particle radii."""

    radius: float
    smoothing_length: float = 2.0
    cube_size: float = 1.0
    iso_surface_threshold: float = 0.6
    smoothing_iters: int = 10
    rest_density: float = 1000.0


def reconstruct_surface(
    points: np.ndarray, settings: SurfaceSettings, attributes: dict[str, np.ndarray] | None = None
) -> pv.PolyData:
    """Triangle mesh of the free surface of ``points`` (N, 3), attributes interpolated on it.

    ``attributes`` (for example ``pressure`` (N,), ``velocity`` (N, 3)) are SPH-interpolated
    onto the mesh vertices by splashsurf and come back as point arrays. An empty mesh is
    returned for fewer than four particles.
    """
    import pysplashsurf

    if len(points) < 4:
        return pv.PolyData()
    # pysplashsurf reads the raw buffer: a strided view (a column slice) would be misread.
    particles = np.ascontiguousarray(points, dtype=np.float64)
    interpolate = {
        name: np.ascontiguousarray(values, dtype=np.float64)
        for name, values in (attributes or {}).items()
    }
    mesh_with_data, _ = pysplashsurf.reconstruction_pipeline(
        particles,
        attributes_to_interpolate=interpolate or None,
        particle_radius=settings.radius,
        rest_density=settings.rest_density,
        smoothing_length=settings.smoothing_length,
        cube_size=settings.cube_size,
        iso_surface_threshold=settings.iso_surface_threshold,
        mesh_smoothing_iters=settings.smoothing_iters or None,
        mesh_smoothing_weights=True,
        mesh_cleanup=True,
        compute_normals=False,
    )
    vertices = np.asarray(mesh_with_data.mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh_with_data.mesh.triangles, dtype=np.int64)
    if len(triangles) == 0:
        return pv.PolyData()
    faces = np.column_stack([np.full(len(triangles), 3), triangles]).ravel()
    mesh = pv.PolyData(vertices, faces)
    for name, values in mesh_with_data.point_attributes.items():
        if name in interpolate:
            mesh.point_data[name] = np.asarray(values)
    return mesh


def write_stl(mesh: pv.PolyData, path: Path) -> Path:
    """Binary STL (what the reference system saved), atomically."""
    with atomic_path(path) as tmp:
        mesh.save(tmp, binary=True)
    return path


def write_ply(mesh: pv.PolyData, path: Path) -> Path:
    """Binary PLY with the interpolated point arrays (meshio keeps arbitrary vertex data).

    PLY vertex properties are scalars, so a vector array ``velocity`` is written as
    ``velocity_x``, ``velocity_y``, ``velocity_z``.
    """
    cells = [("triangle", mesh.regular_faces.astype(np.int32))] if mesh.n_cells else []
    point_data: dict[str, np.ndarray] = {}
    for name in mesh.point_data:
        values = np.asarray(mesh.point_data[name], dtype=np.float64)
        if values.ndim == 1:
            point_data[name] = values
        elif name != "Normals":
            for axis, suffix in enumerate("xyz"[: values.shape[1]]):
                point_data[f"{name}_{suffix}"] = np.ascontiguousarray(values[:, axis])
    with atomic_path(path) as tmp:
        meshio.write(
            tmp,
            meshio.Mesh(np.asarray(mesh.points), cells, point_data=point_data),
            file_format="ply",
            binary=True,
        )
    return path


def is_watertight(mesh: pv.PolyData) -> bool:
    """True when every edge of the triangle mesh is shared by exactly two triangles."""
    import trimesh

    if mesh.n_cells == 0:
        return False
    return bool(trimesh.Trimesh(mesh.points, mesh.regular_faces, process=True).is_watertight)
