"""The monitor's request path in-process (no DDS round trip): the reused message objects carry no field of a
previous verdict / margin over, the stamp age, the rate-limited rejection log, the plant state decoded on demand."""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest
from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import PlantState, ReferenceVerdict
from geometry_msgs.msg import PointStamped
from rclpy.serialization import serialize_message

from cdpr_stability.domain import load_or_compute
from cdpr_stability.model import CDPRParams
from cdpr_stability.nodes import monitor as monitor_module
from cdpr_stability.nodes.monitor import MonitorNode, _age_s


@pytest.fixture(scope="module")
def domain(tmp_path_factory):
    return load_or_compute(CDPRParams(), "pid", 0.5, cache_dir=tmp_path_factory.mktemp("cache"))


@pytest.fixture
def monitor(domain):
    import rclpy

    rclpy.init()   # the default context: MonitorNode() is created as its main() does
    node = MonitorNode()
    node.gate.set_domain(domain)
    published = {"verdict": [], "margin": [], "reference": []}
    for name in published:   # record a copy of what is serialised at publish time (the objects are reused)
        getattr(node, f"{name}_pub").publish = lambda msg, out=published[name]: out.append(copy.deepcopy(msg))
    node.published = published
    yield node
    node.destroy_node()
    rclpy.shutdown()


def request(node, x, y, frame="cdpr_base", age_s=0.0) -> PointStamped:
    msg = PointStamped()
    now = node.get_clock().now().nanoseconds - int(age_s * 1e9)
    msg.header.stamp = Time(sec=now // 10**9, nanosec=now % 10**9)
    msg.header.frame_id = frame
    msg.point.x, msg.point.y = float(x), float(y)
    node._serve(msg, {"publication_sequence_number": None})
    return msg


def test_reused_messages_carry_nothing_over_between_requests(monitor, domain):
    request(monitor, 0.02, 0.01)                  # accepted
    request(monitor, 0.0, 0.3)                    # outside: refused, reference unchanged
    request(monitor, math.nan, 0.0)               # not finite
    request(monitor, 0.03, 0.0, frame="world")    # wrong frame
    request(monitor, 0.01, 0.02)                  # accepted again
    ok1, out, nan, frame, ok2 = monitor.published["verdict"]
    assert ok1.accepted and ok2.accepted and not any(v.accepted for v in (out, nan, frame))
    assert ok1.margin == pytest.approx(domain.margin_at(0.02, 0.01)[0]) and ok1.domain_id == domain.domain_id
    assert out.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN and out.margin < 0
    assert nan.reason == ReferenceVerdict.REASON_NOT_FINITE and math.isnan(nan.margin) and nan.boundary_kind.value == 0
    assert frame.reason == ReferenceVerdict.REASON_WRONG_FRAME and math.isnan(frame.margin)
    assert [(v.reference_in_force.x, v.reference_in_force.y) for v in monitor.published["verdict"]] == [
        (0.02, 0.01)] * 4 + [(0.01, 0.02)]
    assert [v.request.point.x for v in monitor.published["verdict"]][:2] == [0.02, 0.0]
    assert all(v.header.frame_id == "cdpr_base" for v in monitor.published["verdict"])
    # one reference and one margin per accepted request, each the fresh one
    assert [(r.point.x, r.point.y) for r in monitor.published["reference"]] == [(0.02, 0.01), (0.01, 0.02)]
    m1, m2 = monitor.published["margin"]
    assert (m1.reference.x, m2.reference.x) == (0.02, 0.01) and m1.margin != m2.margin and m2.inside
    d, kind, (nx, ny) = domain.margin_at(0.01, 0.02)
    assert (m2.margin, m2.nearest_kind.value, m2.nearest_point.x, m2.nearest_point.y) == (d, kind, nx, ny)
    # the periodic margin (no decision) recomputes from the domain into the same object
    timer_margin = monitor._publish_margin()
    assert timer_margin.margin == d and monitor.published["margin"][-1].reference.y == 0.02


def test_clamp_and_domain_not_ready_through_the_reused_messages(monitor):
    monitor.gate.policy = dataclasses.replace(monitor.gate.policy, clamp=True)
    request(monitor, 0.0, 0.3)
    clamped = monitor.published["verdict"][-1]
    assert clamped.clamped and not clamped.accepted
    assert monitor.published["reference"][-1].point.y == clamped.reference_in_force.y > 0.0
    monitor.gate.set_domain(None)
    request(monitor, 0.01, 0.0)
    refused = monitor.published["verdict"][-1]
    assert refused.reason == ReferenceVerdict.REASON_DOMAIN_NOT_READY and not refused.clamped
    assert refused.domain_id == "" and math.isnan(refused.margin)
    margin = monitor._publish_margin()
    assert math.isnan(margin.margin) and not margin.inside and margin.domain_id == ""


def test_stamp_age():
    now = 1_000 * 10**9
    assert _age_s(Time(sec=999, nanosec=500_000_000), now) == pytest.approx(0.5)
    assert _age_s(Time(sec=1_001, nanosec=0), now) == pytest.approx(-1.0)   # future: the gate bounds |age|
    assert _age_s(Time(sec=-1, nanosec=0), now) == math.inf


def test_rejections_are_logged_at_most_once_per_interval_with_the_count_left_out(monitor, monkeypatch):
    lines = []
    monkeypatch.setattr(monitor._rejection_log, "_logger", type("L", (), {"warning": lambda self, m: lines.append(m)})())
    clock = {"t": 100.0}
    monkeypatch.setattr(monitor_module.time, "monotonic", lambda: clock["t"])
    for _ in range(50):
        request(monitor, 0.0, 0.3)
    assert len(lines) == 1 and lines[0].startswith("rejected (0.0000, 0.3000)") and "not logged" not in lines[0]
    clock["t"] += monitor_module.REJECTION_LOG_INTERVAL_S
    request(monitor, math.nan, 0.0)
    assert len(lines) == 2 and "(49 more not logged)" in lines[1] and "non-finite" in lines[1]
    assert monitor.counts["rejected"] == 51


def test_plant_state_is_decoded_when_the_diagnostics_read_it(monitor):
    assert monitor.last_state is None
    state = PlantState(status=PlantState.STATUS_WINDER_REACHED, status_text="winder_reached")
    state.position.x = 0.125
    monitor._on_state(serialize_message(state))
    decoded = monitor.last_state
    assert decoded.status == PlantState.STATUS_WINDER_REACHED and decoded.position.x == 0.125
    status = monitor._diagnostics(monitor._publish_margin()).status[0]
    assert status.level == status.ERROR and "winder_reached" in status.message
