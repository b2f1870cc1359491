"""Helpers of the report tests: the elements of a written page and run folders with parts left
out."""

from __future__ import annotations

import json
import shutil
from html.parser import HTMLParser
from pathlib import Path


class Elements(HTMLParser):
    """Every start tag of a page with its attributes, and the URLs it refers to."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str]]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, {k: v or "" for k, v in attrs}))

    def find(self, tag: str, **attrs: str) -> list[dict[str, str]]:
        return [
            a
            for t, a in self.tags
            if t == tag and all(a.get(k.replace("_", "-")) == v for k, v in attrs.items())
        ]

    def missing(self) -> set[str]:
        """The sections whose part the run folder lacks (``data-missing``)."""
        return {a["data-missing"] for _, a in self.tags if "data-missing" in a}

    def urls(self) -> list[str]:
        return [a[k] for _, a in self.tags for k in ("src", "href") if k in a]


def parse(path: Path) -> Elements:
    page = Elements()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def run_copy(run: Path, dest: Path, leave_out: tuple[str, ...]) -> Path:
    """A copy of the run folder ``run`` without the named sub-folders (post, render)."""
    ignore = shutil.ignore_patterns(*leave_out, "report.html", "checkpoints", "snapshots")
    shutil.copytree(run, dest, ignore=ignore)
    return dest


def bare_run(dest: Path, status: str = "completed") -> Path:
    """A run folder with only a summary.json (a case without [model], no probes)."""
    dest.mkdir(parents=True)
    summary = {
        "case": "bare",
        "status": status,
        "message": "" if status == "completed" else "the time step collapsed",
        "dimension": 2,
        "spacing": 0.01,
        "n_fluid": 10,
        "n_wall": 20,
        "steps": 3,
        "simulated_seconds": 0.003,
        "wall_clock_seconds": 75.0,
        "volume_drift": -0.001,
    }
    (dest / "summary.json").write_text(json.dumps(summary))
    return dest
