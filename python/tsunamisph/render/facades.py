"""Facade coordinates for procedural building materials in Blender.

Blender's shader draws storeys and windows from two numbers per triangle corner: ``u``, the
distance along the wall (m), and ``v``, the height above the building's base (m), plus the
building's height (windows stop below the roof). No library derives these from a building
STL, so they are computed here: each connected part of ``buildings.stl`` is one building,
its lowest point is its base, and walls are unrolled along their horizontal direction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv

from tsunamisph.render.atomic import atomic_path

ROOF_NORMAL_Z = 0.7  # |n_z| above this: a roof (or floor), not a wall


def facade_arrays(buildings: pv.PolyData) -> dict[str, np.ndarray]:
    """Per-corner arrays of an unindexed triangle soup (3 corners per triangle).

    ``positions`` (3F, 3), ``uv`` (3F, 2) facade coordinates (m), ``height`` (3F,) height of
    the corner's building (m), ``roof`` (3F,) 1 on roofs, 0 on walls.
    """
    import trimesh

    mesh = trimesh.Trimesh(buildings.points, buildings.regular_faces, process=True)
    faces = mesh.faces
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(faces))
    corners = mesh.vertices[faces]  # (F, 3, 3)
    base = np.full(labels.max() + 1, np.inf)
    top = np.full(labels.max() + 1, -np.inf)
    np.minimum.at(base, labels, corners[..., 2].min(axis=1))
    np.maximum.at(top, labels, corners[..., 2].max(axis=1))
    normals = mesh.face_normals
    roof = np.abs(normals[:, 2]) > ROOF_NORMAL_Z
    horizontal = np.linalg.norm(normals[:, :2], axis=1)
    safe = np.where(horizontal > 1e-9, horizontal, 1.0)
    tangent = np.column_stack([-normals[:, 1] / safe, normals[:, 0] / safe])  # along the wall
    u = np.einsum("fcj,fj->fc", corners[..., :2], tangent)
    v = corners[..., 2] - base[labels][:, None]
    # Roofs get plan coordinates (no windows are drawn on them).
    u = np.where(roof[:, None], corners[..., 0], u)
    v = np.where(roof[:, None], corners[..., 1], v)
    return {
        "positions": corners.reshape(-1, 3).astype(np.float32),
        "uv": np.stack([u, v], axis=-1).reshape(-1, 2).astype(np.float32),
        "height": np.repeat(top[labels] - base[labels], 3).astype(np.float32),
        "roof": np.repeat(roof.astype(np.float32), 3),
    }


def write_facades(buildings: pv.PolyData, path: Path) -> Path:
    """Save :func:`facade_arrays` as an ``.npz`` for the Blender script (atomically)."""
    arrays = facade_arrays(buildings)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **arrays)
    return path
