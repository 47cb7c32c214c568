"""Rate-limited warnings: a flood of bad messages costs a few log lines, not a full disk.

``RateLimitedLog.warn(category, text)`` logs the first event of a category at once and
then at most one line per ``period_s`` seconds per category; that line says how many
events of the category were suppressed since the last one. Counting is the caller's
business (the counters are what ``locoman status`` shows); this only bounds the log.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

DEFAULT_PERIOD_S = 10.0


class RateLimitedLog:
    """At most one warning per category and period; the next one reports the suppressed."""

    def __init__(
        self,
        logger: logging.Logger,
        period_s: float = DEFAULT_PERIOD_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.logger, self.period_s, self.clock = logger, period_s, clock
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warn(self, category: str, text: str, *args: object) -> bool:
        """Log ``text % args`` unless ``category`` was logged less than a period ago."""
        now = self.clock()
        last = self._last.get(category)
        if last is not None and now - last < self.period_s:
            self._suppressed[category] = self._suppressed.get(category, 0) + 1
            return False
        self._last[category] = now
        skipped = self._suppressed.pop(category, 0)
        if skipped:
            text += f" (and {skipped} more {category} in the last {now - last:.0f} s)"
        self.logger.warning(text, *args)
        return True
