"""The render plan: every check of the command line and the inputs, done before any long work."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tsunamisph.errors import InputError
from tsunamisph.render.cameras import CameraSpec, choose_cameras, load_camera_file
from tsunamisph.render.quality import QualityPreset
from tsunamisph.render.runfolder import RunFolder, SnapshotRef, open_run_folder, select_snapshots
from tsunamisph.render.scene import ModelFiles, find_model_files, resolve_model_dir

PRODUCTS = ("contour", "surface", "scene", "photoreal", "video", "drape")
DEFAULT_CONTOUR_CAMERAS = ("birds-eye", "oblique", "street")
DEFAULT_PHOTOREAL_CAMERAS = ("street", "orbit")
DEFAULT_MAP = Path("post") / "max_depth.tif"


@dataclass(frozen=True)
class RenderPlan:
    """What to make, from which inputs, and where (all paths checked)."""

    run: RunFolder
    snapshots: tuple[SnapshotRef, ...]
    products: frozenset[str]
    contour_cameras: tuple[CameraSpec, ...]
    photoreal_cameras: tuple[CameraSpec, ...]
    quality: QualityPreset
    model: ModelFiles | None
    out: Path
    contour_style: str = "particles"
    pressure_range_kpa: tuple[float, float] | None = None
    spacing: float | None = None
    map_path: Path | None = None
    blender_python: Path | None = None
    facade_texture: Path | None = None
    notes: tuple[str, ...] = ()

    @property
    def needs_surface(self) -> bool:
        return bool(
            {"surface", "scene", "photoreal"} & self.products
            or ("contour" in self.products and self.contour_style == "surface")
        )


def parse_products(text: str | None) -> tuple[frozenset[str], bool]:
    """The products named in ``--what`` (comma separated) and whether the user chose them."""
    if text is None or text == "all":
        return frozenset(PRODUCTS), False
    names = frozenset(n.strip() for n in text.split(",") if n.strip())
    unknown = names - set(PRODUCTS)
    if unknown or not names:
        raise InputError(
            f"unknown product(s) {sorted(unknown)}",
            field="--what",
            fix=f"use a comma-separated list of: {', '.join(PRODUCTS)} (or all)",
        )
    return names, True


def make_plan(
    run_dir: Path,
    *,
    quality: QualityPreset,
    what: str | None = None,
    cameras: list[str] | None = None,
    camera_file: Path | None = None,
    model_dir: Path | None = None,
    snapshots: str = "all",
    out: Path | None = None,
    contour_style: str = "particles",
    pressure_range_kpa: tuple[float, float] | None = None,
    spacing: float | None = None,
    map_path: Path | None = None,
    blender_python: Path | None = None,
    facade_texture: Path | None = None,
) -> RenderPlan:
    """Check every input and decide what will be made (see ``tsunamisph render --help``)."""
    from tsunamisph.render.blender_env import find_blender_python, missing_blender_message

    run = open_run_folder(Path(run_dir))
    chosen = select_snapshots(run.snapshots, snapshots)
    products, explicit = parse_products(what)
    extra = load_camera_file(camera_file) if camera_file is not None else {}
    contour_cameras = choose_cameras(cameras, DEFAULT_CONTOUR_CAMERAS, extra)
    photoreal_cameras = choose_cameras(cameras, DEFAULT_PHOTOREAL_CAMERAS, extra)
    model_root = resolve_model_dir(run, model_dir)
    model = find_model_files(model_root) if model_root is not None else None
    if contour_style not in ("particles", "surface"):
        raise InputError(
            f"unknown style {contour_style!r}", field="--style", fix="use particles or surface"
        )
    if pressure_range_kpa is not None and pressure_range_kpa[1] <= pressure_range_kpa[0]:
        raise InputError("the pressure range must be increasing", field="--pressure-range")
    if facade_texture is not None and not Path(facade_texture).is_file():
        raise InputError(
            "the facade texture does not exist", file=facade_texture, field="--facade-texture"
        )
    notes: list[str] = []
    if "drape" in products:
        if map_path is None and (run.root / DEFAULT_MAP).is_file():
            map_path = run.root / DEFAULT_MAP
        if map_path is None or not Path(map_path).is_file():
            if explicit or map_path is not None:
                raise InputError(
                    "the hazard map to drape does not exist",
                    file=map_path or run.root / DEFAULT_MAP,
                    field="--map",
                    fix="run `tsunamisph post` first, or pass --map FILE.tif|png",
                )
            products -= {"drape"}
            notes.append(f"no {DEFAULT_MAP} yet: no draped map (run `tsunamisph post` first)")
    if "photoreal" in products:
        found = find_blender_python(blender_python)
        if found is None:
            if explicit or blender_python is not None:
                raise InputError(
                    missing_blender_message(blender_python),
                    field="--what photoreal",
                    fix="tsunamisph render --install-blender",
                )
            products -= {"photoreal"}
            notes.append(
                "no photorealistic frames: Blender (bpy) is not installed; install it with "
                "`tsunamisph render --install-blender` (about 375 MB download, 1 GB on disk)"
            )
        blender_python = found
    return RenderPlan(
        run=run,
        snapshots=chosen,
        products=frozenset(products),
        contour_cameras=contour_cameras,
        photoreal_cameras=photoreal_cameras,
        quality=quality,
        model=model,
        out=Path(out) if out is not None else run.render_dir,
        contour_style=contour_style,
        pressure_range_kpa=pressure_range_kpa,
        spacing=spacing,
        map_path=Path(map_path) if map_path is not None else None,
        blender_python=blender_python,
        facade_texture=Path(facade_texture) if facade_texture is not None else None,
        notes=tuple(notes),
    )
