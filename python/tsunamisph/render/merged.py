"""The merged scene of one snapshot: water surface + terrain + buildings in one glTF binary.

glTF (``.glb``) keeps the parts as named, coloured nodes that Blender, CAD viewers and web
viewers open directly; the separate STL files stay beside it for CAD tools that want STL.
glTF is y-up, model coordinates are z-up: the scene root carries the rotation between them,
so importers (Blender's glTF importer converts y-up back to z-up) show the town upright.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv

from tsunamisph.render.atomic import atomic_path
from tsunamisph.render.scene import StaticScene
from tsunamisph.render.surface import SurfaceSettings, reconstruct_surface, write_stl

#: z-up (model) to y-up (glTF): (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
#: RGBA base colours of the parts (linear 0..1); the water is translucent.
PART_COLOURS = {
    "water": (0.10, 0.35, 0.65, 0.65),
    "terrain": (0.55, 0.50, 0.40, 1.0),
    "buildings": (0.85, 0.84, 0.80, 1.0),
    "walls": (0.55, 0.55, 0.55, 1.0),
}


def static_meshes(
    scene: StaticScene, settings: SurfaceSettings, surface_dir: Path
) -> dict[str, pv.PolyData]:
    """Terrain and buildings, or (without STL) a surface around the wall particles.

    The wall surface is reconstructed once with splashsurf, like the water, and saved as
    ``surface/walls.stl`` so that box-tank scenes can be opened in Blender or CAD too.
    """
    parts: dict[str, pv.PolyData] = {}
    if scene.terrain is not None:
        parts["terrain"] = scene.terrain
    if scene.buildings is not None:
        parts["buildings"] = scene.buildings
    if not parts and len(scene.wall_points) >= 4:
        walls = reconstruct_surface(scene.wall_points, settings)
        if walls.n_cells:
            write_stl(walls, surface_dir / "walls.stl")
            parts["walls"] = walls
    return parts


def write_merged_scene(path: Path, water: pv.PolyData, static: dict[str, pv.PolyData]) -> Path:
    """Write ``water`` and the ``static`` parts as one ``.glb`` (atomically)."""
    import trimesh

    root = trimesh.Scene()
    for name, mesh in {"water": water, **static}.items():
        if mesh.n_cells == 0:
            continue
        tri = mesh.triangulate() if not mesh.is_all_triangles else mesh
        colour = PART_COLOURS[name]
        material = trimesh.visual.material.PBRMaterial(
            name=name,
            baseColorFactor=[int(round(255 * c)) for c in colour],
            metallicFactor=0.0,
            roughnessFactor=0.1 if name == "water" else 0.9,
            alphaMode="BLEND" if colour[3] < 1.0 else "OPAQUE",
            doubleSided=True,
        )
        geometry = trimesh.Trimesh(
            np.asarray(tri.points),
            tri.regular_faces,
            process=False,
            visual=trimesh.visual.TextureVisuals(material=material),
        )
        root.add_geometry(geometry, node_name=name, geom_name=name, transform=Z_UP_TO_Y_UP)
    with atomic_path(path) as tmp:
        root.export(tmp, file_type="glb")
    return path
