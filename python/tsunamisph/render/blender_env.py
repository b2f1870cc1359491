"""Where Blender's Python module (``bpy``) lives, and how to install it.

bpy pins its own numpy (< 2) and one Python minor version, so it never shares the main
environment: it gets its own virtual environment (default ``.venv-blender`` at the repository
root of a source checkout, else beside the virtual environment tsunamisph is installed in) and
render scripts run in a subprocess of that interpreter.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from tsunamisph.errors import InputError

#: The bpy release the Blender script is written and tested against (bpy 5.0 is for Python 3.11).
BPY_REQUIREMENT = "bpy==5.0.*"
BPY_PYTHON = (3, 11)
ENV_VARIABLE = "TSUNAMISPH_BLENDER_PYTHON"
INSTALL_COMMAND = "tsunamisph render --install-blender"


def repository_root() -> Path:
    """The folder holding ``python/tsunamisph`` when the package runs from a source checkout."""
    return Path(__file__).resolve().parents[3]


def default_env_dir() -> Path:
    root = repository_root()
    if (root / "pyproject.toml").is_file() and (root / "python" / "tsunamisph").is_dir():
        return root / ".venv-blender"
    # An installed package (pip install): next to its virtual environment, else the folder the
    # command runs in.
    if sys.prefix != sys.base_prefix:
        return Path(sys.prefix).parent / ".venv-blender"
    return Path.cwd() / ".venv-blender"


def candidate_pythons(explicit: Path | None) -> list[Path]:
    """Interpreters that may have bpy, in the order they are tried."""
    if explicit is not None:
        return [Path(explicit)]
    found = []
    if os.environ.get(ENV_VARIABLE):
        found.append(Path(os.environ[ENV_VARIABLE]))
    for env in (default_env_dir(), Path.cwd() / ".venv-blender"):
        found.append(env / "bin" / "python")
    return found


def has_bpy(python: Path) -> bool:
    """True when ``python`` runs and imports bpy."""
    if not python.is_file():
        return False
    try:
        result = subprocess.run(
            [str(python), "-c", "import bpy"], capture_output=True, timeout=120, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return result.returncode == 0


def find_blender_python(explicit: Path | None = None) -> Path | None:
    """The first interpreter that imports bpy, or None."""
    for python in candidate_pythons(explicit):
        if has_bpy(python):
            return python
    return None


def missing_blender_message(explicit: Path | None = None) -> str:
    tried = ", ".join(str(p) for p in candidate_pythons(explicit))
    return (
        "photorealistic frames need Blender's Python module bpy, which was not found "
        f"(tried {tried}); install it (about 375 MB download, 1 GB on disk) with: "
        f"{INSTALL_COMMAND}"
    )


def base_python() -> Path:
    """A Python of the minor version bpy needs: this one, else ``python3.11`` on the PATH."""
    if sys.version_info[:2] == BPY_PYTHON:
        return Path(getattr(sys, "_base_executable", sys.executable))
    name = f"python{BPY_PYTHON[0]}.{BPY_PYTHON[1]}"
    found = shutil.which(name)
    if found is None:
        raise InputError(
            f"{BPY_REQUIREMENT} needs Python {BPY_PYTHON[0]}.{BPY_PYTHON[1]}, which was not found",
            field="--install-blender",
            fix=f"install {name} (for example with apt or pyenv)",
        )
    return Path(found)


def install_blender(env_dir: Path | None = None) -> Path:
    """Create ``env_dir`` (default ``.venv-blender``) with bpy; return its interpreter."""
    env_dir = Path(env_dir) if env_dir is not None else default_env_dir()
    python = env_dir / "bin" / "python"
    steps = [
        [str(python), "-m", "pip", "install", "--upgrade", "pip"],
        [str(python), "-m", "pip", "install", BPY_REQUIREMENT],
    ]
    if not python.is_file():
        steps.insert(0, [str(base_python()), "-m", "venv", str(env_dir)])
    for step in steps:
        if subprocess.run(step, check=False).returncode != 0:
            raise InputError(
                f"`{' '.join(step)}` failed (its output is above)",
                field="--install-blender",
                fix="check that PyPI can be reached and that there is 1 GB of free disk",
            )
    if not has_bpy(python):
        raise InputError(
            "bpy was installed but does not import",
            file=python,
            fix="run `" + str(python) + " -c 'import bpy'` to see why (missing system library?)",
        )
    return python
