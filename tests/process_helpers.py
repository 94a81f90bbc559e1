"""Helpers for tests that start child processes (no ROS import: the root conftest uses it)."""

from __future__ import annotations

import signal
import subprocess
from collections.abc import Iterable


def stop_processes(processes: Iterable[subprocess.Popen], timeout: float = 10.0) -> None:
    """Stop child processes as a user would: SIGINT to every one still running first (so they shut down
    together), then wait for each; one that does not exit within ``timeout`` s is killed."""
    processes = list(processes)
    for proc in processes:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in processes:
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=timeout)
