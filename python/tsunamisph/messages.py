"""Messages to the user printed as plain text, and the fix for a Python package that is missing.

Rich parses ``[...]`` in a printed string as console markup and drops what it takes for a tag
(``pip install '.[gis]'`` came out as ``pip install '.'``), so every message that carries a
command, a path or an error text goes through :func:`say`, which prints it verbatim.
"""

from __future__ import annotations

import re
import shlex
import sys
from importlib import metadata

from rich.console import Console
from rich.text import Text

DISTRIBUTION = "tsunamisph"
#: Import names whose distribution on PyPI is spelled otherwise.
DISTRIBUTIONS = {
    "PIL": "pillow",
    "mapbox_earcut": "mapbox-earcut",
    "imageio_ffmpeg": "imageio-ffmpeg",
    "yaml": "pyyaml",
    "vtkmodules": "vtk",
    "skimage": "scikit-image",
}


def say(console: Console, text: str, label: str | None = None, style: str = "red") -> None:
    """Print ``text`` verbatim (no markup, no highlighting), after a coloured ``label:``."""
    line = Text()
    if label:
        line.append(f"{label}:", style=style)
        line.append(" ")
    line.append(text)
    console.print(line, highlight=False, soft_wrap=True)


def _name(requirement: str) -> str:
    """The normalised distribution name at the start of a requirement string."""
    match = re.match(r"[A-Za-z0-9._-]+", requirement)
    return re.sub(r"[-_.]+", "-", match.group(0)).lower() if match else ""


def requirement_for(module: str) -> str | None:
    """The requirement of this package (``'pyproj>=3.6'``) that provides ``module``, if any."""
    top = module.split(".")[0]
    wanted = _name(DISTRIBUTIONS.get(top, top))
    try:
        requirements = metadata.requires(DISTRIBUTION) or []
    except metadata.PackageNotFoundError:
        return None
    for req in requirements:
        spec = req.split(";")[0].strip()
        if ";" not in req and _name(spec) == wanted:
            return spec.replace(" ", "")
    return None


def install_command(module: str) -> str:
    """A command that installs the missing ``module`` into this interpreter's environment."""
    python = shlex.quote(sys.executable)
    requirement = requirement_for(module)
    if requirement is not None:
        return f"{python} -m pip install {shlex.quote(requirement)}"
    return f"{python} -m pip check"


def missing_module_message(command: str, module: str) -> str:
    """`tsunamisph COMMAND` needs MODULE: what is missing and the command that installs it."""
    if requirement_for(module) is not None:
        return (
            f"`tsunamisph {command}` needs the Python package '{module}', a dependency of "
            f"tsunamisph that is missing from this environment; install it with: "
            f"{install_command(module)}"
        )
    return (
        f"`tsunamisph {command}` needs the Python module '{module}', which is not installed; "
        f"list the missing packages of this environment with: {install_command(module)}"
    )
