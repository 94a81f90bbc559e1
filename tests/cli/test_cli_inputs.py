"""The CLI's outside inputs: an exported ROS_DOMAIN_ID, a reader that closes stdout early (real processes)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "cdpr_stability.cli.main"]


def _env(ros_env, **overrides):
    return dict(ros_env, **overrides)


def _one_line_error(out, code=2):
    assert out.returncode == code, out.stdout + out.stderr
    assert "Traceback" not in out.stderr, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr
    return lines[0]


@pytest.mark.parametrize("value", ["300", "-1", "abc", "102"])
@pytest.mark.parametrize("command", [["up", "--duration", "1", "--no-record"], ["replay", "bag_dir"],
                                     ["demo", "--time-scale", "20"]])
def test_an_exported_domain_id_out_of_range_is_one_line_and_exit_2(ros_env, tmp_path, value, command):
    command = [c if c != "bag_dir" else str(tmp_path) for c in command]
    if command[0] == "demo":
        command += ["--out", str(tmp_path / "out")]
    out = subprocess.run(CLI + command, env=_env(ros_env, ROS_DOMAIN_ID=value), cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    line = _one_line_error(out)
    assert "ROS_DOMAIN_ID" in line and repr(value) in line and "[0, 101]" in line
    assert not (tmp_path / "out").exists()  # refused before doing anything


def test_the_domain_id_option_is_checked_the_same_way(ros_env):
    out = subprocess.run(CLI + ["up", "--domain-id", "300"], env=ros_env, cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "--domain-id='300': must be an integer in [0, 101]" in out.stderr


def test_demo_honours_an_exported_domain_id(ros_env, tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("segments:\n  - hold: {duration: 1}\n")
    proc = subprocess.Popen(CLI + ["demo", "--out", str(tmp_path / "out"), "--scenario", str(scenario)],
                            env=_env(ros_env, ROS_DOMAIN_ID="37"), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        header = ""
        deadline = time.monotonic() + 60
        while "===" not in header and time.monotonic() < deadline:
            header = proc.stdout.readline()
            if not header and proc.poll() is not None:
                break
        assert "domain 37," in header, header
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("pipeline, statuses", [
    ("{cli} domain --json | head -c 10", {0, 141}),
    ("{cli} ray --angle 0 --angle 90 | head -1", {0, 141}),
    ("{cli} ray --angle 0 | true", {141}),  # the reader is gone before the first write: always EPIPE
    ("{cli} domain --json | true", {141}),
])
def test_a_closed_stdout_ends_the_command_quietly(ros_env, pipeline, statuses):
    cli = " ".join(CLI)
    script = f"set -o pipefail; {pipeline.format(cli=cli)} >/dev/null; echo status=$?"
    out = subprocess.run(["bash", "-c", script], env=ros_env, cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert "Traceback" not in out.stderr and "BrokenPipeError" not in out.stderr, out.stderr
    assert out.stderr.strip() == "", out.stderr
    assert out.stdout.strip() in {f"status={s}" for s in statuses}, out.stdout


def test_demo_checks_its_params_file_before_starting_anything(ros_env, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("/cdpr/plant:\n  ros__parameters:\n    omega0: fast\n")
    out = subprocess.run(CLI + ["demo", "--params", str(params), "--out", str(tmp_path / "out")], env=ros_env,
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    line = _one_line_error(out)
    assert "plant" in line and "'omega0'" in line and "expected a double" in line
    assert not (tmp_path / "out").exists()
