"""Read a run folder (docs/formats.md, "run output"): the snapshot index, snapshots, case.toml.

All checks raise :class:`InputError` naming the file and the field, before any long work.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tsunamisph.errors import InputError
from tsunamisph.run.folder import read_case

FLUID = 0
WALL = 1
#: Point arrays every snapshot must carry (docs/formats.md), with their number of components.
REQUIRED_ARRAYS: dict[str, int] = {"pressure": 1, "kind": 1}
OPTIONAL_ARRAYS: dict[str, int] = {
    "velocity": 3,
    "density": 1,
    "free_surface": 1,
    "body": 1,
    "id": 1,
}


@dataclass(frozen=True)
class SnapshotRef:
    """One entry of ``particles.pvd``: its position in the series, simulated time and file."""

    index: int
    time: float
    path: Path

    @property
    def stem(self) -> str:
        """Output name for products of this snapshot (``snap_000120``)."""
        return self.path.stem


@dataclass(frozen=True)
class Snapshot:
    """The particles of one snapshot (point arrays of docs/formats.md, ``None`` when absent)."""

    time: float
    points: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray
    velocity: np.ndarray | None
    body: np.ndarray | None
    free_surface: np.ndarray | None

    @property
    def fluid(self) -> np.ndarray:
        """Boolean mask of the fluid particles (``kind == 0``)."""
        return self.kind == FLUID

    @property
    def wall(self) -> np.ndarray:
        """Boolean mask of the wall particles (``kind == 1``)."""
        return self.kind == WALL


@dataclass(frozen=True)
class RunFolder:
    """A checked run folder: its snapshot index and its case (``{}`` without ``case.toml``)."""

    root: Path
    snapshots: tuple[SnapshotRef, ...]
    case: dict[str, Any]

    @property
    def render_dir(self) -> Path:
        return self.root / "render"

    @property
    def case_path(self) -> Path:
        return self.root / "case.toml"


def open_run_folder(path: Path) -> RunFolder:
    """Check ``path`` is a run folder with at least one snapshot and read its index."""
    root = Path(path)
    if not root.is_dir():
        raise InputError(
            "the run folder does not exist",
            file=root,
            fix="pass the folder written by `tsunamisph run` (it holds particles.pvd)",
        )
    pvd = root / "particles.pvd"
    if not pvd.is_file():
        raise InputError(
            "no particles.pvd: this is not a run folder, or the run wrote no snapshot yet",
            file=pvd,
            fix="run `tsunamisph run` first, or pass the run's output folder",
        )
    refs = read_pvd(pvd)
    return RunFolder(root=root, snapshots=refs, case=read_case(root))


def read_pvd(pvd: Path) -> tuple[SnapshotRef, ...]:
    """The ``DataSet`` entries of a ParaView collection, sorted by time, files checked."""
    try:
        tree = ET.parse(pvd)
    except ET.ParseError as exc:
        raise InputError(f"not valid XML ({exc})", file=pvd) from exc
    entries = tree.getroot().findall("./Collection/DataSet")
    if not entries:
        raise InputError(
            "the snapshot index lists no snapshot",
            file=pvd,
            field="Collection/DataSet",
            fix="let the run write at least one snapshot (output interval shorter than the run)",
        )
    refs = []
    for n, entry in enumerate(entries):
        name, stamp = entry.get("file"), entry.get("timestep")
        if name is None or stamp is None:
            raise InputError(
                "a DataSet lacks its 'file' or 'timestep' attribute",
                file=pvd,
                field=f"Collection/DataSet[{n}]",
            )
        try:
            time = float(stamp)
        except ValueError as exc:
            raise InputError(
                f"timestep {stamp!r} is not a number", file=pvd, field=f"Collection/DataSet[{n}]"
            ) from exc
        target = (pvd.parent / name).resolve()
        if not target.is_file():
            raise InputError(
                "a snapshot listed in the index is missing",
                file=target,
                fix=f"restore the file or remove its entry from {pvd.name}",
            )
        refs.append((time, target))
    refs.sort(key=lambda item: item[0])
    return tuple(SnapshotRef(index=i, time=t, path=p) for i, (t, p) in enumerate(refs))


def select_snapshots(refs: tuple[SnapshotRef, ...], spec: str) -> tuple[SnapshotRef, ...]:
    """Pick snapshots by ``all``, ``first``, ``last``, ``every:N``, ``A:B`` or ``i,j,k`` indices."""
    spec = spec.strip()
    fix = "use all, first, last, every:N, START:STOP (indices, STOP excluded) or i,j,k"
    try:
        if spec == "all":
            chosen = refs
        elif spec == "first":
            chosen = refs[:1]
        elif spec == "last":
            chosen = refs[-1:]
        elif spec.startswith("every:"):
            step = int(spec.split(":", 1)[1])
            if step < 1:
                raise ValueError(spec)
            chosen = refs[::step]
            if chosen[-1] != refs[-1]:
                chosen = (*chosen, refs[-1])
        elif ":" in spec:
            start, stop = (int(s) if s else None for s in spec.split(":", 1))
            chosen = refs[start:stop]
        else:
            chosen = tuple(refs[int(s)] for s in spec.split(","))
    except (ValueError, IndexError) as exc:
        raise InputError(f"cannot read --snapshots {spec!r}", field="--snapshots", fix=fix) from exc
    if not chosen:
        raise InputError(f"--snapshots {spec!r} selects no snapshot", field="--snapshots", fix=fix)
    return chosen


def load_snapshot(ref: SnapshotRef) -> Snapshot:
    """Read one VTU snapshot and check its point arrays against docs/formats.md."""
    import pyvista as pv

    try:
        grid = pv.read(ref.path)
    except Exception as exc:  # VTK raises many types for a broken file
        raise InputError(f"cannot read the snapshot ({exc})", file=ref.path) from exc
    arrays: dict[str, np.ndarray | None] = {}
    for name, ncomp in {**REQUIRED_ARRAYS, **OPTIONAL_ARRAYS}.items():
        if name not in grid.point_data:
            if name in REQUIRED_ARRAYS:
                raise InputError(
                    "the snapshot lacks a required point array",
                    file=ref.path,
                    field=name,
                    fix="write snapshots as described in docs/formats.md",
                )
            arrays[name] = None
            continue
        values = np.asarray(grid.point_data[name])
        got = 1 if values.ndim == 1 else values.shape[1]
        if got != ncomp:
            raise InputError(
                f"point array has {got} components, expected {ncomp}", file=ref.path, field=name
            )
        arrays[name] = values
    time = ref.time
    if "TIME" in grid.field_data and len(grid.field_data["TIME"]):
        time = float(np.asarray(grid.field_data["TIME"]).ravel()[0])
    return Snapshot(
        time=time,
        points=np.ascontiguousarray(grid.points, dtype=np.float64),
        pressure=np.asarray(arrays["pressure"], dtype=np.float64),
        kind=np.asarray(arrays["kind"]).astype(np.uint8),
        velocity=arrays["velocity"],
        body=arrays["body"],
        free_surface=arrays["free_surface"],
    )


def find_key(table: dict[str, Any], names: tuple[str, ...]) -> Any:
    """First value whose key is in ``names``, searching ``table`` and its sub-tables in order.

    The run stage owns ``case.toml``; render only needs two facts from it (the spacing and the
    prepared model folder), so it looks them up by name wherever the case puts them.
    """
    for name in names:
        if name in table and not isinstance(table[name], dict):
            return table[name]
    for value in table.values():
        if isinstance(value, dict):
            found = find_key(value, names)
            if found is not None:
                return found
    return None
