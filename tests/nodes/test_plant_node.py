"""The plant node as a separate process over loopback DDS."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from cdpr_stability_msgs.msg import PlantConfiguration, PlantState
from geometry_msgs.msg import PointStamped, PoseStamped
from std_srvs.srv import Trigger

sys.path.insert(0, str(Path(__file__).parent))
from ros_helpers import LATCHED, ROOT, StandInMonitor, node_command, set_parameter  # noqa: E402


@pytest.fixture
def plant(ros_processes):
    return ros_processes.start(node_command("plant", "time_scale:=20.0", "rate_hz:=50.0"), "plant", cwd=ROOT)


def collect(test_node, msg_type, topic, qos=10):
    received = []
    test_node.node.create_subscription(msg_type, topic, received.append, qos)
    return received


def send_reference(test_node, x, y):
    """Drive the plant as its monitor would (a stand-in node named monitor, a generous square domain)."""
    configurations = collect(test_node, PlantConfiguration, "/cdpr/configuration", LATCHED)
    assert test_node.spin_until(lambda: configurations, 30.0)
    monitor = StandInMonitor(test_node, configurations[-1].config_hash)
    monitor.send(x, y)
    return monitor


def test_publishes_state_pose_and_latched_configuration(plant, test_node):
    states = collect(test_node, PlantState, "/cdpr/state")
    poses = collect(test_node, PoseStamped, "/cdpr/pose")
    assert test_node.spin_until(lambda: len(states) >= 5 and poses, 30.0)
    configurations = collect(test_node, PlantConfiguration, "/cdpr/configuration", LATCHED)  # late joiner
    assert test_node.spin_until(lambda: configurations, 10.0)
    config = configurations[0]
    assert (config.controller, config.omega0, config.mass, config.radius) == ("pid", 0.5, 1.0, 0.05)
    assert len(config.config_hash) == 16
    state = states[-1]
    assert state.controller == "pid" and state.status == PlantState.STATUS_OK
    assert state.header.frame_id == "cdpr_base"
    # At rest at the centre every cable carries C_moy / R = 1 N.
    assert list(state.cable_tensions) == pytest.approx([1.0, 1.0, 1.0], abs=1e-9)
    assert states[-1].sim_time > states[0].sim_time


def test_reference_moves_the_plant_and_reset_brings_it_back(plant, test_node):
    states = collect(test_node, PlantState, "/cdpr/state")
    assert test_node.spin_until(lambda: states, 30.0)
    send_reference(test_node, 0.04, -0.02)
    # PID has no static error: after ~60 simulated seconds (3 s wall at 20x) it sits on the reference.
    assert test_node.spin_until(lambda: states[-1].sim_time > states[0].sim_time + 60.0, 30.0)
    last = states[-1]
    assert (last.reference.x, last.reference.y) == (0.04, -0.02)
    assert math.hypot(last.position.x - 0.04, last.position.y + 0.02) < 1e-3
    client = test_node.node.create_client(Trigger, "/cdpr/reset")
    assert test_node.spin_until(client.service_is_ready, 10.0)
    future = client.call_async(Trigger.Request())
    assert test_node.spin_until(future.done, 10.0) and future.result().success
    count = len(states)
    assert test_node.spin_until(lambda: len(states) > count + 2, 10.0)
    assert abs(states[-1].sim_time) < 5.0


def test_reaching_a_winder_stops_integration_without_nan(plant, test_node):
    states = collect(test_node, PlantState, "/cdpr/state")
    send_reference(test_node, 0.3, 0.0)  # far beyond the Hopf boundary: the platform runs away
    assert test_node.spin_until(lambda: states and states[-1].status != PlantState.STATUS_OK, 40.0)
    stopped = states[-1]
    assert stopped.status in (PlantState.STATUS_WINDER_REACHED, PlantState.STATUS_LEFT_WORKSPACE)
    count = len(states)
    assert test_node.spin_until(lambda: len(states) > count + 3, 10.0)
    for state in states[count:]:
        assert math.isfinite(state.position.x) and math.isfinite(state.position.y)
        assert (state.position.x, state.position.y) == (stopped.position.x, stopped.position.y)


@pytest.mark.parametrize("name, value", [("mass", -1.0), ("controller", "lqr"), ("omega0", 1e6), ("mass", "heavy"),
                                         ("rate_hz", 10.0)])
def test_bad_parameter_is_refused_and_the_node_keeps_running(plant, test_node, name, value):
    states = collect(test_node, PlantState, "/cdpr/state")
    assert test_node.spin_until(lambda: states, 30.0)
    result = set_parameter(test_node, "/cdpr/plant", name, value)
    assert not result.successful
    assert result.reason
    count = len(states)
    assert test_node.spin_until(lambda: len(states) > count + 3, 10.0)
    assert states[-1].controller == "pid" and states[-1].status == PlantState.STATUS_OK


def test_valid_reconfiguration_is_applied_and_republished(plant, test_node):
    configurations = collect(test_node, PlantConfiguration, "/cdpr/configuration", LATCHED)
    assert test_node.spin_until(lambda: configurations, 30.0)
    result = set_parameter(test_node, "/cdpr/plant", "controller", "pd")
    assert result.successful, result.reason
    assert test_node.spin_until(lambda: configurations[-1].controller == "pd", 10.0)
    assert configurations[-1].config_hash != configurations[0].config_hash


def test_a_reference_from_another_node_or_outside_the_domain_is_not_followed(plant, test_node):
    """Defence in depth: only the namespace's monitor is followed, and only inside its latest domain."""
    states = collect(test_node, PlantState, "/cdpr/state")
    monitor = send_reference(test_node, 0.04, 0.0)
    assert test_node.spin_until(lambda: states and states[-1].reference.x == 0.04, 20.0)
    assert states[-1].reference_status == PlantState.REFERENCE_FOLLOWED
    monitor.send(0.46, 0.0)             # outside the stand-in's square (half-side 0.45)
    assert test_node.spin_until(lambda: states[-1].reference_status == PlantState.REFERENCE_IGNORED_OUTSIDE, 10.0)
    assert states[-1].reference.x == 0.04 and "outside domain" in states[-1].reference_status_text
    monitor.send(float("nan"), 0.0)
    assert test_node.spin_until(lambda: states[-1].reference_status == PlantState.REFERENCE_IGNORED_NOT_FINITE, 10.0)
    rogue = test_node.node.create_publisher(PointStamped, "/cdpr/reference", LATCHED)
    msg = PointStamped()
    msg.point.x = 0.3
    rogue.publish(msg)
    assert test_node.spin_until(lambda: states[-1].reference_status == PlantState.REFERENCE_IGNORED_PUBLISHER, 10.0)
    assert "/test_" in states[-1].reference_status_text
    test_node.spin_until(lambda: False, 1.0)
    assert all(s.reference.x == 0.04 for s in states[-20:])
    # the rogue gone, the monitor is followed again
    test_node.node.destroy_publisher(rogue)
    test_node.spin_until(lambda: False, 0.5)
    monitor.send(0.05, 0.0)
    assert test_node.spin_until(lambda: states[-1].reference.x == 0.05, 10.0)
    monitor.close()


def test_the_state_carries_the_configuration_hash(plant, test_node):
    states = collect(test_node, PlantState, "/cdpr/state")
    configurations = collect(test_node, PlantConfiguration, "/cdpr/configuration", LATCHED)
    assert test_node.spin_until(lambda: states and configurations, 30.0)
    assert states[-1].config_hash == configurations[-1].config_hash
    assert set_parameter(test_node, "/cdpr/plant", "omega0", 0.6).successful
    assert test_node.spin_until(lambda: states[-1].config_hash != configurations[0].config_hash, 10.0)
    assert test_node.spin_until(lambda: configurations[-1].config_hash == states[-1].config_hash, 10.0)
