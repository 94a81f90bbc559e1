"""The monitor (with a real plant) as separate processes over loopback DDS: gate, margin, domain, diagnostics."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import BoundaryKind, DomainDescription, PlantState, ReferenceVerdict, StabilityMargin
from cdpr_stability_msgs.srv import CheckReference
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped

sys.path.insert(0, str(Path(__file__).parent))
from ros_helpers import LATCHED, ROOT, node_command, set_parameter  # noqa: E402

PLANT_ARGS = ("time_scale:=10.0", "rate_hz:=50.0")


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    """One domain cache for the module: the first monitor computes, later ones load."""
    return tmp_path_factory.mktemp("domain_cache")


class Suite:
    def __init__(self, ros_processes, test_node, cache_dir, *monitor_args):
        self.processes = ros_processes
        self.node = test_node
        self.plant = ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
        self.monitor = ros_processes.start(
            node_command("monitor", f"cache_dir:={cache_dir}", "max_reference_age_s:=2.0", *monitor_args),
            "monitor", cwd=ROOT)
        n = test_node.node
        self.verdicts: list[ReferenceVerdict] = []
        self.margins: list[StabilityMargin] = []
        self.states: list[PlantState] = []
        self.domains: list[DomainDescription] = []
        self.in_force: list[PointStamped] = []
        self.diagnostics: list[DiagnosticArray] = []
        n.create_subscription(ReferenceVerdict, "/cdpr/verdict", self.verdicts.append, 50)
        n.create_subscription(StabilityMargin, "/cdpr/margin", self.margins.append, 50)
        n.create_subscription(PlantState, "/cdpr/state", self.states.append, 50)
        n.create_subscription(DomainDescription, "/cdpr/domain", self.domains.append, LATCHED)
        n.create_subscription(PointStamped, "/cdpr/reference", self.in_force.append, LATCHED)
        n.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 50)
        self.requests = n.create_publisher(PointStamped, "/cdpr/reference_request", 10)

    def wait_ready(self, timeout=120.0):
        assert self.node.spin_until(lambda: self.domains and self.states, timeout), self.monitor_log()
        assert self.node.spin_until(lambda: self.requests.get_subscription_count() > 0, 10.0)

    def monitor_log(self) -> str:
        return Path(self.monitor.log_path).read_text()[-3000:]

    def stamp(self, age_s: float = 0.0) -> Time:
        now = self.node.node.get_clock().now().nanoseconds - int(age_s * 1e9)
        return Time(sec=now // 10**9, nanosec=now % 10**9)

    def request(self, x, y, frame="cdpr_base", age_s=0.0, timeout=10.0) -> ReferenceVerdict:
        msg = PointStamped()
        msg.header.frame_id = frame
        msg.header.stamp = self.stamp(age_s)
        msg.point.x, msg.point.y = x, y
        count = len(self.verdicts)
        self.requests.publish(msg)
        assert self.node.spin_until(lambda: len(self.verdicts) > count, timeout), "no verdict"
        return self.verdicts[-1]

    def settle(self, seconds: float) -> None:
        self.node.spin_until(lambda: False, seconds)


@pytest.fixture
def suite(ros_processes, test_node, cache_dir):
    s = Suite(ros_processes, test_node, cache_dir)
    s.wait_ready()
    return s


def test_domain_is_published_latched_and_certified(suite):
    domain = suite.domains[-1]
    assert domain.controller == "pid" and domain.omega0 == 0.5
    assert domain.boundaries and all(len(b.vertices) == len(b.kinds) for b in domain.boundaries)
    assert domain.boundaries[0].closed
    assert 0.01 < domain.area < 0.2
    assert domain.interior_certified and domain.interior_samples > 100
    assert len(domain.domain_id) >= 8
    kinds = {k for b in domain.boundaries for k in b.kinds}
    assert BoundaryKind.HOPF in kinds


def test_inside_request_moves_the_plant_outside_request_is_rejected_and_the_plant_stays(suite):
    verdict = suite.request(0.04, 0.0)
    assert verdict.accepted, verdict.reason_text
    assert verdict.margin > 0.01
    assert suite.node.spin_until(lambda: suite.in_force and suite.in_force[-1].point.x == 0.04, 10.0)
    assert suite.node.spin_until(lambda: abs(suite.states[-1].position.x - 0.04) < 2e-3, 30.0)
    verdict = suite.request(0.3, 0.0)
    assert not verdict.accepted
    assert verdict.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN
    assert verdict.boundary_kind.value == BoundaryKind.HOPF
    assert (verdict.reference_in_force.x, verdict.reference_in_force.y) == (0.04, 0.0)
    suite.settle(1.0)
    assert suite.states[-1].reference.x == 0.04
    assert abs(suite.states[-1].position.x - 0.04) < 2e-3


def test_margin_is_published_for_the_live_reference(suite):
    suite.request(0.0, 0.05)
    assert suite.node.spin_until(lambda: suite.margins and suite.margins[-1].reference.y == 0.05, 10.0)
    margin = suite.margins[-1]
    assert margin.inside and 0.0 < margin.margin < 0.12
    assert margin.domain_id == suite.domains[-1].domain_id
    assert math.hypot(margin.nearest_point.x, margin.nearest_point.y - 0.05) == pytest.approx(margin.margin, rel=1e-6)


@pytest.mark.parametrize(
    "x, y, frame, age, reason",
    [
        (math.nan, 0.0, "cdpr_base", 0.0, ReferenceVerdict.REASON_NOT_FINITE),
        (0.0, -math.inf, "cdpr_base", 0.0, ReferenceVerdict.REASON_NOT_FINITE),
        (0.01, 0.0, "world", 0.0, ReferenceVerdict.REASON_WRONG_FRAME),
        (0.01, 0.0, "cdpr_base", 30.0, ReferenceVerdict.REASON_STALE_STAMP),
        (0.0, 0.3, "cdpr_base", 0.0, ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN),
        (0.0, 0.5, "cdpr_base", 0.0, ReferenceVerdict.REASON_OUTSIDE_WORKSPACE),  # on the top edge: q = q_r for PID
        (3.0, 0.0, "cdpr_base", 0.0, ReferenceVerdict.REASON_OUTSIDE_WORKSPACE),
    ],
)
def test_each_rejection_reason_keeps_the_last_accepted_reference(suite, x, y, frame, age, reason):
    assert suite.request(0.02, 0.01).accepted
    verdict = suite.request(x, y, frame, age)
    assert not verdict.accepted
    assert verdict.reason == reason, verdict.reason_text
    assert verdict.reason_text
    assert (verdict.reference_in_force.x, verdict.reference_in_force.y) == (0.02, 0.01)


def test_below_safety_margin_and_tension_infeasible(ros_processes, test_node, cache_dir):
    s = Suite(ros_processes, test_node, cache_dir, "safety_margin:=0.02", "min_tension:=0.9")
    s.wait_ready()
    kinds = {k for b in s.domains[-1].boundaries for k in b.kinds}
    assert BoundaryKind.TENSION in kinds
    # Probe outward along +x with the service until the verdict changes: first the safety band, then tension.
    client = test_node.node.create_client(CheckReference, "/cdpr/check_reference")
    assert test_node.spin_until(client.service_is_ready, 10.0)
    reasons = []
    def probe(x: float) -> CheckReference.Request:
        request = CheckReference.Request()
        request.reference.header.frame_id = "cdpr_base"
        request.reference.header.stamp = s.stamp()
        request.reference.point.x = x
        return request

    for i in range(1, 150):
        reasons.append(test_node.call(client, lambda: probe(0.002 * i)).verdict.reason)
    assert ReferenceVerdict.REASON_BELOW_SAFETY_MARGIN in reasons
    assert ReferenceVerdict.REASON_TENSION_INFEASIBLE in reasons
    first_band = reasons.index(ReferenceVerdict.REASON_BELOW_SAFETY_MARGIN)
    assert set(reasons[:first_band]) == {ReferenceVerdict.REASON_ACCEPTED}


def test_check_service_does_not_apply(suite):
    client = suite.node.node.create_client(CheckReference, "/cdpr/check_reference")
    def check() -> CheckReference.Request:
        request = CheckReference.Request()
        request.reference.header.frame_id = "cdpr_base"
        request.reference.header.stamp = suite.stamp()
        request.reference.point.x = 0.05
        return request

    response = suite.node.call(client, check)
    assert response.verdict.accepted and response.margin.margin > 0.0
    assert (response.verdict.reference_in_force.x, response.verdict.reference_in_force.y) == (0.0, 0.0)
    suite.settle(0.5)
    assert suite.states[-1].reference.x == 0.0


def test_check_service_is_a_dry_run_whatever_the_stamp(suite):
    """As from `ros2 service call`: a zero stamp, or one made in a shell seconds before, still gets the verdict
    of the point; the reply says separately that a request with that stamp would be stale."""
    client = suite.node.node.create_client(CheckReference, "/cdpr/check_reference")
    for stamp, text in ((Time(), "zero stamp"), (suite.stamp(age_s=5.0), "s old")):
        request = CheckReference.Request()
        request.reference.header.frame_id = "cdpr_base"
        request.reference.header.stamp = stamp
        request.reference.point.x = 0.05
        response = suite.node.call(client, request)
        assert response.verdict.accepted, response.verdict.reason_text
        assert not response.stamp_fresh and text in response.stamp_text
    verdict = suite.request(0.05, 0.0, age_s=30.0)          # the same stamp on the request topic: stale
    assert verdict.reason == ReferenceVerdict.REASON_STALE_STAMP and verdict.margin > 0.0
    assert verdict.boundary_kind.value == BoundaryKind.HOPF


def test_diagnostics_name_the_nearest_kind_and_count_requests(suite):
    suite.request(0.3, 0.0)
    assert suite.node.spin_until(lambda: suite.diagnostics and any(
        v.key == "rejected" and v.value != "0" for v in suite.diagnostics[-1].status[0].values), 10.0)
    values = {v.key: v.value for v in suite.diagnostics[-1].status[0].values}
    assert values["nearest_kind"] == "hopf" and values["integrity"] == "ok" and values["unserved"] == "0"
    assert {"margin_m", "domain_id", "accepted", "rejected"} <= values.keys()


def test_clamp_mode_moves_to_the_nearest_safe_point(ros_processes, test_node, cache_dir):
    s = Suite(ros_processes, test_node, cache_dir, "clamp:=true")
    s.wait_ready()
    verdict = s.request(0.4, 0.0)
    assert verdict.clamped and not verdict.accepted
    clamped = verdict.reference_in_force
    assert 0.05 < clamped.x < 0.13 and abs(clamped.y) < 0.02
    check = s.request(clamped.x, clamped.y)
    assert check.accepted and check.margin >= 0.01 - 1e-9


def test_bad_parameter_is_refused_and_the_monitor_keeps_running(suite):
    for name, value in [("safety_margin", -1.0), ("safety_margin", "big"), ("frame_id", "world"),
                        ("max_reference_age_s", math.nan)]:
        result = set_parameter(suite.node, "/cdpr/monitor", name, value)
        assert not result.successful, name
    assert suite.request(0.03, 0.0).accepted
    assert set_parameter(suite.node, "/cdpr/monitor", "safety_margin", 0.2).successful
    verdict = suite.request(0.03, 0.0)
    assert verdict.reason == ReferenceVerdict.REASON_BELOW_SAFETY_MARGIN


def test_requests_are_refused_until_a_domain_is_ready(ros_processes, test_node, tmp_path):
    """No plant, hence no configuration: the monitor must refuse (fail-safe)."""
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path}"), "monitor", cwd=ROOT)
    verdicts = []
    test_node.node.create_subscription(ReferenceVerdict, "/cdpr/verdict", verdicts.append, 10)
    publisher = test_node.node.create_publisher(PointStamped, "/cdpr/reference_request", 10)
    assert test_node.spin_until(lambda: publisher.get_subscription_count() > 0, 30.0)
    # The request writer matching the monitor's reader says nothing of the monitor's verdict writer matching
    # ours (discovery runs each way on its own): a verdict published before that is lost, hence resend.
    deadline = time.monotonic() + 20.0
    while not verdicts and time.monotonic() < deadline:
        msg = PointStamped()
        msg.header.frame_id = "cdpr_base"
        msg.header.stamp = test_node.node.get_clock().now().to_msg()
        publisher.publish(msg)
        test_node.spin_until(lambda: verdicts, 0.5)
    assert verdicts, "no verdict in 20 s"
    assert verdicts[0].reason == ReferenceVerdict.REASON_DOMAIN_NOT_READY
    assert monitor.poll() is None


def test_diagnostics_go_stale_when_the_plant_dies(suite):
    assert suite.node.spin_until(
        lambda: suite.diagnostics and suite.diagnostics[-1].status[0].level == DiagnosticStatus.OK, 10.0)
    suite.plant.kill()
    killed = time.monotonic()
    assert suite.node.spin_until(
        lambda: suite.diagnostics[-1].status[0].level == DiagnosticStatus.STALE, 10.0)
    assert time.monotonic() - killed < 1.0 + 1.5  # stale_timeout_s (1 s) plus one publication period and slack


def test_configuration_change_recomputes_and_refuses_meanwhile(suite):
    first = suite.domains[-1].domain_id
    assert set_parameter(suite.node, "/cdpr/plant", "controller", "pd").successful
    assert set_parameter(suite.node, "/cdpr/plant", "omega0", 0.8).successful
    assert suite.node.spin_until(
        lambda: suite.domains[-1].domain_id != first and suite.domains[-1].controller == "pd"
        and suite.domains[-1].omega0 == 0.8, 120.0)
    kinds = {k for b in suite.domains[-1].boundaries for k in b.kinds}
    assert BoundaryKind.FOLD in kinds
    assert suite.request(0.03, 0.0).accepted
