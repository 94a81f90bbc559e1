"""Progress reporting on stderr: a redrawn bar on a TTY, otherwise one line per ``every`` seconds."""

from __future__ import annotations

import sys
import time


class Progress:
    """``Progress(total, label)(done, note)``; ``close()`` ends the bar's line."""

    def __init__(self, total: int, label: str, *, stream=None, every: float = 2.0, width: int = 30) -> None:
        self.total, self.label = max(int(total), 1), label
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every, self.width = every, width
        self.t0 = time.perf_counter()
        self._last = -1e9

    def __call__(self, done: int, note: str = "") -> None:
        now = time.perf_counter()
        el = now - self.t0
        if self.tty:
            n = int(self.width * done / self.total)
            bar = "#" * n + "-" * (self.width - n)
            self.stream.write(f"\r{self.label} [{bar}] {done}/{self.total} {el:5.1f}s {note[:40]:<40}")
            self.stream.flush()
        elif done >= self.total or now - self._last >= self.every:
            self._last = now
            self.stream.write(f"{self.label}: {done}/{self.total} done, {el:.1f} s{(' — ' + note) if note else ''}\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
