"""Quality presets: picture size, Cycles samples, surface-mesh resolution, video frame rate."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from tsunamisph.errors import InputError


class QualityPreset(BaseModel):
    """One named quality level (pixels, samples per pixel, multiples of the particle radius)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    width: int = Field(gt=15, le=8192, description="picture width (px)")
    height: int = Field(gt=15, le=8192, description="picture height (px)")
    samples: int = Field(gt=0, le=65536, description="Cycles samples per pixel")
    denoise: bool = Field(description="Cycles denoiser (OpenImageDenoise) on the final frame")
    cube_size: float = Field(
        gt=0.1, le=4.0, description="marching-cubes voxel edge, in particle radii"
    )
    smoothing_iters: int = Field(ge=0, le=200, description="weighted Laplacian smoothing steps")
    fps: int = Field(gt=0, le=120, description="video frames per second")


PRESETS: dict[str, QualityPreset] = {
    "preview": QualityPreset(
        name="preview",
        width=960,
        height=540,
        samples=24,
        denoise=True,
        cube_size=1.0,
        smoothing_iters=10,
        fps=10,
    ),
    "final": QualityPreset(
        name="final",
        width=1920,
        height=1080,
        samples=256,
        denoise=True,
        cube_size=0.5,
        smoothing_iters=25,
        fps=25,
    ),
}


def resolve_quality(
    name: str, *, size: str | None = None, samples: int | None = None, fps: int | None = None
) -> QualityPreset:
    """The preset called ``name`` with the command-line overrides (``--size WxH`` ...) applied."""
    if name not in PRESETS:
        raise InputError(
            f"unknown quality preset {name!r}",
            field="--quality",
            fix=f"use one of: {', '.join(PRESETS)}",
        )
    update: dict[str, object] = {}
    if size is not None:
        try:
            width, height = (int(v) for v in size.lower().split("x"))
        except ValueError as exc:
            raise InputError(
                f"cannot read --size {size!r}", field="--size", fix="write it as WIDTHxHEIGHT"
            ) from exc
        update.update(width=width, height=height)
    if samples is not None:
        update["samples"] = samples
    if fps is not None:
        update["fps"] = fps
    if not update:
        return PRESETS[name]
    try:
        return QualityPreset.model_validate({**PRESETS[name].model_dump(), **update})
    except ValidationError as exc:
        first = exc.errors()[0]
        raise InputError(
            f"bad quality override: {first['msg']}", field=f"--{first['loc'][0]}"
        ) from exc
