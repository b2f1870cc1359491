"""Run a :class:`RenderPlan`: one pass over the snapshots, then the videos, maps and Blender.

Each snapshot is read once; its surface mesh, contour pictures and merged scene are made from
it before the next one is read, so memory holds one snapshot at a time.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from tsunamisph.messages import say
from tsunamisph.render.atomic import write_json
from tsunamisph.render.cameras import CameraPose, camera_pose
from tsunamisph.render.contour import ContourRenderer, ContourStyle, pressure_range
from tsunamisph.render.plan import RenderPlan
from tsunamisph.render.runfolder import Snapshot, SnapshotRef, load_snapshot
from tsunamisph.render.scene import StaticScene, load_static_scene
from tsunamisph.render.spacing import particle_spacing
from tsunamisph.render.surface import (
    SurfaceSettings,
    reconstruct_surface,
    write_ply,
    write_stl,
)

PRESSURE_SAMPLE = 5  # snapshots read to choose the colour range


@dataclass
class Outputs:
    """What was written, by product, and how long each product took (s)."""

    files: dict[str, list[str]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def add(self, product: str, path: Path, seconds: float) -> None:
        self.files.setdefault(product, []).append(str(path))
        self.seconds[product] = self.seconds.get(product, 0.0) + seconds


@contextmanager
def progress_bars(console: Console) -> Iterator[Progress]:
    """One bar per product, each with its own rate and remaining-time estimate."""
    with Progress(
        TextColumn("{task.description:<22}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=console,
    ) as progress:
        yield progress


def frame_phase(index: int, count: int) -> float:
    """Position of frame ``index`` of ``count`` in [0, 1] (moves the orbit camera)."""
    return index / max(count - 1, 1)


def execute(plan: RenderPlan, console: Console) -> dict[str, Any]:
    """Make every product of ``plan``; return the manifest written to ``render.json``."""
    started = time.perf_counter()
    outputs = Outputs()
    first = load_snapshot(plan.snapshots[0])
    model_root = plan.model.root if plan.model else None
    spacing = particle_spacing(plan.run, model_root, first.points[first.fluid], plan.spacing)
    scene = load_static_scene(plan.model, first, spacing.value)
    quality = plan.quality
    settings = SurfaceSettings(
        radius=spacing.radius, cube_size=quality.cube_size, smoothing_iters=quality.smoothing_iters
    )
    aspect = quality.width / quality.height
    for note in plan.notes:
        say(console, note, "render", "default")
    with progress_bars(console) as progress, ExitStack() as stack:
        n = len(plan.snapshots)
        tasks: dict[str, TaskID] = {}
        if plan.needs_surface:
            tasks["surface"] = progress.add_task("free surface", total=n)
        renderers: dict[str, ContourRenderer] = {}
        if "contour" in plan.products:
            tasks["contour"] = progress.add_task(
                "pressure pictures", total=n * len(plan.contour_cameras)
            )
            style = ContourStyle(clim=_clim(plan, first), style=plan.contour_style)  # type: ignore[arg-type]
            for spec in plan.contour_cameras:
                renderers[spec.name] = stack.enter_context(ContourRenderer(scene, quality, style))
        static = {}
        if {"scene", "photoreal"} & plan.products:
            from tsunamisph.render.merged import static_meshes

            static = static_meshes(scene, settings, plan.out / "surface")
            if "walls" in static:
                outputs.add("surface", plan.out / "surface" / "walls.stl", 0.0)
        if "scene" in plan.products:
            tasks["scene"] = progress.add_task("merged scene", total=n)
        water_meshes: list[Path] = []
        for k, ref in enumerate(plan.snapshots):
            snapshot = first if k == 0 else load_snapshot(ref)
            surface = None
            if plan.needs_surface:
                t0 = time.perf_counter()
                surface = _surface(snapshot, settings)
                stl = write_stl(surface, plan.out / "surface" / f"{ref.stem}.stl")
                ply = write_ply(surface, plan.out / "surface" / f"{ref.stem}.ply")
                water_meshes.append(ply)
                outputs.add("surface", stl, time.perf_counter() - t0)
                outputs.add("surface", ply, 0.0)
                progress.advance(tasks["surface"])
            for spec in plan.contour_cameras if "contour" in plan.products else ():
                t0 = time.perf_counter()
                pose = camera_pose(spec, scene, aspect, frame_phase(k, n))
                out = plan.out / "contour" / spec.name / f"{ref.stem}.png"
                renderers[spec.name].render(snapshot, pose, out, surface)
                outputs.add("contour", out, time.perf_counter() - t0)
                progress.advance(tasks["contour"])
            if "scene" in plan.products and surface is not None:
                t0 = time.perf_counter()
                out = _merged_scene(plan, surface, static, ref)
                outputs.add("scene", out, time.perf_counter() - t0)
                progress.advance(tasks["scene"])
        for renderer in renderers.values():
            renderer.close()
        if "photoreal" in plan.products:
            _photoreal(plan, scene, static, water_meshes, progress, outputs)
        if "video" in plan.products:
            _videos(plan, progress, outputs)
        if "drape" in plan.products and plan.map_path is not None:
            _drape(plan, scene, progress, outputs)
    manifest = {
        "format": "tsunamisph-render",
        "version": 1,
        "run": str(plan.run.root),
        "model": str(model_root) if model_root else None,
        "quality": plan.quality.model_dump(),
        "spacing": {"value": spacing.value, "source": spacing.source},
        "snapshots": [{"file": str(r.path), "time": r.time} for r in plan.snapshots],
        "cameras": {
            "contour": [c.name for c in plan.contour_cameras],
            "photoreal": [c.name for c in plan.photoreal_cameras],
        },
        "files": outputs.files,
        "seconds": {k: round(v, 3) for k, v in outputs.seconds.items()},
        "wall_clock_seconds": round(time.perf_counter() - started, 3),
        "notes": list(plan.notes),
    }
    write_json(plan.out / "render.json", manifest)
    return manifest


def _clim(plan: RenderPlan, first: Snapshot) -> tuple[float, float]:
    if plan.pressure_range_kpa is not None:
        low, high = plan.pressure_range_kpa
        return 1000.0 * low, 1000.0 * high
    refs = plan.snapshots
    picks = sorted({round(i) for i in np.linspace(0, len(refs) - 1, PRESSURE_SAMPLE)})
    sample = [first if i == 0 else load_snapshot(refs[i]) for i in picks]
    return pressure_range(sample)


def _surface(snapshot: Snapshot, settings: SurfaceSettings):
    fluid = snapshot.fluid
    attributes = {"pressure": snapshot.pressure[fluid]}
    if snapshot.velocity is not None:
        attributes["velocity"] = np.asarray(snapshot.velocity)[fluid]
    return reconstruct_surface(snapshot.points[fluid], settings, attributes)


def _merged_scene(plan: RenderPlan, surface, static, ref: SnapshotRef) -> Path:
    from tsunamisph.render.merged import write_merged_scene

    return write_merged_scene(plan.out / "scene" / f"{ref.stem}.glb", surface, static)


def _photoreal(
    plan: RenderPlan,
    scene: StaticScene,
    static,
    water: list[Path],
    progress: Progress,
    outputs: Outputs,
) -> None:
    from tsunamisph.render.photoreal import PhotorealJob, run_blender

    assert plan.blender_python is not None
    n = len(plan.snapshots)
    aspect = plan.quality.width / plan.quality.height
    for spec in plan.photoreal_cameras:
        task = progress.add_task(f"photoreal {spec.name}", total=n)
        poses: list[CameraPose] = [
            camera_pose(spec, scene, aspect, frame_phase(k, n)) for k in range(n)
        ]
        job = PhotorealJob.build(
            plan=plan,
            scene=scene,
            static=static,
            camera=spec.name,
            water=water,
            poses=poses,
            facade_texture=plan.facade_texture,
        )
        t0 = time.perf_counter()
        frames = run_blender(plan.blender_python, job, partial(progress.advance, task))
        for frame in frames:
            outputs.add("photoreal", frame, (time.perf_counter() - t0) / max(len(frames), 1))


def _videos(plan: RenderPlan, progress: Progress, outputs: Outputs) -> None:
    from tsunamisph.render.video import write_video

    times = [r.time for r in plan.snapshots]
    jobs: list[tuple[str, list[Path], bool]] = []
    # Contour pictures carry the time already; photoreal frames get it overlaid in the video.
    for kind, cameras, overlay in (
        ("contour", plan.contour_cameras, False),
        ("photoreal", plan.photoreal_cameras, True),
    ):
        if kind not in outputs.files:
            continue
        for spec in cameras:
            frames = [plan.out / kind / spec.name / f"{r.stem}.png" for r in plan.snapshots]
            if len(frames) > 1 and all(f.is_file() for f in frames):
                jobs.append((f"{kind}_{spec.name}", frames, overlay))
    if not jobs:
        return
    task = progress.add_task("videos", total=len(jobs))
    for stem, frames, overlay in jobs:
        t0 = time.perf_counter()
        out = write_video(
            plan.out / "video" / f"{stem}.mp4",
            frames,
            times,
            fps=plan.quality.fps,
            overlay_time=overlay,
        )
        outputs.add("video", out, time.perf_counter() - t0)
        progress.advance(task)


def _drape(plan: RenderPlan, scene: StaticScene, progress: Progress, outputs: Outputs) -> None:
    from tsunamisph.render.drape import render_draped_map

    assert plan.map_path is not None
    task = progress.add_task("draped map", total=1)
    t0 = time.perf_counter()
    out = plan.out / "maps" / f"{plan.map_path.stem}.png"
    render_draped_map(plan.map_path, scene, plan.quality, out)
    outputs.add("drape", out, time.perf_counter() - t0)
    progress.advance(task)
