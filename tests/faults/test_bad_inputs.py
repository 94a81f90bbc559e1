"""Files, parameters and environment from outside are untrusted: one-line error, exit 2, bounded memory and
time, never a traceback (real processes, real files)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "cdpr_stability.cli.main"]
GIB = 1 << 30


def node_argv(name: str, *ros_args: str) -> list[str]:
    return [sys.executable, "-m", f"cdpr_stability.nodes.{name}", "--ros-args", "-r", "__ns:=/cdpr", *ros_args]


def run_measured(argv, env, *, timeout=60.0, address_space: int | None = None):
    """Run ``argv`` to its end; returns (returncode, stdout, stderr, max RSS [KiB], wall seconds).

    The RSS is the child's own (``wait4``), ``address_space`` caps its virtual memory (RLIMIT_AS)."""
    def limit():
        if address_space is not None:
            resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))

    started = time.monotonic()
    proc = subprocess.Popen(argv, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=limit)
    outputs: dict[str, bytes] = {}
    readers = [threading.Thread(target=lambda k=k, s=s: outputs.__setitem__(k, s.read()), daemon=True)
               for k, s in (("out", proc.stdout), ("err", proc.stderr))]
    for reader in readers:
        reader.start()
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - started > timeout:
            proc.kill()
            os.wait4(proc.pid, 0)
            raise AssertionError(f"{argv[2:4]} did not finish within {timeout} s")
        time.sleep(0.02)
    proc.returncode = os.waitstatus_to_exitcode(status)
    for reader in readers:
        reader.join(timeout=10)
    return (proc.returncode, outputs.get("out", b"").decode(errors="replace"),
            outputs.get("err", b"").decode(errors="replace"), usage.ru_maxrss, time.monotonic() - started)


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


# ------------------------------------------------------------------------------- 1. scenario files
SCENARIOS = {
    "binary": (None, "not a text file"),
    "huge": (None, "larger than 1024 KiB"),
    "not_a_mapping": ("- hold: {duration: 1}\n", "expected a mapping with 'segments', got list"),
    "malformed": ("segments:\n  - step: {to: [0, 0]\n  - hold: 3\n", ":3:3: invalid YAML"),
    "wrong_type": ("segments:\n  - step: {to: [0, 0], hold: soon}\n", "hold: expected a number, got 'soon'"),
    "hold_1e308": ("segments:\n  - hold: {duration: 1e308}\n", "duration: must be a finite number >= 0 and <= 1e+06"),
    "rate_1e9": ("rate_hz: 1e9\nsegments:\n  - step: {to: [0, 0], hold: 1e308}\n", "rate_hz: must be a finite number > 0"),
    "too_many_requests": ("rate_hz: 1000\nsegments:\n" + "  - circle: {radius: 0.05, period: 10, duration: 1e5}\n" * 5,
                          "more than 100000 requests at 1000 Hz"),
    "negative": ("segments:\n  - ramp: {to: [0.1, 0], duration: -1}\n", "must be a finite number >= 0"),
    "nan_rate": ("rate_hz: .nan\nsegments:\n  - step: {to: [0, 0]}\n", "rate_hz: must be a finite number > 0"),
    "inf_radius": ("segments:\n  - circle: {radius: .inf, period: 1, duration: 1}\n", "radius: must be a finite"),
    "inf_phase": ("segments:\n  - circle: {radius: 1, period: 1, duration: 1, phase_deg: .inf}\n",
                  "phase_deg: must be a finite number"),
    "million_segments": (None, "larger than 1024 KiB"),
    "many_segments": ("segments:\n" + "  - hold: {duration: 1}\n" * 10_001, "10001 segments, at most 10000"),
    "deep": ("segments: " + "[" * 100_000 + "]" * 100_000 + "\n", "nested too deeply"),
}


def _scenario_file(tmp_path: Path, case: str) -> Path:
    path = tmp_path / f"{case}.yaml"
    text, _ = SCENARIOS[case]
    if case == "binary":
        path.write_bytes(bytes(range(256)) * 64)
    elif case == "huge":
        with path.open("wb") as stream:
            stream.write(b"segments:\n")
            chunk = b"  - step: {to: [0.01, 0.0], hold: 1}\n" * 100_000
            while stream.tell() < 50 * 1024 * 1024:
                stream.write(chunk)
    elif case == "million_segments":
        path.write_text("segments:\n" + "  - step: {to: [0, 0]}\n" * 2_000_000)
    else:
        path.write_text(text)
    return path


@pytest.mark.parametrize("case", sorted(SCENARIOS))
def test_up_refuses_a_bad_scenario_file_in_one_line_bounded(ros_env, tmp_path, case):
    path = _scenario_file(tmp_path, case)
    code, _, stderr, _, wall = run_measured(CLI + ["up", "--scenario", str(path), "--log-dir", str(tmp_path / "l")],
                                            ros_env, timeout=60, address_space=GIB)
    line = one_line(stderr)
    assert code == 2, stderr
    assert SCENARIOS[case][1] in line and str(path) in line, line
    assert wall < 20
    assert not (tmp_path / "l").exists()  # nothing started


@pytest.mark.parametrize("case", ["hold_1e308", "rate_1e9", "too_many_requests", "huge", "binary", "not_a_mapping"])
def test_scenario_player_refuses_a_bad_scenario_file_in_one_line_bounded(ros_env, tmp_path, case):
    path = _scenario_file(tmp_path, case)
    code, _, stderr, rss_kib, wall = run_measured(node_argv("scenario_player", "-p", f"scenario_file:={path}"),
                                                  ros_env, timeout=60)
    line = one_line(stderr)
    assert code == 2 and line.startswith("scenario_player: ") and SCENARIOS[case][1] in line, stderr
    assert rss_kib < 400 * 1024, rss_kib  # an rclpy process is ~150 MB; 1e9 Hz x 1e308 s once reached 15 GB
    assert wall < 30
