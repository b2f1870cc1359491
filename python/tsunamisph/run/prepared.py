"""The model of a run case that names its prepare configuration (``[model] prepare``).

``tsunamisph run`` prepares the configuration into ``<out>/prepare/`` (``out`` = the run folder)
before the run, and the run takes that folder as its ``[model] path``. The folder is prepared
again only when its key changes: the SHA-256 of the package version, the configuration's text
and the contents of every input file it names (``terrain.files`` and ``buildings.files`` after
glob expansion, each with the files beside it that share its stem: ``.prj``, ``.aux.xml``,
``.shx``, ``.dbf``, ...). ``<out>/prepare/prepare_key.json`` holds the key and what it was
computed from; it is written into the temporary folder before the rename that puts the folder in
place, so a folder that has it is complete.
"""

from __future__ import annotations

import glob
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tsunamisph import __version__
from tsunamisph.errors import InputError

if TYPE_CHECKING:
    from tsunamisph.prepare.config import PrepareConfig

#: The folder of the run folder that holds the prepared model.
FOLDER = "prepare"
#: The file of the prepared folder that holds its key.
KEY_FILE = "prepare_key.json"


@dataclass(frozen=True)
class PreparedModel:
    """A prepare configuration and the folder it was prepared into."""

    config: Path
    folder: Path
    key: str
    reused: bool  # True: the folder already held this key and was used as it was

    def describe(self) -> str:
        if self.reused:
            return (
                f"model {self.folder} (key {self.key[:12]}): {self.config} and its input files "
                "are unchanged, not prepared again"
            )
        return f"model {self.folder} (key {self.key[:12]}) prepared from {self.config}"


def config_of(case: dict[str, Any]) -> Path | None:
    """The prepare configuration a checked case names (absolute), None for a case without."""
    value = (case.get("model") or {}).get("prepare")
    return Path(value) if value else None


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def _with_side_files(path: Path) -> list[Path]:
    """``path`` and the files beside it whose name is its stem plus a suffix."""
    if not path.parent.is_dir():
        return [path]
    side = path.parent.glob(glob.escape(path.stem) + ".*")
    return [path] + sorted(p for p in side if p.is_file() and p != path)


def input_files(cfg: PrepareConfig) -> list[Path]:
    """Every file the (loaded) configuration reads, in its order, side files after each."""
    named = list(cfg.terrain.files)
    if cfg.buildings is not None:
        named += list(cfg.buildings.files)
    out: list[Path] = []
    for p in named:
        out += [q for q in _with_side_files(Path(p)) if q not in out]
    return out


def key_record(config: Path, cfg: PrepareConfig) -> dict[str, Any]:
    """The key of preparing ``config`` (loaded as ``cfg``) and what it is computed from. A
    missing input gets no hash: the prepare stage names it when it runs."""
    inputs = []
    for p in input_files(cfg):
        entry: dict[str, Any] = {"path": str(p)}
        if p.is_file():
            entry.update(bytes=p.stat().st_size, sha256=_sha256(p))
        else:
            entry.update(bytes=None, sha256=None)
        inputs.append(entry)
    record: dict[str, Any] = {
        "tsunamisph": __version__,
        "config": str(config),
        "config_sha256": _sha256(config),
        "inputs": inputs,
    }
    basis = {
        "tsunamisph": record["tsunamisph"],
        "config_sha256": record["config_sha256"],
        "inputs": [(Path(e["path"]).name, e["sha256"]) for e in inputs],
    }
    text = json.dumps(basis, sort_keys=True).encode()
    return {"key": hashlib.sha256(text).hexdigest(), **record}


def stored_key(folder: Path) -> str | None:
    """The key of a complete prepared folder, None when it has none (or no model)."""
    path = folder / KEY_FILE
    if not path.is_file() or not (folder / "model" / "model.json").is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8")).get("key")
    except (OSError, ValueError, AttributeError):
        return None


def ensure_prepared(
    case_file: Path,
    case: dict[str, Any],
    out: Path,
    *,
    spacing_override: bool = False,
    progress: bool = False,
) -> PreparedModel | None:
    """The model of ``case`` (``case_file`` checked without its model, as a dict): None when
    its ``[model]`` names a folder, else its prepare configuration prepared into
    ``out/prepare`` unless that folder already holds the same key. Raises :class:`InputError`
    before any preparing: a missing configuration, the prepare stage's own messages about it,
    a case spacing other than the configuration's."""
    config = config_of(case)
    if config is None:
        return None
    if not config.is_file():
        raise InputError(
            f"the prepare configuration {config} does not exist",
            file=case_file,
            field="model.prepare",
            fix="give the path of a `tsunamisph prepare` configuration (TOML), relative to "
            "the case file",
        )
    from tsunamisph.prepare.config import load_config

    cfg = load_config(config)
    dx = float(case["spacing"])
    if not math.isclose(cfg.spacing, dx, rel_tol=1e-9, abs_tol=0.0):
        after = " (after the --spacing override)" if spacing_override else ""
        raise InputError(
            f"is {dx} m{after} but the prepare configuration {config} has spacing = "
            f"{cfg.spacing} m, the spacing of the model it prepares",
            file=case_file,
            field="spacing",
            fix=f"set spacing = {cfg.spacing} in the case, or change the configuration's",
        )
    record = key_record(config, cfg)
    folder = Path(out) / FOLDER
    if stored_key(folder) == record["key"]:
        return PreparedModel(config, folder, record["key"], reused=True)

    from tsunamisph.prepare.output import atomic_folder
    from tsunamisph.prepare.pipeline import prepare

    folder.parent.mkdir(parents=True, exist_ok=True)
    with atomic_folder(folder) as tmp:
        prepare(config, tmp, progress=progress)
        (tmp / KEY_FILE).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return PreparedModel(config, folder, record["key"], reused=False)
