"""Render from Python (for the demo and notebooks): the same plan and pipeline as the CLI."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from rich.console import Console

from tsunamisph.render.pipeline import execute
from tsunamisph.render.plan import make_plan
from tsunamisph.render.quality import resolve_quality

DEMO_SIZE = "480x270"
DEMO_SAMPLES = 16


def render_run(
    run_dir: Path,
    *,
    quality: str = "preview",
    console: Console | None = None,
    size: str | None = None,
    samples: int | None = None,
    **options: Any,
) -> dict[str, Any]:
    """``tsunamisph render RUN_DIR`` with keyword options of :func:`make_plan`.

    Returns the manifest (also written to ``render/render.json``).
    """
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    preset = resolve_quality(quality, size=size, samples=samples)
    plan = make_plan(Path(run_dir), quality=preset, **options)
    return execute(plan, console or Console(stderr=True))


def render_demo(
    run_dir: Path,
    model_dir: Path | None = None,
    console: Console | None = None,
    what: str = "contour,photoreal",
) -> dict[str, Any]:
    """What the bundled demo ends with: one pressure-contour picture and one photorealistic
    frame (when bpy is installed; otherwise a note names the install command), of the last
    snapshot, small (480 x 270, 16 samples); `what` picks a subset."""
    return render_run(
        run_dir,
        console=console,
        size=DEMO_SIZE,
        samples=DEMO_SAMPLES,
        model_dir=model_dir,
        what=what,
        snapshots="last",
        cameras=["oblique"],
    )
