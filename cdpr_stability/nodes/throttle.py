"""A rate-limited log line: a flood of the same event costs one log call per interval, and the count of
the lines not written is carried by the next one (nothing is dropped silently)."""

from __future__ import annotations

import time
from collections.abc import Callable


class ThrottledLog:
    """``log(text)`` writes at most one line per ``interval_s``, with "(N more not logged)" appended."""

    def __init__(self, write: Callable[[str], object], interval_s: float) -> None:
        self._write = write
        self.interval_s = interval_s
        self._next = 0.0
        self.suppressed = 0

    def __call__(self, text: str) -> bool:
        """Log ``text`` unless a line was written less than ``interval_s`` ago; True if written."""
        now = time.monotonic()
        if now < self._next:
            self.suppressed += 1
            return False
        more = f" ({self.suppressed} more not logged)" if self.suppressed else ""
        self.suppressed = 0
        self._next = now + self.interval_s
        self._write(text + more)
        return True
