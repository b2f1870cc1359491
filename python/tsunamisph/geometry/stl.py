"""Binary STL writer.

Written with numpy rather than ``trimesh.export`` so that the 2-byte per-triangle "attribute
byte count" can carry the body id (``buildings.stl``: the id of the building each triangle belongs
to, as in ``model.json`` ``bodies``); standard readers ignore it. Layout: 80-byte header, uint32
triangle count, then per triangle 12 float32 (normal, 3 vertices) and one uint16.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_DTYPE = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def face_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals of triangles (right-hand rule); zero for degenerate triangles."""
    tri = verts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def write_stl(path: Path, verts: np.ndarray, faces: np.ndarray, attr=None, name: str = "") -> None:
    """Write a binary STL (float32 coordinates; keep model coordinates small)."""
    data = np.zeros(len(faces), dtype=_DTYPE)
    data["normal"] = face_normals(verts, faces)
    data["v"] = verts[faces]
    if attr is not None:
        data["attr"] = np.minimum(np.asarray(attr), 65535)
    header = f"tsunamisph {name}".encode()[:80].ljust(80, b" ")
    with open(path, "wb") as fh:
        fh.write(header)
        fh.write(np.uint32(len(faces)).tobytes())
        fh.write(data.tobytes())


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangles ``(n, 3, 3)``, normals ``(n, 3)`` and attributes of a binary STL we wrote."""
    raw = Path(path).read_bytes()
    n = int(np.frombuffer(raw, "<u4", 1, 80)[0])
    data = np.frombuffer(raw, _DTYPE, n, 84)
    return data["v"].astype(np.float64), data["normal"].astype(np.float64), data["attr"].copy()
