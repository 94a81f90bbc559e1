"""Helpers of the CLI tests: the command run as a user runs it (a child process, loopback ROS env)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from cdpr_stability.rosenv import child_environment

REPO = Path(__file__).resolve().parents[2]


def run(*argv, timeout: float = 180) -> subprocess.CompletedProcess:
    """``cdpr-stability ARGV`` from the checkout, output captured as text."""
    return subprocess.run([sys.executable, "-m", "cdpr_stability.cli.main", *map(str, argv)], cwd=REPO,
                          env=child_environment(0), capture_output=True, text=True, timeout=timeout)


def run_json(*argv, timeout: float = 180) -> dict:
    """``cdpr-stability ARGV --json``, which must succeed, parsed."""
    proc = run(*argv, "--json", timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)
