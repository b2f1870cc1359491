"""Progress display of the long steps (rich), and the timings recorded in report.json."""

from __future__ import annotations

import time
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn


class Steps:
    """Named steps with elapsed times; a bar when a step announces its total work."""

    def __init__(self, enabled: bool) -> None:
        self.timings: dict[str, float] = {}
        self._progress = (
            Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            if enabled
            else None
        )

    def __enter__(self) -> Steps:
        if self._progress is not None:
            self._progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()

    @contextmanager
    def step(self, name: str, total: float | None = None):
        """``with steps.step("terrain particles", total=rows) as advance: advance(n)``."""
        t0 = time.perf_counter()
        task = None
        if self._progress is not None:
            task = self._progress.add_task(name, total=total if total else 1)

        def advance(amount: float = 1) -> None:
            if task is not None:
                self._progress.advance(task, amount)

        try:
            yield advance
        finally:
            self.timings[name] = round(time.perf_counter() - t0, 3)
            if task is not None:
                t = self._progress.tasks[task]
                self._progress.update(task, completed=t.total)
