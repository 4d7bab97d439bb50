"""Progress of long work: a bar on a terminal, plain periodic log lines elsewhere (DESIGN §13).

CI, cron and Airflow read logs, not terminals, so when stderr is not a TTY the same progress is
logged every ``interval_s`` seconds and at the end.
"""

from __future__ import annotations

import logging
import sys
import time
from types import TracebackType

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

log = logging.getLogger("awh.progress")


class StageProgress:
    """Counts of one stage's units (sources, documents, nights) with a free-form detail.

    Use as a context manager; call :meth:`advance` as units finish.
    """

    def __init__(self, description: str, total: int, unit: str, interval_s: float = 10.0,
                 terminal: bool | None = None) -> None:
        self.description = description
        self.total = total
        self.unit = unit
        self.interval_s = interval_s
        self.done = 0
        self.detail = ""
        self._terminal = sys.stderr.isatty() if terminal is None else terminal
        self._bar: Progress | None = None
        self._task = None
        self._started = time.monotonic()
        self._last_log = self._started

    def __enter__(self) -> StageProgress:
        if self._terminal:
            self._bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TextColumn(self.unit),
                                 TextColumn("{task.fields[detail]}"), TimeElapsedColumn(),
                                 transient=True)
            self._bar.start()
            self._task = self._bar.add_task(self.description, total=self.total, detail="")
        return self

    def advance(self, count: int = 1, detail: str = "") -> None:
        self.done += count
        self.detail = detail or self.detail
        if self._bar is not None:
            self._bar.update(self._task, advance=count, detail=self.detail)
            return
        now = time.monotonic()
        if now - self._last_log >= self.interval_s or self.done >= self.total:
            self._last_log = now
            log.info("%s: %d/%d %s %s (%.0f s)", self.description, self.done, self.total,
                        self.unit, self.detail, now - self._started)

    @property
    def elapsed_s(self) -> float:
        return time.monotonic() - self._started

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._bar is not None:
            self._bar.stop()
