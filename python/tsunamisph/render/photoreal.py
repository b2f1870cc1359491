"""Photorealistic frames with Blender Cycles, run in Blender's own interpreter.

The main process writes a job folder (static meshes, per-frame water PLY paths, camera poses
and the quality preset as JSON) and runs ``blender/render_scene.py`` under the bpy
interpreter (see :mod:`.blender_env`). That script prints one ``TSUNAMISPH_FRAME`` line per
finished frame, which drives the progress bar here.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pyvista as pv

from tsunamisph.render.atomic import write_json
from tsunamisph.render.cameras import CameraPose
from tsunamisph.render.facades import write_facades
from tsunamisph.render.plan import RenderPlan
from tsunamisph.render.scene import StaticScene
from tsunamisph.render.surface import write_stl

SCRIPT = Path(__file__).parent / "blender" / "render_scene.py"
FRAME_MARK = "TSUNAMISPH_FRAME"
#: Material and lighting choices shared by every job (documented in docs/render.md).
LOOK = {
    "water": {
        "ior": 1.33,
        "roughness": 0.03,
        "absorption_colour": [0.35, 0.62, 0.66],
        "absorption_density": 0.12,
        "wave_scale": 1.5,
        "wave_strength": 0.25,
    },
    "facade": {"storey_height": 3.0, "bay_width": 3.0, "texture": None, "texture_size": [9, 9]},
    "sun": {"elevation_deg": 40.0, "azimuth_deg": 150.0, "strength": 3.0, "sky_strength": 0.08},
}


@dataclass(frozen=True)
class PhotorealJob:
    """A written job: its JSON description and the frames it will make."""

    description: Path
    frames: tuple[Path, ...]

    @classmethod
    def build(
        cls,
        *,
        plan: RenderPlan,
        scene: StaticScene,
        static: dict[str, pv.PolyData],
        camera: str,
        water: list[Path],
        poses: list[CameraPose],
        facade_texture: Path | None = None,
    ) -> PhotorealJob:
        job_dir = plan.out / "photoreal" / ".job"
        geometry: dict[str, str | None] = {"terrain": None, "buildings": None, "walls": None}
        if plan.model is not None and plan.model.terrain is not None:
            geometry["terrain"] = str(plan.model.terrain)
        if "buildings" in static:
            geometry["buildings"] = str(write_facades(static["buildings"], job_dir / "facades.npz"))
        if "walls" in static:
            geometry["walls"] = str(write_stl(static["walls"], job_dir / "walls.stl"))
        frames = tuple(
            plan.out / "photoreal" / camera / f"{ref.stem}.png" for ref in plan.snapshots
        )
        look = {**LOOK, "facade": {**LOOK["facade"], "texture": _texture(facade_texture)}}
        low, high = scene.bounds
        description = write_json(
            job_dir / f"{camera}.json",
            {
                "format": "tsunamisph-blender-job",
                "version": 1,
                "quality": plan.quality.model_dump(),
                "bounds": [low.tolist(), high.tolist()],
                "geometry": geometry,
                "look": look,
                "frames": [
                    {
                        "time": ref.time,
                        "water": str(mesh),
                        "camera": pose.to_json(),
                        "output": str(frame),
                    }
                    for ref, mesh, pose, frame in zip(
                        plan.snapshots, water, poses, frames, strict=True
                    )
                ],
            },
        )
        return cls(description=description, frames=frames)


def _texture(path: Path | None) -> str | None:
    return str(Path(path).resolve()) if path is not None else None


def run_blender(python: Path, job: PhotorealJob, on_frame: Callable[[], None]) -> tuple[Path, ...]:
    """Render ``job`` in a subprocess of ``python`` (which has bpy); return the frames made."""
    command = [str(python), str(SCRIPT), str(job.description)]
    log: list[str] = []
    with subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1
    ) as process:
        assert process.stdout is not None
        for line in process.stdout:
            if line.startswith(FRAME_MARK):
                on_frame()
            else:
                log.append(line.rstrip())
        code = process.wait()
    if code != 0:
        tail = " | ".join(line for line in log[-6:] if line)
        raise RuntimeError(f"Blender failed (exit {code}) on {job.description}: {tail}")
    missing = [f for f in job.frames if not f.is_file()]
    if missing:
        raise RuntimeError(f"Blender did not write {missing[0]}")
    return job.frames
