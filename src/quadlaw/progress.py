"""Progress of long commands: a live bar on a terminal, plain lines when piped.

>>> with Progress(total=10_000, label="montecarlo", unit="runs") as p:   # doctest: +SKIP
...     p.advance(500)

On a terminal (``stream.isatty()``) a rich bar shows done/total, throughput and time left;
otherwise one line at most every ``every`` seconds (and a last one), e.g.
``montecarlo: 4000/10000 runs (40 %), 812 runs/s, 7 s left``. ``quiet=True`` prints nothing.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Count work done against a total; see the module docstring."""

    def __init__(self, total: int, label: str = "", unit: str = "runs", stream: TextIO | None = None,
                 quiet: bool = False, every: float = 5.0, done: int = 0) -> None:
        self.total, self.label, self.unit = int(total), label, unit
        self.stream = stream if stream is not None else sys.stderr
        self.quiet, self.every = quiet, every
        self.done = int(done)  # already done before this session (resumed): not in the rate
        self._start_done = self.done
        self._t0 = time.perf_counter()
        self._last = -float("inf")
        self._printed = -1  # the count of the last plain line
        self._bar = None
        self._task = None

    # -- context ---------------------------------------------------------------------------------
    def __enter__(self) -> Progress:
        self._t0 = time.perf_counter()
        if self.quiet:
            return self
        if self._isatty():
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress as Bar, TextColumn,
                                       TimeRemainingColumn)

            self._bar = Bar(TextColumn(f"{self.label}"), BarColumn(), MofNCompleteColumn(),
                            TextColumn(f"{self.unit}"), TextColumn("{task.fields[rate]}"),
                            TimeRemainingColumn(), console=Console(file=self.stream), transient=False)
            self._bar.__enter__()
            self._task = self._bar.add_task(self.label, total=self.total, completed=self.done, rate="")
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)
            self._bar = None
        elif not self.quiet and exc[0] is None:
            self._line(force=True)

    def _isatty(self) -> bool:
        try:
            return bool(self.stream.isatty())
        except (AttributeError, ValueError):
            return False

    # -- counting ----------------------------------------------------------------------------------
    @property
    def rate(self) -> float:
        """Units per second in this session."""
        dt = time.perf_counter() - self._t0
        return (self.done - self._start_done) / dt if dt > 0 else 0.0

    @property
    def remaining(self) -> float:
        """Seconds left at the current rate (inf before the first unit)."""
        r = self.rate
        return (self.total - self.done) / r if r > 0 else float("inf")

    def advance(self, n: int = 1) -> None:
        self.done += int(n)
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, total=self.total, rate=f"{self.rate:,.0f} {self.unit}/s")
        else:
            self._line()

    def skip(self, n: int) -> None:
        """Count ``n`` units as done without counting them in the rate (found on disk)."""
        self.done += int(n)
        self._start_done += int(n)
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, total=self.total)

    def note(self, text: str) -> None:
        """A message line that does not break the bar."""
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.console.print(text, highlight=False)
        else:
            print(text, file=self.stream, flush=True)

    def _line(self, force: bool = False) -> None:
        now = time.perf_counter()
        if self._printed == self.done or (not force and now - self._last < self.every and self.done < self.total):
            return
        self._last, self._printed = now, self.done
        pct = 100.0 * self.done / self.total if self.total else 100.0
        left = self.remaining
        tail = "done" if self.done >= self.total else (f"{left:,.0f} s left" if left != float("inf") else "")
        text = f"{self.label}: {self.done}/{self.total} {self.unit} ({pct:.0f} %), {self.rate:,.0f} {self.unit}/s"
        print(f"{text}, {tail}" if tail else text, file=self.stream, flush=True)
