"""A rate-limited log line: a flood of the same event costs one log call per interval, and the count of
the lines not written is carried by the next one (nothing is dropped silently)."""

from __future__ import annotations

import time


class ThrottledLog:
    """``log(text)`` writes at most one line per ``interval_s`` at ``severity`` ('info', 'warn' or 'error')
    on an rclpy logger, with "(N more not logged)" appended."""

    def __init__(self, logger, severity: str, interval_s: float) -> None:
        if severity not in ("info", "warn", "error"):
            raise ValueError(f"severity must be info, warn or error, got {severity!r}")
        self._logger = logger
        self.severity = severity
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
        # one call site per severity: rclpy pins the severity of each call site and raises on a change
        if self.severity == "error":
            self._logger.error(text + more)
        elif self.severity == "warn":
            self._logger.warning(text + more)
        else:
            self._logger.info(text + more)
        return True
