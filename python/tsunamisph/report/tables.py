"""The building-load and evacuation-site tables of ``post/`` (docs/formats.md) as rows of
display text and sort keys; the page sorts them in the browser (static/report.js)."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Column:
    key: str
    label: str
    unit: str = ""
    digits: int | None = None  # None: text


@dataclass(frozen=True)
class Cell:
    text: str
    #: What the column sorts by: a number, or "" for an empty cell (sorted last).
    sort: str


@dataclass(frozen=True)
class Table:
    columns: list[Column]
    rows: list[list[Cell]]
    source: Path
    #: Index of the column the rows are sorted by, largest first.
    sorted_by: int | None = None


BUILDING_COLUMNS = [
    Column("name", "building"),
    Column("max_pressure_kpa", "pressure", "kPa", 1),
    Column("t_max_pressure_s", "at", "s", 2),
    Column("max_force_kn", "force", "kN", 0),
    Column("t_max_force_s", "at", "s", 2),
    Column("max_pressure_raw_kpa", "pressure, raw", "kPa", 1),
    Column("max_force_raw_kn", "force, raw", "kN", 0),
    Column("fema_force_kn", "FEMA P-646", "kN", 0),
    Column("force_over_fema", "force / FEMA", "", 2),
    Column("fema_depth_m", "depth at the face", "m", 2),
    Column("fema_momentum_flux_m3s2", "h u² at the face", "m³/s²", 1),
]
SITE_COLUMNS = [
    Column("name", "site"),
    Column("reached", "reached"),
    Column("max_depth_m", "max depth", "m", 2),
    Column("first_arrival_s", "first arrival", "s", 2),
    Column("cells", "cells", "", 0),
    Column("ground_min_m", "lowest ground", "m", 2),
]


def _cell(column: Column, text: str) -> Cell:
    text = text.strip()
    if column.digits is None:
        return Cell(text or "-", text.lower())
    try:
        value = float(text)
    except ValueError:
        return Cell("-", "")
    if not math.isfinite(value):
        return Cell("-", "")
    return Cell(f"{value:,.{column.digits}f}", repr(value))


def read_table(path: Path, columns: list[Column], sort_key: str | None = None) -> Table | None:
    """The ``columns`` of the CSV ``path`` that it has (older runs lack some), rows sorted by
    ``sort_key`` largest first (empty last); None when the file is missing."""
    if not path.is_file():
        return None
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        present = [c for c in columns if c.key in (reader.fieldnames or [])]
        rows = [[_cell(c, row.get(c.key) or "") for c in present] for row in reader]
    sorted_by = next((k for k, c in enumerate(present) if c.key == sort_key), None)
    if sorted_by is not None:
        numbers = [r for r in rows if r[sorted_by].sort]
        empty = [r for r in rows if not r[sorted_by].sort]
        numbers.sort(key=lambda r: -float(r[sorted_by].sort))
        rows = numbers + empty
    return Table(columns=present, rows=rows, source=path, sorted_by=sorted_by)


def buildings_table(post: Path) -> Table | None:
    return read_table(post / "buildings.csv", BUILDING_COLUMNS, sort_key="max_force_kn")


def sites_table(post: Path) -> Table | None:
    return read_table(post / "sites.csv", SITE_COLUMNS)
