"""Free-surface meshes: closed where the fluid is, the fluid's volume, attributes carried."""

from __future__ import annotations

import json

import meshio
import numpy as np
import pytest
import trimesh
from render_helpers import run_cli

from tsunamisph.render.runfolder import load_snapshot, open_run_folder
from tsunamisph.render.spacing import estimate_spacing, particle_spacing
from tsunamisph.render.surface import SurfaceSettings, reconstruct_surface


def test_meshes_are_closed_and_enclose_the_fluid(town_run, monkeypatch):
    assert run_cli(f"{town_run} --what surface,scene --size 320x180", monkeypatch) == 0
    out = town_run / "render"
    run = open_run_folder(town_run)
    for ref in run.snapshots:
        snap = load_snapshot(ref)
        fluid = snap.points[snap.fluid]
        mesh = trimesh.load(out / "surface" / f"{ref.stem}.stl")
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.volume == pytest.approx(len(fluid) * 1.0**3, rel=0.08)
        low, high = fluid.min(axis=0) - 0.5, fluid.max(axis=0) + 0.5
        assert np.all(mesh.bounds[0] > low - 0.3) and np.all(mesh.bounds[1] < high + 0.3)
        assert np.all(mesh.bounds[0] < low + 0.3) and np.all(mesh.bounds[1] > high - 0.3)

        ply = meshio.read(out / "surface" / f"{ref.stem}.ply")
        assert len(ply.points) == len(mesh.vertices)
        pressure = ply.point_data["pressure"]
        assert pressure.min() > -1.0 and pressure.max() < snap.pressure.max()
        assert {"velocity_x", "velocity_y", "velocity_z"} <= set(ply.point_data)
        assert np.allclose(ply.point_data["velocity_x"], 2.0, atol=0.05)

        glb = trimesh.load(out / "scene" / f"{ref.stem}.glb")
        assert set(glb.geometry) == {"water", "terrain", "buildings"}
        # glTF is y-up: the scene's water has the STL's heights as y and its -y as z.
        parts = {g.metadata.get("name", ""): g for g in glb.dump(concatenate=False)}
        gl_low, gl_high = parts["water"].bounds
        assert np.allclose([gl_low[0], gl_high[0]], mesh.bounds[:, 0], atol=1e-6)
        assert np.allclose([gl_low[1], gl_high[1]], mesh.bounds[:, 2], atol=1e-6)
        assert np.allclose([-gl_high[2], -gl_low[2]], mesh.bounds[:, 1], atol=1e-6)
    manifest = json.loads((out / "render.json").read_text())
    assert len(manifest["files"]["surface"]) == 6 and len(manifest["files"]["scene"]) == 3


def test_tank_walls_get_a_surface_too(tank_run, monkeypatch):
    assert run_cli(f"{tank_run} --what surface,scene", monkeypatch) == 0
    walls = trimesh.load(tank_run / "render" / "surface" / "walls.stl")
    assert walls.bounds[1][0] > 1.9 and walls.bounds[1][2] > 0.55
    water = trimesh.load(tank_run / "render" / "surface" / "snap_000000.stl")
    assert water.is_watertight
    assert water.volume == pytest.approx(0.5 * 1.0 * 0.4, rel=0.1)
    glb = trimesh.load(tank_run / "render" / "scene" / "snap_000000.glb")
    assert set(glb.geometry) == {"water", "walls"}


def test_two_separate_blobs_give_two_closed_shells():
    dx = 0.1
    axis = np.arange(0.05, 0.5, dx)
    block = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    points = np.concatenate([block, block + [2.0, 0, 0]])
    mesh = reconstruct_surface(points, SurfaceSettings(radius=dx / 2))
    tri = trimesh.Trimesh(mesh.points, mesh.regular_faces)
    assert tri.is_watertight
    assert len(tri.split(only_watertight=True)) == 2


def test_spacing_comes_from_case_then_model_then_particles(town_run, tank_run, town_model):
    run = open_run_folder(town_run)
    assert particle_spacing(run, town_model, np.zeros((0, 3))).source.endswith("case.toml")
    tank = open_run_folder(tank_run)
    snap = load_snapshot(tank.snapshots[0])
    estimated = particle_spacing(tank, None, snap.points[snap.fluid])
    assert estimated.value == pytest.approx(0.05, rel=1e-6)
    assert particle_spacing(tank, town_model, snap.points).value == 1.0  # model.json
    assert particle_spacing(tank, None, snap.points, 0.2).value == 0.2
    assert estimate_spacing(np.array([[0, 0, 0], [0, 0, 0.3], [0, 0, 0.6]])) == pytest.approx(0.3)
