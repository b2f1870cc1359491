"""Mesh checks for the report: watertight, consistent/outward normals, degenerate triangles.

Closed meshes (buildings) are checked with trimesh (edge manifoldness, winding consistency, signed
volume: outward normals give a positive volume). The terrain is an open height-field surface: its
normals must all point up.
"""

from __future__ import annotations

import numpy as np
import trimesh

from tsunamisph.geometry.stl import face_normals


def triangle_areas(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = verts[faces]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def check_terrain(verts: np.ndarray, faces: np.ndarray) -> dict:
    n = face_normals(verts, faces)
    return {
        "triangles": int(len(faces)),
        "degenerate_triangles": int((triangle_areas(verts, faces) < 1e-10).sum()),
        "normals_up": bool((n[:, 2] > 0).all()),
    }


def check_closed(verts: np.ndarray, faces: np.ndarray) -> dict:
    """Watertightness, winding and volume (m^3) of a closed mesh."""
    mesh = trimesh.Trimesh(verts, faces, process=False)
    return {
        "triangles": int(len(faces)),
        "degenerate_triangles": int((triangle_areas(verts, faces) < 1e-10).sum()),
        "watertight": bool(mesh.is_watertight),
        "winding_consistent": bool(mesh.is_winding_consistent),
        "outward_normals": bool(mesh.volume > 0),
        "volume": float(mesh.volume),
    }


def summarise(per_building: list[dict]) -> dict:
    """Counts over all building checks, for report.json."""
    return {
        "buildings": len(per_building),
        "not_watertight": sum(not c["watertight"] for c in per_building),
        "inconsistent_winding": sum(not c["winding_consistent"] for c in per_building),
        "inward_normals": sum(not c["outward_normals"] for c in per_building),
        "degenerate_triangles": sum(c["degenerate_triangles"] for c in per_building),
    }
