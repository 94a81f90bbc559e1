"""Plant + monitor + recorder as separate processes: an inside request moves the plant, an outside one is
rejected and the plant stays, and the bag (read back with rosbags) holds every message published."""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path

from cdpr_stability_msgs.msg import DomainDescription, PlantState, ReferenceVerdict
from geometry_msgs.msg import PointStamped

sys.path.insert(0, str(Path(__file__).parent))
from ros_helpers import LATCHED, ROOT, node_command  # noqa: E402


def _deserialize(raw: bytes, msg_type):
    from rclpy.serialization import deserialize_message

    return deserialize_message(raw, msg_type)


def test_inside_moves_outside_rejected_and_the_bag_holds_every_message(ros_processes, test_node, tmp_path):
    recorder = ros_processes.start(
        node_command("recorder", f"output_dir:={tmp_path}", "bag_name:=e2e", "flush_period_s:=0.2"),
        "recorder", cwd=ROOT)
    ros_processes.start(node_command("plant", "time_scale:=10.0", "rate_hz:=50.0"), "plant", cwd=ROOT)
    ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}"), "monitor", cwd=ROOT)
    node = test_node.node
    states: list[PlantState] = []
    verdicts: list[ReferenceVerdict] = []
    domains: list[DomainDescription] = []
    node.create_subscription(PlantState, "/cdpr/state", states.append, 100)
    node.create_subscription(ReferenceVerdict, "/cdpr/verdict", verdicts.append, 100)
    node.create_subscription(DomainDescription, "/cdpr/domain", domains.append, LATCHED)
    requests = node.create_publisher(PointStamped, "/cdpr/reference_request", 10)
    assert test_node.spin_until(lambda: domains and states, 120.0)
    # monitor and recorder both subscribed before the first request: every request must be recorded
    assert test_node.spin_until(lambda: requests.get_subscription_count() >= 2, 30.0)

    def recorder_subscribed(topic: str) -> bool:
        return any(info.node_name == "recorder" for info in node.get_subscriptions_info_by_topic(topic))

    assert test_node.spin_until(lambda: all(map(recorder_subscribed, ("/cdpr/verdict", "/cdpr/state"))), 30.0)
    test_node.spin_until(lambda: False, 0.5)  # matching completes after the graph shows the subscription

    def request(x: float, y: float) -> ReferenceVerdict:
        msg = PointStamped()
        msg.header.frame_id = "cdpr_base"
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.point.x, msg.point.y = x, y
        count = len(verdicts)
        requests.publish(msg)
        assert test_node.spin_until(lambda: len(verdicts) > count, 10.0)
        return verdicts[-1]

    assert request(0.05, 0.02).accepted
    def settled() -> bool:
        s = states[-1]
        return (math.hypot(s.position.x - 0.05, s.position.y - 0.02) < 2e-3
                and math.hypot(s.velocity.x, s.velocity.y) < 2e-4)

    assert test_node.spin_until(settled, 60.0), states[-1]
    rejected = request(0.0, -0.25)
    assert not rejected.accepted and rejected.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN
    test_node.spin_until(lambda: False, 1.0)
    assert (states[-1].reference.x, states[-1].reference.y) == (0.05, 0.02)
    assert settled(), states[-1]  # the plant stayed: the rejected reference never reached it
    test_node.spin_until(lambda: False, 0.5)
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=20) == 0
    received_states = {s.sim_time for s in states}

    from rosbags.rosbag2 import Reader

    by_topic: dict[str, list] = {}
    with Reader(tmp_path / "e2e") as reader:
        for connection, _timestamp, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append(raw)
    assert len(by_topic.get("/cdpr/reference_request", [])) == 2, {k: len(v) for k, v in by_topic.items()}
    assert len(by_topic["/cdpr/verdict"]) == len(verdicts) == 2
    recorded_verdicts = [_deserialize(raw, ReferenceVerdict) for raw in by_topic["/cdpr/verdict"]]
    assert [v.accepted for v in recorded_verdicts] == [True, False]
    assert len(by_topic["/cdpr/domain"]) == 1 and "/diagnostics" in by_topic
    # states: every message published while both subscribers were matched is in the bag, and no other
    recorded_states = {_deserialize(raw, PlantState).sim_time for raw in by_topic["/cdpr/state"]}
    window = (max(min(recorded_states), min(received_states)), min(max(recorded_states), max(received_states)))
    in_window = lambda times: {t for t in times if window[0] <= t <= window[1]}  # noqa: E731
    assert window[1] - window[0] > 5.0  # simulated seconds: a real overlap
    assert in_window(recorded_states) == in_window(received_states)
