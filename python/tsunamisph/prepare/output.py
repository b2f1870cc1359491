"""Atomic output folder: everything is written into a temporary sibling, renamed at the end.

On any error the temporary folder is removed, so ``DIR`` is either absent, the previous complete
output (kept until the new one is complete), or the new complete output: never half-written.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from tsunamisph.errors import InputError


def check_target(out: Path, overwrite: bool) -> None:
    """Refuse to replace a non-empty folder unless asked to (checked before any work)."""
    if out.exists() and not out.is_dir():
        raise InputError("the output path exists and is not a folder", file=out)
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise InputError(
            "the output folder exists and is not empty",
            file=out,
            fix="choose another --out or pass --overwrite",
        )
    parent = out.parent if out.parent != Path("") else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    if not os.access(parent, os.W_OK):
        raise InputError("cannot write into the parent folder", file=parent)


@contextmanager
def atomic_folder(out: Path):
    """Yield a temporary folder next to ``out``; on success it replaces ``out``."""
    out = Path(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        os.replace(out, old)
    os.replace(tmp, out)
    os.chmod(out, 0o755)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
