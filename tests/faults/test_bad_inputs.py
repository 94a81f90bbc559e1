"""Files, parameters and environment from outside are untrusted: one-line error, exit 2, bounded memory and
time, never a traceback (real processes, real files)."""

from __future__ import annotations

import os
import resource
import signal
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


def _peak_rss_kib(pid: int, argv) -> int | None:
    """VmHWM [KiB] of ``pid`` once it runs ``argv`` (its own memory after exec), None before or after."""
    try:
        if Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[:len(argv)] != [os.fsencode(a) for a in argv]:
            return None       # still the forked copy of this test process
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


def run_measured(argv, env, *, timeout=60.0, address_space: int | None = None):
    """Run ``argv`` to its end; returns (returncode, stdout, stderr, max RSS [KiB], wall seconds).

    The RSS is the peak of the child's own memory after exec (VmHWM, read while it runs): ``wait4``'s
    ru_maxrss also counts the copy of this test process the child was forked from, which grows with the
    tests run before.  ``address_space`` caps the child's virtual memory (RLIMIT_AS)."""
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
    peak = 0
    while True:
        peak = max(peak, _peak_rss_kib(proc.pid, argv) or 0)
        pid, status, _usage = os.wait4(proc.pid, os.WNOHANG)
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
    assert peak > 0, f"{argv[2:4]}: its memory was never sampled"   # a measurement that cannot pass by default
    return (proc.returncode, outputs.get("out", b"").decode(errors="replace"),
            outputs.get("err", b"").decode(errors="replace"), peak, time.monotonic() - started)


def one_line(stderr: str, *, logs: bool = False) -> str:
    """The one error line of ``stderr`` (``logs``: rclpy's ``[INFO]`` / ``[WARN]`` lines may come before)."""
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip() and not (logs and line.startswith("["))]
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


# ------------------------------------------------------------------------------ 2. params files
NODES = ("plant", "monitor", "recorder", "scenario_player", "replay")
PARAMS_CASES = {
    # case: (text or None, what the one line says)
    "string_for_float": ("{node}:\n  ros__parameters:\n    {float_param}: fast\n", "expected a double, got string"),
    "unknown": ("{node}:\n  ros__parameters:\n    no_such_parameter: 3\n", "unknown parameter 'no_such_parameter'"),
    "out_of_range": ("{node}:\n  ros__parameters:\n    {float_param}: -1.0e9\n", "out of range"),
    "not_a_params_file": ("- 1\n- 2\n", "not a ROS params file"),
    "malformed": ("{node}:\n  ros__parameters: {{a: 1\n", "invalid YAML"),
    "missing": (None, "No such file or directory"),
    "binary": (None, "not a text file"),
}
FLOAT_PARAM = {"plant": "omega0", "monitor": "safety_margin", "recorder": "flush_period_s",
               "scenario_player": "time_scale", "replay": "rate"}
NODE_ARGS = {"scenario_player": ("-p", "scenario_file:=" + str(ROOT / "config" / "demo_scenario.yaml")),
             "replay": ("-p", "bag:=" + str(ROOT / "bags" / "samples" / "pid_demo"))}


def _params_file(tmp_path: Path, case: str, node: str) -> Path:
    path = tmp_path / f"{node}_{case}.yaml"
    text, _ = PARAMS_CASES[case]
    if case == "binary":
        path.write_bytes(b"\x00\xff" * 500)
    elif text is not None:
        path.write_text(text.format(node=f"/cdpr/{node}", float_param=FLOAT_PARAM[node]))
    return path


@pytest.mark.parametrize("case", sorted(PARAMS_CASES))
@pytest.mark.parametrize("node", NODES)
def test_a_bad_params_file_is_one_line_naming_node_and_parameter_exit_2(ros_env, tmp_path, node, case):
    path = _params_file(tmp_path, case, node)
    argv = node_argv(node, *NODE_ARGS.get(node, ()), "--params-file", str(path),
                     "-p", f"output_dir:={tmp_path / 'bags'}") if node == "recorder" else \
        node_argv(node, *NODE_ARGS.get(node, ()), "--params-file", str(path))
    code, _, stderr, _, _ = run_measured(argv, ros_env, timeout=60)
    line = one_line(stderr, logs=True)
    assert code == 2, stderr
    assert line.startswith(f"{node}: ") and PARAMS_CASES[case][1] in line, line
    if case in ("string_for_float", "out_of_range"):
        assert repr(FLOAT_PARAM[node]) in line and str(path) in line, line
    assert not (tmp_path / "bags").exists()


@pytest.mark.parametrize("case", sorted(PARAMS_CASES))
def test_up_checks_the_params_file_before_starting_anything(ros_env, tmp_path, case):
    path = _params_file(tmp_path, case, "plant")
    code, stdout, stderr, _, wall = run_measured(
        CLI + ["up", "--params", str(path), "--log-dir", str(tmp_path / "logs"), "--no-record", "--duration", "20"],
        ros_env, timeout=60)
    line = one_line(stderr)
    assert code == 2 and PARAMS_CASES[case][1] in line and line.startswith("up: "), stderr
    assert "plant" in line or case in ("not_a_params_file", "malformed", "missing", "binary"), line
    assert not (tmp_path / "logs" / "plant.log").exists()  # no node was started
    assert wall < 20


# ------------------------------------------------------------------------------------- 3. replay
def _bag_case(tmp_path: Path, case: str) -> Path:
    sample = ROOT / "bags" / "samples" / "pid_demo"
    mcap = sorted(sample.glob("*.mcap"))[0]
    path = tmp_path / case
    if case == "truncated":
        data = mcap.read_bytes()
        path = tmp_path / "truncated.mcap"
        path.write_bytes(data[: len(data) // 2])
    elif case == "garbage":
        path = tmp_path / "garbage.mcap"
        path.write_bytes(bytes(range(256)) * 40)
    elif case == "empty_file":
        path = tmp_path / "empty.mcap"
        path.write_bytes(b"")
    elif case == "empty_dir":
        path.mkdir()
    elif case == "broken_metadata":
        path.mkdir()
        (path / mcap.name).write_bytes(mcap.read_bytes())
        (path / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2\n")
    elif case == "metadata_not_rosbag2":
        path.mkdir()
        (path / mcap.name).write_bytes(mcap.read_bytes())
        (path / "metadata.yaml").write_text("- just a list\n")
    elif case == "huge_chunk_length":
        import struct

        path = tmp_path / "forged.mcap"
        header = struct.pack("<BQ", 0x01, 8) + struct.pack("<I", 4) + b"ros2" + struct.pack("<I", 0)
        path.write_bytes(b"\x89MCAP0\r\n" + header + struct.pack("<BQ", 0x06, 2**40) + b"\0" * 64)
    elif case == "unknown_types":
        from cdpr_stability.bag import BagWriter

        writer = BagWriter(path, compression="none")
        writer.add_topic("/cdpr/mystery", "no_such_pkg/msg/Mystery", [], allow_missing_schema=True)
        writer.write("/cdpr/mystery", b"\x00\x01\x00\x00abcd", 1, 1)
        writer.close()
    elif case == "nonexistent":
        pass
    return path


BAG_CASES = {"truncated": "not a readable MCAP file", "garbage": "not a readable MCAP file",
             "empty_file": "empty file", "empty_dir": "has no .mcap file", "broken_metadata": "invalid YAML",
             "metadata_not_rosbag2": "not rosbag2 metadata", "huge_chunk_length": "not a readable MCAP file",
             "unknown_types": "no message type of the bag is known", "nonexistent": "no bag at"}


@pytest.mark.parametrize("case", sorted(BAG_CASES))
@pytest.mark.parametrize("entry", ["cli", "node"])
def test_replay_of_a_bad_bag_is_one_line_exit_2_bounded(ros_env, tmp_path, case, entry):
    path = _bag_case(tmp_path, case)
    argv = CLI + ["replay", str(path), "--domain-id", ros_env["ROS_DOMAIN_ID"]] if entry == "cli" else \
        node_argv("replay", "-p", f"bag:={path}")
    code, _, stderr, rss_kib, wall = run_measured(argv, ros_env, timeout=60)
    line = one_line(stderr, logs=entry == "node")
    assert code == 2 and line.startswith("replay: ") and BAG_CASES[case] in line, stderr
    assert rss_kib < 400 * 1024 and wall < 30


# ---------------------------------------------------------------------------- 4. ROS_DOMAIN_ID
@pytest.mark.parametrize("value", ["300", "-1", "abc"])
@pytest.mark.parametrize("node", NODES)
def test_every_node_refuses_an_exported_domain_id_out_of_range(ros_env, node, value):
    code, _, stderr, _, _ = run_measured(node_argv(node, *NODE_ARGS.get(node, ())),
                                         dict(ros_env, ROS_DOMAIN_ID=value), timeout=60)
    line = one_line(stderr)
    assert code == 2 and line == f"{node}: ROS_DOMAIN_ID={value!r}: must be an integer in [0, 101] " \
                                  "(LOCALHOST discovery)", stderr


# ------------------------------------------------------------------ 6. a second SIGINT at shutdown
def _start(argv, env, log: Path):
    return subprocess.Popen(argv, env=env, cwd=ROOT, stdout=log.open("w"), stderr=subprocess.STDOUT)


def _wait_for(log: Path, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while text not in log.read_text() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert text in log.read_text(), log.read_text()


def test_a_second_sigint_during_destroy_node_is_ignored(ros_env, tmp_path):
    log = tmp_path / "slow.log"
    proc = _start([sys.executable, str(ROOT / "tests" / "faults" / "slow_shutdown_node.py"), "1.0"], ros_env, log)
    _wait_for(log, "ready", 30)
    proc.send_signal(signal.SIGINT)
    _wait_for(log, "destroying", 10)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0, log.read_text()
    assert "Traceback" not in log.read_text() and "destroyed" in log.read_text(), log.read_text()


READY = {"plant": "plant running", "monitor": "waiting for the configuration of", "recorder": "recording"}


@pytest.mark.parametrize("delay_s", [0.0, 0.01, 0.05])
@pytest.mark.parametrize("node", ["plant", "monitor", "recorder"])
def test_two_sigints_in_quick_succession_stop_a_node_cleanly(ros_env, tmp_path, node, delay_s):
    log = tmp_path / f"{node}.log"
    extra = ("-p", f"output_dir:={tmp_path}", "-p", "bag_name:=bag", "-p", "flush_period_s:=0.05") \
        if node == "recorder" else ()
    proc = _start(node_argv(node, *extra), ros_env, log)
    try:
        _wait_for(log, READY[node], 60)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        time.sleep(delay_s)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0, log.read_text()
    finally:   # never leave a node behind on the session's domain (a stray monitor faults every later test)
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert "Traceback" not in log.read_text(), log.read_text()
    if node == "recorder":
        import yaml
        from rosbags.highlevel import AnyReader

        metadata = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert metadata["relative_file_paths"] and "topics_with_message_count" in metadata
        with AnyReader([tmp_path / "bag"]) as reader:  # rosbags reads it: a complete, closed bag
            assert sum(1 for _ in reader.messages()) == sum(c.msgcount for c in reader.connections)
