"""Python API of the run stage: the same thing ``tsunamisph run`` does, returning the summary."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tsunamisph.errors import InputError
from tsunamisph.run.prepared import PreparedModel, ensure_prepared

CaseSummary = dict[str, Any]
ProgressCallback = Callable[[dict[str, Any]], bool | None]


def _core():
    try:
        from tsunamisph import _core
    except ImportError as exc:  # pragma: no cover - only without a built extension
        raise InputError(
            "the Rust extension tsunamisph._core is not built",
            fix="run `make setup` (or `pip install -e .`) in the project folder",
        ) from exc
    return _core


def _case_error(exc: Exception) -> InputError:
    file, field, message, fix = exc.args
    return InputError(message, file=file, field=field or None, fix=fix)


def _existing(path: str | Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise InputError("the case file does not exist", file=path, fix="check the path")
    return path


def load_case(
    path: str | Path,
    *,
    spacing: float | None = None,
    t_end: float | None = None,
    prepared: PreparedModel | None = None,
) -> dict[str, Any]:
    """Parse and check a case file, with the ``--spacing``/``--t-end`` overrides applied;
    returns it as a dict (defaults filled in). A case whose ``[model]`` names a prepare
    configuration needs ``prepared``, its model from :func:`prepare_case`."""
    core = _core()
    path = _existing(path)
    folder = str(prepared.folder) if prepared is not None else None
    try:
        return json.loads(core.load_case(str(path), spacing, t_end, folder))
    except core.CaseFileError as exc:
        raise _case_error(exc) from None


def prepare_case(
    path: str | Path,
    out: str | Path,
    *,
    spacing: float | None = None,
    t_end: float | None = None,
    progress: bool = False,
) -> PreparedModel | None:
    """The model of a case whose ``[model]`` names a prepare configuration, prepared into
    ``out/prepare`` unless that folder already holds it (:mod:`tsunamisph.run.prepared`); None
    for any other case. The case's own checks that need no model come first, so a bad case
    stops before anything is prepared."""
    core = _core()
    path = _existing(path)
    try:
        settings = json.loads(core.check_settings(str(path), spacing, t_end))
    except core.CaseFileError as exc:
        raise _case_error(exc) from None
    return ensure_prepared(
        path, settings, Path(out), spacing_override=spacing is not None, progress=progress
    )


def checkpoint_ranks(out: Path) -> int | None:
    """The number of ranks whose checkpoints ``out`` holds (1: one rank's; None: none)."""
    folder = Path(out) / "checkpoints"
    if (folder / "latest.ckpt").is_file():
        return 1
    for f in sorted(folder.glob("latest.rank0of*.ckpt")):
        n = f.name.removeprefix("latest.rank0of").removesuffix(".ckpt")
        if n.isdigit():
            return int(n)
    return None


def check_resumable(out: Path, ranks: int = 1) -> None:
    """Refuse to resume a folder without a checkpoint, or on another number of MPI ranks than
    wrote it."""
    ckpt = Path(out) / "checkpoints" / "latest.ckpt"
    written = checkpoint_ranks(out)
    if written is None:
        raise InputError(
            "there is no checkpoint to resume from",
            file=ckpt,
            fix="resume a run folder written by `tsunamisph run`",
        )
    if written != ranks:
        how = "tsunamisph run" if written == 1 else f"mpirun -np {written} tsunamisph run"
        raise InputError(
            f"the run was written by {written} rank(s) and is resumed on {ranks}",
            file=Path(out) / "checkpoints",
            fix=f"{how} --resume {out}",
        )


def check_threads(threads: int | None) -> None:
    """Refuse a worker-thread count below 1."""
    if threads is not None and threads < 1:
        raise InputError("must be at least 1", field="--threads")


def run(
    case: str | Path | None,
    out: str | Path,
    *,
    resume: bool = False,
    spacing: float | None = None,
    t_end: float | None = None,
    threads: int | None = None,
    progress: ProgressCallback | None = None,
    prepared: PreparedModel | None = None,
) -> CaseSummary:
    """Run ``case`` into the folder ``out`` (or, with ``resume``, continue the run in ``out``
    from its last checkpoint, using the ``case.toml`` stored there).

    A case whose ``[model]`` names a prepare configuration runs on ``prepared`` (from
    :func:`prepare_case`), or, without it, on what :func:`prepare_case` gives here; a resumed run
    keeps the model its ``case.toml`` names.

    ``progress`` is called after every step with a dict (time, end_time, step, dt,
    ppe_iterations, n_fluid, wall_seconds); returning False stops the run with a checkpoint.
    Returns the content of ``out/summary.json``.
    """
    core = _core()
    out = Path(out)
    if resume:
        case_path = out / "case.toml"
        check_resumable(out)
    else:
        if case is None:
            raise InputError("no case file given", fix="tsunamisph run CASE.toml --out DIR")
        case_path = Path(case)
    if not case_path.is_file():
        raise InputError("the case file does not exist", file=case_path, fix="check the path")
    check_threads(threads)

    callback = None
    if progress is not None:

        def callback(text: str) -> bool:
            keep = progress(json.loads(text))
            return True if keep is None else bool(keep)

    if not resume and prepared is None:
        prepared = prepare_case(case_path, out, spacing=spacing, t_end=t_end)
    folder = str(prepared.folder) if prepared is not None and not resume else None
    try:
        text = core.run_case(
            str(case_path), str(out), resume, spacing, t_end, threads, callback, folder
        )
    except core.CaseFileError as exc:
        raise _case_error(exc) from None
    except core.RunFailure as exc:
        raise InputError(str(exc), file=out) from None
    return json.loads(text)
