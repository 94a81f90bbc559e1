"""Replay: record a short bag with the recorder, replay it in a separate process, compare what arrives."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cdpr_stability_msgs.msg import PlantConfiguration, PlantState

from cdpr_stability.bag import BagReader
from cdpr_stability.nodes.topics import LATCHED

ROOT = Path(__file__).resolve().parents[2]


def node(module: str, *parameters: str) -> list[str]:
    argv = [sys.executable, "-m", f"cdpr_stability.nodes.{module}", "--ros-args", "-r", "__ns:=/cdpr"]
    for parameter in parameters:
        argv += ["-p", parameter]
    return argv


def stop(proc, timeout=15):
    proc.send_signal(signal.SIGINT)
    return proc.wait(timeout=timeout)


@pytest.fixture
def recorded_bag(ros_processes, tmp_path, test_node):
    """~3 s of plant state at 20 Hz plus its latched configuration."""
    states = []
    test_node.node.create_subscription(PlantState, "/cdpr/state", states.append, 10)
    recorder = ros_processes.start(node("recorder", f"output_dir:={tmp_path}", "bag_name:=run",
                                        "topics:=[state,configuration]", "discovery_period_s:=0.1"),
                                   "recorder", cwd=ROOT)
    plant = ros_processes.start(node("plant", "rate_hz:=20.0", "time_scale:=5.0"), "plant", cwd=ROOT)
    assert test_node.spin_until(lambda: len(states) >= 2, 30.0), plant.log_path.read_text()

    def subscribed():
        log = recorder.log_path.read_text()
        return "recording /cdpr/state [" in log and "recording /cdpr/configuration [" in log

    assert test_node.spin_until(subscribed, 30.0), recorder.log_path.read_text()
    test_node.spin_until(lambda: False, 3.0)
    assert stop(plant) == 0
    time.sleep(0.3)
    assert stop(recorder) == 0, recorder.log_path.read_text()
    return tmp_path / "run"


def test_replay_republishes_the_same_messages_with_their_timing_and_latched_qos(
        recorded_bag, ros_processes, test_node):
    with BagReader(recorded_bag) as bag:
        recorded = list(bag.messages(["/cdpr/state"]))
        assert bag.topics["/cdpr/configuration"].message_count == 1
    assert len(recorded) >= 40
    recorded_times = np.array([m.log_time_ns for m in recorded]) * 1e-9

    arrivals, received = [], []

    def on_state(msg):
        arrivals.append(time.monotonic())
        received.append(msg)

    test_node.node.create_subscription(PlantState, "/cdpr/state", on_state, 50)
    replay = ros_processes.start(node("replay", f"bag:={recorded_bag}", "linger_s:=5.0",
                                      "wait_for_subscribers_s:=10.0"), "replay", cwd=ROOT)
    assert test_node.spin_until(lambda: len(received) >= len(recorded), 30.0), replay.log_path.read_text()
    test_node.spin_until(lambda: False, 0.3)  # nothing extra arrives
    assert len(received) == len(recorded)
    # same content, in order
    assert [m.sim_time for m in received] == pytest.approx(
        [m.sim_time for m in (_state(r) for r in recorded)])
    # similar timing: total span and median inter-arrival within 20 %
    recorded_span = recorded_times[-1] - recorded_times[0]
    replay_span = arrivals[-1] - arrivals[0]
    assert replay_span == pytest.approx(recorded_span, rel=0.2)
    assert np.median(np.diff(arrivals)) == pytest.approx(np.median(np.diff(recorded_times)), rel=0.2)

    # the latched configuration is offered transient local again: a late joiner still gets it
    configurations = []
    test_node.node.create_subscription(PlantConfiguration, "/cdpr/configuration", configurations.append, LATCHED)
    assert test_node.spin_until(lambda: configurations, 4.0)
    assert configurations[0].controller == "pid"
    assert replay.wait(timeout=15) == 0
    assert "published" in replay.log_path.read_text()


def test_replay_cli_rate_and_topic_selection(recorded_bag, ros_env, test_node):
    import subprocess

    received, arrivals = [], []
    test_node.node.create_subscription(PlantState, "/cdpr/state",
                                       lambda m: (received.append(m), arrivals.append(time.monotonic())), 50)
    with BagReader(recorded_bag) as bag:
        recorded = list(bag.messages(["/cdpr/state"]))
    span = (recorded[-1].log_time_ns - recorded[0].log_time_ns) * 1e-9
    proc = subprocess.Popen([sys.executable, "-m", "cdpr_stability.cli.main", "replay", str(recorded_bag),
                             "--rate", "2", "--topics", "/cdpr/state", "--domain-id", ros_env["ROS_DOMAIN_ID"]],
                            env=ros_env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert test_node.spin_until(lambda: len(received) >= len(recorded), 30.0)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    output = proc.stdout.read()
    assert f"published {len(recorded)} messages on 1 topics" in output
    assert arrivals[-1] - arrivals[0] == pytest.approx(span / 2, rel=0.25)


def test_replay_of_a_missing_bag_exits_2(ros_env, tmp_path):
    import subprocess

    out = subprocess.run(node("replay", f"bag:={tmp_path / 'nope'}"), env=ros_env, cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "no bag at" in out.stderr


def _state(message):
    from rclpy.serialization import deserialize_message

    return deserialize_message(message.data, PlantState)
