"""Live progress of one run on stderr (``run``, ``submit --wait``, ``status --watch``).

On a terminal: one ``rich.progress`` bar line that updates in place: iterations
done/budget, rate, ETA, validated solutions so far, jobs in flight. Anywhere else (a
file, a pipe, CI logs): no control characters, one plain line every
``LOCOMAN_PROGRESS_EVERY`` seconds (default 10), plus the first and the last state.
"""

from __future__ import annotations

import os
import sys
import time
from typing import TextIO

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
from rich.table import Column

PLAIN_PERIOD_S = 10.0


def _period() -> float:
    try:
        return max(float(os.environ.get("LOCOMAN_PROGRESS_EVERY", PLAIN_PERIOD_S)), 0.0)
    except ValueError:
        return PLAIN_PERIOD_S


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "-:--:--"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class RunProgress:
    """Show ``reports.progress`` dicts of one run; use as a context manager."""

    def __init__(self, stream: TextIO | None = None, period_s: float | None = None) -> None:
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.period_s = _period() if period_s is None else period_s
        self._start: tuple[float, int] | None = None
        self._printed = -float("inf")
        self._last: dict | None = None
        self._shown: dict | None = None
        self._bar: Progress | None = None
        self._task = None

    # ------------------------------------------------------------ rate and ETA
    def rate_eta(self, p: dict, now: float | None = None) -> tuple[float | None, float | None]:
        """Iterations per second since the display started, and the seconds left."""
        now = time.monotonic() if now is None else now
        if self._start is None:
            self._start = (now, p["iterations"])
        t0, it0 = self._start
        if now - t0 < 1e-6 or p["iterations"] <= it0:
            return None, None
        rate = (p["iterations"] - it0) / (now - t0)
        return rate, max(p["budget"] - p["iterations"], 0) / rate

    # ------------------------------------------------------------ display
    def __enter__(self) -> RunProgress:
        if self.tty:
            fixed = {"table_column": Column(no_wrap=True)}
            self._bar = Progress(
                TextColumn("run {task.fields[run]}", **fixed),
                BarColumn(bar_width=None),
                MofNCompleteColumn(table_column=Column(no_wrap=True)),
                TextColumn("{task.fields[rate]}", **fixed),
                TextColumn("ETA {task.fields[eta]}", **fixed),
                TextColumn("valid {task.fields[validated]}", **fixed),
                TextColumn("flight {task.fields[flight]}", **fixed),
                console=Console(file=self.stream),
                expand=True,
                auto_refresh=False,
            )
            self._bar.start()
        return self

    def show(self, p: dict) -> None:
        """Show the latest state (the bar redraws; the plain line prints if it is due)."""
        self._last = p
        rate, eta = self.rate_eta(p)
        if self._bar is not None:
            fields = {
                "run": p["run_id"],
                "rate": "-- it/s" if rate is None else f"{rate:.1f} it/s",
                "eta": _clock(eta),
                "validated": p["validated"],
                "flight": p["jobs_in_flight"],
            }
            if self._task is None:
                self._task = self._bar.add_task("", total=p["budget"], **fields)
            redraw = self._bar.update  # rich's Progress.update: the task's count and fields
            redraw(self._task, completed=p["iterations"], total=p["budget"], **fields)
            self._bar.refresh()
            return
        now = time.monotonic()
        if now - self._printed >= self.period_s:
            self._printed = now
            self._plain(p, rate, eta)

    def _plain(self, p: dict, rate: float | None, eta: float | None) -> None:
        self._shown = p
        speed = "-- it/s" if rate is None else f"{rate:.1f} it/s"
        self.stream.write(
            f"run {p['run_id']} {p['scenario']} {p['status']}  iter {p['iterations']}/"
            f"{p['budget']}  {speed}  ETA {_clock(eta)}  validated {p['validated']}/"
            f"{p['solutions']}  in flight {p['jobs_in_flight']}  elapsed {p['elapsed_s']:.1f}s\n"
        )
        self.stream.flush()

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()
        elif self._last is not None and self._last is not self._shown:
            rate, eta = self.rate_eta(self._last)
            self._plain(self._last, rate, eta)  # the final state, always shown
