"""What a run folder holds for the report (docs/formats.md): the run's own files, which must be
there, and the prepared model, ``post/`` and ``render/`` products, which may be missing."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tsunamisph.errors import InputError
from tsunamisph.run.folder import read_case

RUN_FIX = "give the folder written by `tsunamisph run CASE --out DIR` (it holds summary.json)"


@dataclass(frozen=True)
class RunFolder:
    root: Path
    summary: dict[str, Any]
    case: dict[str, Any]
    #: The prepared model folder named by the case's ``[model] path`` (None: no [model], or the
    #: folder is gone).
    model_dir: Path | None
    model: dict[str, Any] | None

    @property
    def post(self) -> Path | None:
        """``DIR/post`` when ``tsunamisph post`` wrote it."""
        post = self.root / "post"
        return post if (post / "buildings.csv").is_file() else None

    @property
    def render(self) -> Path | None:
        """``DIR/render`` when ``tsunamisph render`` wrote anything."""
        render = self.root / "render"
        return render if render.is_dir() and any(render.iterdir()) else None

    def json(self, path: Path) -> dict[str, Any] | None:
        """A product's JSON file, None when it is missing or unreadable (an optional part)."""
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"cannot be read as JSON ({exc})", file=path, fix=RUN_FIX) from exc
    if not isinstance(data, dict) or "status" not in data:
        raise InputError("is not a run summary (no status)", file=path, fix=RUN_FIX)
    return data


def _model_dir(root: Path, case: dict[str, Any]) -> Path | None:
    table = case.get("model")
    value = table.get("path") if isinstance(table, dict) else None
    if not isinstance(value, str):
        return None
    for candidate in (Path(value), root / value):
        if (candidate / "model" / "model.json").is_file():
            return candidate
    return None


def open_run(path: str | Path) -> RunFolder:
    """Check that ``path`` is a run folder and read its summary, case and model description."""
    root = Path(path)
    if not root.is_dir():
        raise InputError("the run folder does not exist", file=root, fix=RUN_FIX)
    summary_path = root / "summary.json"
    if not summary_path.is_file():
        inner = root / "run" / "summary.json"
        fix = f"tsunamisph report {root / 'run'}" if inner.is_file() else RUN_FIX
        raise InputError("is not a run folder (no summary.json)", file=root, fix=fix)
    summary = _read_json(summary_path)
    case = read_case(root)
    model_dir = _model_dir(root, case)
    model = None
    if model_dir is not None:
        try:
            model = json.loads((model_dir / "model" / "model.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            model = None
    return RunFolder(root=root, summary=summary, case=case, model_dir=model_dir, model=model)
