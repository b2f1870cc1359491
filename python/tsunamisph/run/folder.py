"""What a run folder holds for the stages after ``run``: the case it ran (``case.toml``, the copy
``tsunamisph run`` writes beside its outputs)."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from tsunamisph.errors import InputError


def read_case(root: str | Path) -> dict[str, Any]:
    """The run's case as a table; {} when the folder has no ``case.toml``. A file that is not
    TOML is one InputError naming it."""
    path = Path(root) / "case.toml"
    if not path.is_file():
        return {}
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"not valid TOML ({exc})", file=path) from exc
