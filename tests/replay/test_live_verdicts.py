"""A sample bag's reference requests, fed to a LIVE plant + monitor of the same configuration (separate
processes over loopback DDS), give the recorded verdicts and margins; and ``cdpr-stability replay``
republishes the recorded verdicts with their original timing."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import DomainDescription, PlantConfiguration, ReferenceVerdict, StabilityMargin
from geometry_msgs.msg import PointStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from sample_bag_helpers import BAGS, PARAMS_FILE, REGENERATE, ROOT, read_sample, same_float, stamp_ns

sys.path.insert(0, str(ROOT / "tests" / "nodes"))
from ros_helpers import node_command  # noqa: E402

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
# PlantConfiguration field -> plant parameter (what the plant was configured with)
PLANT_FIELDS = ("controller", "omega0", "damping_ratio", "mass", "inertia", "radius", "friction", "mean_torque",
                "unilateral_cables", "rate_hz", "step_s")


def ros_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


@pytest.mark.timeout(90)
@pytest.mark.parametrize("name", sorted(BAGS))
def test_live_monitor_reproduces_the_recorded_verdicts_and_margins(name, ros_processes, test_node, tmp_path):
    bag = read_sample(name)
    recorded_config = bag.on("/cdpr/configuration")[0].msg
    recorded_domain = bag.on("/cdpr/domain")[0].msg
    recorded_requests = bag.on("/cdpr/reference_request")
    recorded_verdicts = [m.msg for m in bag.on("/cdpr/verdict")]

    plant_args = [f"{field}:={ros_literal(getattr(recorded_config, field))}" for field in PLANT_FIELDS]
    ros_processes.start(node_command("plant", *plant_args, params_file=PARAMS_FILE), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}", params_file=PARAMS_FILE),
                                  "monitor", cwd=ROOT)

    n = test_node.node
    configurations, domains, verdicts, margins = [], [], [], []
    n.create_subscription(PlantConfiguration, "/cdpr/configuration", configurations.append, LATCHED)
    n.create_subscription(DomainDescription, "/cdpr/domain", domains.append, LATCHED)
    n.create_subscription(ReferenceVerdict, "/cdpr/verdict", verdicts.append, 50)
    n.create_subscription(StabilityMargin, "/cdpr/margin", margins.append, 200)
    publisher = n.create_publisher(PointStamped, "/cdpr/reference_request", 10)
    failed = lambda: "domain computation failed" in monitor.log_path.read_text()  # noqa: E731
    assert test_node.spin_until(lambda: domains or failed(), 60.0) and domains, monitor.log_path.read_text()[-3000:]
    assert test_node.spin_until(lambda: publisher.get_subscription_count() > 0 and configurations, 10.0)

    # same plant configuration (the hash of every field that changes the dynamics) and the same domain
    assert configurations[-1].config_hash == recorded_config.config_hash
    assert domains[-1].domain_id == recorded_domain.domain_id, f"the live domain differs from {name}'s: {REGENERATE}"
    assert [len(b.vertices) for b in domains[-1].boundaries] == [len(b.vertices) for b in recorded_domain.boundaries]
    live_vertices = np.array([(p.x, p.y) for b in domains[-1].boundaries for p in b.vertices])
    recorded_vertices = np.array([(p.x, p.y) for b in recorded_domain.boundaries for p in b.vertices])
    assert np.abs(live_vertices - recorded_vertices).max() < 1e-9
    assert domains[-1].area == pytest.approx(recorded_domain.area, abs=1e-12)

    for recorded_request, expected in zip(recorded_requests, recorded_verdicts, strict=True):
        original = recorded_request.msg
        # re-stamped now, keeping the request's age as received (so the stale one is stale again)
        age_ns = recorded_request.log_time_ns - stamp_ns(original.header.stamp)
        now = n.get_clock().now().nanoseconds - age_ns
        msg = PointStamped()
        msg.header.stamp = Time(sec=now // 10**9, nanosec=now % 10**9)
        msg.header.frame_id = original.header.frame_id
        msg.point.x, msg.point.y, msg.point.z = original.point.x, original.point.y, original.point.z
        count = len(verdicts)
        publisher.publish(msg)
        assert test_node.spin_until(lambda: len(verdicts) > count, 10.0), "no verdict"
        live = verdicts[-1]
        where = f"{name}: request ({original.point.x}, {original.point.y}) [{original.header.frame_id}]"
        assert (live.accepted, live.clamped, live.reason, live.boundary_kind.value) == (
            expected.accepted, expected.clamped, expected.reason, expected.boundary_kind.value), where
        assert same_float(live.margin, expected.margin), (where, live.margin, expected.margin)
        assert (live.reference_in_force.x, live.reference_in_force.y) == (
            expected.reference_in_force.x, expected.reference_in_force.y), where
        assert live.domain_id == expected.domain_id, where
        test_node.spin_until(lambda: False, 0.15)  # at least one periodic margin of this reference in force

    # the periodic margins of every reference in force equal the recorded ones
    def by_reference(messages):
        table = {}
        for m in messages:
            if m.domain_id:
                table.setdefault((m.reference.x, m.reference.y), []).append(m)
        return table

    recorded_margins = by_reference([m.msg for m in bag.on("/cdpr/margin")])
    live_margins = by_reference(margins)
    assert set(recorded_margins) == set(live_margins) and len(live_margins) == 3  # 0.05, 0.10, centre
    for reference, expected_list in recorded_margins.items():
        for expected in expected_list[:1]:
            for live in live_margins[reference]:
                assert same_float(live.margin, expected.margin), (reference, live.margin, expected.margin)
                assert live.nearest_kind.value == expected.nearest_kind.value
                # the nearest point may be a tie (the centre is equidistant from symmetric boundary points):
                # check that it lies at the recorded distance instead of comparing coordinates
                distance = float(np.hypot(live.nearest_point.x - reference[0], live.nearest_point.y - reference[1]))
                assert same_float(distance, abs(expected.margin)), (reference, distance, expected.margin)
                assert live.inside == expected.inside
    assert monitor.poll() is None


@pytest.mark.timeout(60)
def test_replay_command_republishes_the_recorded_verdicts_with_their_timing(ros_env, test_node):
    bag = read_sample("pid_demo")
    recorded = bag.on("/cdpr/verdict")
    received, arrivals = [], []
    test_node.node.create_subscription(
        ReferenceVerdict, "/cdpr/verdict", lambda m: (received.append(m), arrivals.append(time.monotonic())), 50)
    proc = subprocess.Popen([sys.executable, "-m", "cdpr_stability.cli.main", "replay", str(bag.path),
                             "--topics", "/cdpr/verdict", "--domain-id", ros_env["ROS_DOMAIN_ID"]],
                            env=ros_env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert test_node.spin_until(lambda: len(received) >= len(recorded), 40.0), [m.reason for m in received]
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert f"published {len(recorded)} messages on 1 topics" in proc.stdout.read()
    for live, expected in zip(received, (r.msg for r in recorded), strict=True):
        assert (live.reason, live.accepted, live.boundary_kind.value) == (
            expected.reason, expected.accepted, expected.boundary_kind.value)
        assert same_float(live.margin, expected.margin, tol=0.0)  # the recorded bytes, unchanged
        assert stamp_ns(live.header.stamp) == stamp_ns(expected.header.stamp)
    recorded_gaps = np.diff([r.log_time_ns for r in recorded]) * 1e-9
    assert np.abs(np.diff(arrivals) - recorded_gaps).max() < 0.15, (np.diff(arrivals), recorded_gaps)
