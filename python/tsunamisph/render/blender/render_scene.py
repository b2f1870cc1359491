"""Render a tsunamisph Blender job with Cycles. Runs in the bpy interpreter:

    .venv-blender/bin/python render_scene.py JOB.json

The job (written by ``tsunamisph.render.photoreal``) names the static meshes (terrain STL,
building facade arrays ``.npz``, wall STL), the look (water, facades, sun), the quality and one
entry per frame (water PLY, camera pose, output PNG). The static scene is built once; per
frame only the water mesh and the camera change. Prints ``TSUNAMISPH_FRAME i n path`` after
each frame. Self-contained: only the standard library, numpy and bpy are available here.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix, Vector

SKY_TYPES = ("MULTIPLE_SCATTERING", "SINGLE_SCATTERING", "NISHITA", "HOSEK_WILKIE")


def reset_scene() -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def setup_render(scene: bpy.types.Scene, quality: dict) -> None:
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = int(quality["samples"])
    scene.cycles.use_adaptive_sampling = True
    scene.cycles.use_denoising = bool(quality["denoise"])
    # Light paths: enough transmission bounces to see through the water's two surfaces.
    scene.cycles.max_bounces = 8
    scene.cycles.transmission_bounces = 8
    scene.cycles.transparent_max_bounces = 8
    scene.render.use_persistent_data = True  # keep the static BVH between frames
    scene.render.resolution_x = int(quality["width"])
    scene.render.resolution_y = int(quality["height"])
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard" if quality.get("standard_view") else "AgX"
    scene.view_settings.look = "AgX - Punchy" if not quality.get("standard_view") else "None"


def node_material(name: str) -> tuple[bpy.types.Material, bpy.types.NodeTree]:
    material = bpy.data.materials.new(name)
    material.use_nodes = True
    return material, material.node_tree


def setup_world(scene: bpy.types.Scene, sun: dict, diagonal: float) -> None:
    world = bpy.data.worlds.new("sky")
    world.use_nodes = True
    scene.world = world
    nodes, links = world.node_tree.nodes, world.node_tree.links
    sky = nodes.new("ShaderNodeTexSky")
    available = {e.identifier for e in sky.bl_rna.properties["sky_type"].enum_items}
    sky.sky_type = next(t for t in SKY_TYPES if t in available)
    elevation, azimuth = math.radians(sun["elevation_deg"]), math.radians(sun["azimuth_deg"])
    if hasattr(sky, "sun_elevation"):
        sky.sun_elevation = elevation
        sky.sun_rotation = azimuth
    if hasattr(sky, "sun_disc"):
        sky.sun_disc = False  # the sun lamp below lights the scene; the disc would double it
    background = nodes["Background"]
    background.inputs["Strength"].default_value = float(sun.get("sky_strength", 0.1))
    links.new(sky.outputs["Color"], background.inputs["Color"])
    # Camera rays see a plain hazy sky (also below the horizon, where the sky model is black);
    # all other rays are lit by the physical sky.
    haze = nodes.new("ShaderNodeBackground")
    haze.inputs["Color"].default_value = (0.62, 0.74, 0.86, 1.0)
    haze.inputs["Strength"].default_value = 1.0
    path = nodes.new("ShaderNodeLightPath")
    mix = nodes.new("ShaderNodeMixShader")
    links.new(path.outputs["Is Camera Ray"], mix.inputs["Fac"])
    links.new(background.outputs["Background"], mix.inputs[1])
    links.new(haze.outputs["Background"], mix.inputs[2])
    links.new(mix.outputs["Shader"], nodes["World Output"].inputs["Surface"])
    lamp = bpy.data.lights.new("sun", type="SUN")
    lamp.energy = float(sun["strength"])
    lamp.angle = math.radians(1.0)
    obj = bpy.data.objects.new("sun", lamp)
    direction = Vector(
        (
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        )
    )
    obj.rotation_euler = direction.to_track_quat("Z", "Y").to_euler()
    scene.collection.objects.link(obj)


def terrain_material() -> bpy.types.Material:
    material, tree = node_material("terrain")
    nodes, links = tree.nodes, tree.links
    bsdf = nodes["Principled BSDF"]
    coords = nodes.new("ShaderNodeTexCoord")
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 0.08
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.23, 0.26, 0.12, 1.0)  # grass
    ramp.color_ramp.elements[1].color = (0.42, 0.36, 0.26, 1.0)  # soil
    links.new(coords.outputs["Object"], noise.inputs["Vector"])
    links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.95
    return material


def water_material(look: dict) -> bpy.types.Material:
    """Clear water: full transmission with IOR 1.33, absorption inside, a wave bump on top."""
    material, tree = node_material("water")
    nodes, links = tree.nodes, tree.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.85, 0.95, 1.0, 1.0)
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["IOR"].default_value = float(look["ior"])
    bsdf.inputs["Roughness"].default_value = float(look["roughness"])
    coords = nodes.new("ShaderNodeTexCoord")
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = float(look["wave_scale"])
    noise.inputs["Detail"].default_value = 6.0
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Strength"].default_value = float(look["wave_strength"])
    links.new(coords.outputs["Object"], noise.inputs["Vector"])
    links.new(noise.outputs["Fac"], bump.inputs["Height"])
    links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    absorb = nodes.new("ShaderNodeVolumeAbsorption")
    absorb.inputs["Color"].default_value = (*look["absorption_colour"], 1.0)
    absorb.inputs["Density"].default_value = float(look["absorption_density"])
    output = nodes["Material Output"]
    links.new(absorb.outputs["Volume"], output.inputs["Volume"])
    return material


def _math(nodes, links, operation: str, a, b=None):
    """A Math node ``operation(a, b)``; ``a``/``b`` are sockets or numbers."""
    node = nodes.new("ShaderNodeMath")
    node.operation = operation
    for socket, value in zip(node.inputs, (a, b), strict=False):
        if value is None:
            continue
        if isinstance(value, int | float):
            socket.default_value = float(value)
        else:
            links.new(value, socket)
    return node.outputs[0]


def facade_material(look: dict) -> bpy.types.Material:
    """Storeys and windows from the facade coordinates (``UVMap``: along-wall u, height v).

    window = [0.25 < frac(u / bay) < 0.75] * [0.3 < frac(v / storey) < 0.8] * [v < height - 1]
    * (1 - roof); walls are plaster (or the image texture), windows dark reflective glass.
    """
    material, tree = node_material("facade")
    nodes, links = tree.nodes, tree.links
    bsdf = nodes["Principled BSDF"]
    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = "UVMap"
    split = nodes.new("ShaderNodeSeparateXYZ")
    links.new(uv.outputs["UV"], split.inputs["Vector"])
    height = nodes.new("ShaderNodeAttribute")
    height.attribute_name = "building_height"
    roof = nodes.new("ShaderNodeAttribute")
    roof.attribute_name = "roof"
    u, v = split.outputs["X"], split.outputs["Y"]
    m = (nodes, links)
    fu = _math(*m, "FRACT", _math(*m, "DIVIDE", u, look["bay_width"]))
    fv = _math(*m, "FRACT", _math(*m, "DIVIDE", v, look["storey_height"]))
    in_u = _math(
        *m, "MULTIPLY", _math(*m, "GREATER_THAN", fu, 0.25), _math(*m, "LESS_THAN", fu, 0.75)
    )
    in_v = _math(
        *m, "MULTIPLY", _math(*m, "GREATER_THAN", fv, 0.3), _math(*m, "LESS_THAN", fv, 0.8)
    )
    below_top = _math(*m, "LESS_THAN", v, _math(*m, "SUBTRACT", height.outputs["Fac"], 1.0))
    wall = _math(*m, "SUBTRACT", 1.0, roof.outputs["Fac"])
    window = _math(
        *m, "MULTIPLY", _math(*m, "MULTIPLY", in_u, in_v), _math(*m, "MULTIPLY", below_top, wall)
    )
    mix = nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    links.new(window, mix.inputs["Factor"])
    plaster = (0.78, 0.75, 0.70, 1.0)
    if look.get("texture"):
        image = nodes.new("ShaderNodeTexImage")
        image.image = bpy.data.images.load(look["texture"])
        scale = nodes.new("ShaderNodeVectorMath")
        scale.operation = "DIVIDE"
        scale.inputs[1].default_value = (*look["texture_size"], 1.0)
        links.new(uv.outputs["UV"], scale.inputs[0])
        links.new(scale.outputs["Vector"], image.inputs["Vector"])
        links.new(image.outputs["Color"], mix.inputs["B"])
        mix.inputs["Factor"].default_value = 1.0
        links.new(image.outputs["Color"], bsdf.inputs["Base Color"])
        return material
    mix.inputs["A"].default_value = plaster
    mix.inputs["B"].default_value = (0.04, 0.06, 0.09, 1.0)
    links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
    rough = _math(*m, "SUBTRACT", 0.85, _math(*m, "MULTIPLY", window, 0.8))
    links.new(rough, bsdf.inputs["Roughness"])
    return material


def add_buildings(scene: bpy.types.Scene, path: str, look: dict) -> None:
    data = np.load(path)
    positions = data["positions"].astype(np.float64)
    n = len(positions)
    faces = np.arange(n).reshape(-1, 3)
    mesh = bpy.data.meshes.new("buildings")
    mesh.from_pydata(positions.tolist(), [], faces.tolist())
    uv = mesh.uv_layers.new(name="UVMap")
    # One loop per corner, in corner order, since every triangle has its own three vertices.
    uv.data.foreach_set("uv", data["uv"].astype(np.float32).ravel())
    for name, values in (("building_height", data["height"]), ("roof", data["roof"])):
        attribute = mesh.attributes.new(name, "FLOAT", "POINT")
        attribute.data.foreach_set("value", values.astype(np.float32))
    mesh.materials.append(facade_material(look))
    obj = bpy.data.objects.new("buildings", mesh)
    scene.collection.objects.link(obj)


def import_mesh(scene: bpy.types.Scene, path: str, name: str, material, smooth: bool):
    if path.lower().endswith(".ply"):
        bpy.ops.wm.ply_import(filepath=path)
    else:
        bpy.ops.wm.stl_import(filepath=path)
    if not bpy.context.selected_objects:
        return None  # an empty mesh file imports nothing
    obj = bpy.context.selected_objects[0]
    obj.name = name
    obj.data.materials.clear()
    obj.data.materials.append(material)
    if smooth:
        obj.data.shade_smooth()
    return obj


def place_camera(camera: bpy.types.Object, pose: dict, diagonal: float) -> None:
    """Blender cameras look along their -Z with +Y up: build that frame from the pose."""
    position, focal = Vector(pose["position"]), Vector(pose["focal_point"])
    forward = (focal - position).normalized()
    up_hint = Vector(pose["view_up"])
    right = forward.cross(up_hint)
    if right.length < 1e-6:
        right = forward.cross(Vector((0.0, 1.0, 0.0)))
    right.normalize()
    up = right.cross(forward).normalized()
    rotation = Matrix((right, up, -forward)).transposed()
    camera.matrix_world = Matrix.Translation(position) @ rotation.to_4x4()
    camera.data.sensor_fit = "VERTICAL"
    camera.data.angle_y = math.radians(pose["view_angle_deg"])
    camera.data.clip_start = max(0.01, 1e-4 * diagonal)
    camera.data.clip_end = 20.0 * diagonal + (position - focal).length


def main(job_path: str) -> int:
    job = json.loads(Path(job_path).read_text(encoding="utf-8"))
    scene = reset_scene()
    setup_render(scene, job["quality"])
    low, high = Vector(job["bounds"][0]), Vector(job["bounds"][1])
    diagonal = (high - low).length
    setup_world(scene, job["look"]["sun"], diagonal)
    geometry = job["geometry"]
    if geometry.get("terrain"):
        import_mesh(scene, geometry["terrain"], "terrain", terrain_material(), smooth=False)
    if geometry.get("walls"):
        walls, _ = node_material("walls")
        walls.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (
            0.6,
            0.6,
            0.62,
            1.0,
        )
        import_mesh(scene, geometry["walls"], "walls", walls, smooth=True)
    if geometry.get("buildings"):
        add_buildings(scene, geometry["buildings"], job["look"]["facade"])
    water_look = water_material(job["look"]["water"])
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    water = None
    frames = job["frames"]
    for index, frame in enumerate(frames):
        started = time.perf_counter()
        if water is not None:
            bpy.data.objects.remove(water, do_unlink=True)
            water = None
        if os.path.getsize(frame["water"]) > 0:
            water = import_mesh(scene, frame["water"], "water", water_look, smooth=True)
        place_camera(camera, frame["camera"], diagonal)
        output = Path(frame["output"])
        output.parent.mkdir(parents=True, exist_ok=True)
        tmp = output.with_name(f".{output.stem}.tmp{os.getpid()}.png")
        scene.render.filepath = str(tmp)
        bpy.ops.render.render(write_still=True)
        os.replace(tmp, output)
        seconds = time.perf_counter() - started
        print(f"TSUNAMISPH_FRAME {index + 1} {len(frames)} {output} {seconds:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
