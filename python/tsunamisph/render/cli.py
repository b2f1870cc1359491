"""``tsunamisph render DIR``: pictures, surface meshes, photoreal frames and videos of a run."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import pyvista  # noqa: F401  (a missing render extra shows as "unavailable" in --help)
from rich.console import Console

from tsunamisph.errors import InputError
from tsunamisph.render.blender_env import INSTALL_COMMAND, install_blender
from tsunamisph.render.cameras import BUILTIN_CAMERAS
from tsunamisph.render.pipeline import execute
from tsunamisph.render.plan import PRODUCTS, make_plan
from tsunamisph.render.quality import PRESETS, resolve_quality


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "render",
        help="pressure pictures, free-surface meshes, photoreal frames and videos of a run",
        description="Render a run folder into DIR/render/: pressure-contour pictures (pyvista), "
        "free-surface meshes (splashsurf; STL + PLY), merged glTF scenes, photorealistic "
        "frames (Blender Cycles), MP4 videos and the draped inundation map. See docs/render.md.",
    )
    p.add_argument("dir", nargs="?", type=Path, help="run folder (holds particles.pvd)")
    p.add_argument(
        "--model",
        type=Path,
        help="prepared model folder (terrain/building STL); "
        "default: the one named in case.toml, else the wall particles are drawn",
    )
    p.add_argument(
        "--camera",
        action="append",
        metavar="NAME",
        help=f"camera (repeatable): {', '.join(BUILTIN_CAMERAS)} or one of "
        "--camera-file; default: birds-eye, oblique, street (contour) and "
        "street, orbit (photoreal)",
    )
    p.add_argument("--camera-file", type=Path, help="TOML file of [[camera]] tables")
    p.add_argument("--quality", default="preview", help=f"preset: {' | '.join(PRESETS)}")
    p.add_argument("--size", metavar="WxH", help="override the preset's picture size")
    p.add_argument("--samples", type=int, help="override the preset's Cycles samples")
    p.add_argument("--fps", type=int, help="override the preset's video frame rate")
    p.add_argument(
        "--what",
        metavar="LIST",
        help=f"comma-separated products ({', '.join(PRODUCTS)}); default: all that "
        "the inputs allow",
    )
    p.add_argument(
        "--snapshots",
        default="all",
        help="all | first | last | every:N | START:STOP | i,j,k (default all)",
    )
    p.add_argument(
        "--style",
        default="particles",
        choices=("particles", "surface"),
        help="contour pictures: colour the particles or the reconstructed surface",
    )
    p.add_argument(
        "--pressure-range",
        nargs=2,
        type=float,
        metavar=("MIN", "MAX"),
        help="colour range in kPa (default: 0 to the 99th percentile)",
    )
    p.add_argument("--spacing", type=float, help="particle spacing (m) if the run does not say")
    p.add_argument(
        "--map",
        type=Path,
        help="GeoTIFF/PNG to drape on the terrain (default DIR/post/max_depth.tif)",
    )
    p.add_argument("--out", type=Path, help="output folder (default DIR/render)")
    p.add_argument(
        "--blender-python",
        type=Path,
        help="interpreter with bpy (default: $TSUNAMISPH_BLENDER_PYTHON, .venv-blender)",
    )
    p.add_argument(
        "--facade-texture",
        type=Path,
        help="photoreal: image tiled on the building walls (9 x 9 m) instead of the "
        "procedural storeys and windows",
    )
    p.add_argument(
        "--install-blender",
        action="store_true",
        help="create .venv-blender with bpy (about 375 MB download) and exit",
    )
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    console = Console(stderr=True)
    if args.install_blender:
        python = install_blender()
        console.print(f"render: Blender ready ({python})")
        return 0
    if args.dir is None:
        raise InputError(
            "no run folder given", field="DIR", fix=f"tsunamisph render DIR (or {INSTALL_COMMAND})"
        )
    if not os.environ.get("DISPLAY"):
        # Headless: use VTK's EGL window directly instead of failing over from X.
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    quality = resolve_quality(args.quality, size=args.size, samples=args.samples, fps=args.fps)
    plan = make_plan(
        args.dir,
        quality=quality,
        what=args.what,
        cameras=args.camera,
        camera_file=args.camera_file,
        model_dir=args.model,
        snapshots=args.snapshots,
        out=args.out,
        contour_style=args.style,
        pressure_range_kpa=tuple(args.pressure_range) if args.pressure_range else None,
        spacing=args.spacing,
        map_path=args.map,
        blender_python=args.blender_python,
        facade_texture=args.facade_texture,
    )
    manifest = execute(plan, console)
    console.print(
        f"render: wrote {sum(len(v) for v in manifest['files'].values())} files to {plan.out} "
        f"in {manifest['wall_clock_seconds']:.1f} s",
        highlight=False,
    )
    return 0
