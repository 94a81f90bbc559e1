"""The gate under attack: real plant and monitor processes over loopback DDS, rogue nodes in the test process.

Each test asserts the safe outcome: the plant never follows an unsafe reference and nothing is accepted
outside the true domain (PID, ω0 = 0.5: (0.14, 0) is 0.0137 m outside it, (0.1, 0) 0.0255 m inside).
"""

from __future__ import annotations

import signal
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rclpy
from cdpr_stability_msgs.msg import PlantConfiguration, PlantState, ReferenceVerdict
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped

from cdpr_stability.domain import load_or_compute
from cdpr_stability.model import CDPRParams
from cdpr_stability.nodes.conversions import configuration_hash
from fault_helpers import LATCHED, PLANT_ARGS, ROOT, Link, node_command, set_parameter
from flood_script import GOOD

OUTSIDE = (0.14, 0.0)
INTEGRITY = ReferenceVerdict.REASON_INTEGRITY_FAULT


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("attack_cache")


class Suite(Link):
    """Plant + monitor processes and the test node's end of the link."""

    def __init__(self, ros_processes, test_node, cache_dir, *monitor_args: str, start_monitor: bool = True):
        super().__init__(test_node, verdict_depth=1000)
        self.processes, self.cache_dir = ros_processes, cache_dir
        self.in_force: list[PointStamped] = []
        test_node.node.create_subscription(PointStamped, "/cdpr/reference", self.in_force.append, LATCHED)
        self.plant = ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
        self.monitor = self.start_monitor("monitor", *monitor_args) if start_monitor else None
        self.rogues: list = []

    def start_monitor(self, name: str, *args: str):
        return self.processes.start(node_command("monitor", f"cache_dir:={self.cache_dir}", "max_reference_age_s:=5.0",
                                                 *args), name, cwd=ROOT)

    def wait_ready(self, timeout: float = 120.0) -> None:
        assert self.spin_until(lambda: self.domains and self.states and self.requests.get_subscription_count(),
                               timeout), self.log()
        assert self.spin_until(lambda: self.status() and self.status().level == DiagnosticStatus.OK, 10.0), self.log()

    def log(self, process=None) -> str:
        return (process or self.monitor).log_path.read_text()[-3000:]

    def status(self) -> DiagnosticStatus | None:
        ours = [s for d in self.diagnostics for s in d.status if s.name == "cdpr_stability: monitor"]
        return ours[-1] if ours else None

    def value(self, key: str) -> str:
        return next(v.value for v in self.status().values if v.key == key)

    def ask(self, x: float, y: float) -> ReferenceVerdict:
        return self.request(self.message(x, y))

    def move_to(self, x: float, y: float) -> None:
        verdict = self.ask(x, y)
        assert verdict.accepted, verdict.reason_text
        assert self.spin_until(lambda: self.states[-1].reference.x == x and self.states[-1].reference.y == y, 10.0)

    def rogue(self, name: str):
        node = rclpy.create_node(name, namespace="/cdpr", context=self.test_node.context)
        self.test_node.executor.add_node(node)
        self.rogues.append(node)
        return node

    def drop(self, node) -> None:
        self.test_node.executor.remove_node(node)
        node.destroy_node()
        self.rogues.remove(node)

    def settle(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def plant_references(self, since: int = 0) -> set[tuple[float, float]]:
        return {(s.reference.x, s.reference.y) for s in self.states[since:]}


@pytest.fixture
def suite(ros_processes, test_node, cache_dir):
    s = Suite(ros_processes, test_node, cache_dir)
    s.wait_ready()
    yield s
    for node in list(s.rogues):
        s.drop(node)


def point(x: float, y: float) -> PointStamped:
    msg = PointStamped()
    msg.header.frame_id = "cdpr_base"
    msg.point.x, msg.point.y = x, y
    return msg


def test_a_rogue_reference_publisher_is_ignored_by_the_plant_and_faults_the_monitor(suite):
    suite.move_to(0.05, 0.0)
    first = len(suite.states)
    rogue = suite.rogue("rogue")
    publisher = rogue.create_publisher(PointStamped, "reference", LATCHED)
    publisher.publish(point(0.3, 0.0))       # far outside: would drive the PID into a winder in 7 s
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.ERROR, 5.0), suite.log()
    assert "/cdpr/rogue" in suite.status().message and "/cdpr/rogue" in suite.value("integrity")
    assert suite.spin_until(
        lambda: suite.states[-1].reference_status == PlantState.REFERENCE_IGNORED_PUBLISHER, 5.0)
    assert "/cdpr/rogue" in suite.states[-1].reference_status_text
    verdict = suite.ask(0.02, 0.0)           # fail-safe while the graph is not trusted
    assert verdict.reason == INTEGRITY and not verdict.accepted
    for _ in range(5):
        publisher.publish(point(0.3, 0.0))
        suite.settle(0.3)
    assert suite.plant_references(first) == {(0.05, 0.0)}
    assert abs(suite.states[-1].position.x - 0.05) < 0.01
    suite.drop(rogue)
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.OK, 5.0), suite.log()
    suite.move_to(0.06, 0.0)
    assert "integrity fault" in suite.log() and "/cdpr/rogue" in suite.log(suite.plant)


def spoofed_configuration(real: PlantConfiguration) -> PlantConfiguration:
    """The real configuration with the mass doubled and its hash recomputed (a consistent lie)."""
    spoof = PlantConfiguration()
    for field in spoof.get_fields_and_field_types():
        setattr(spoof, field, getattr(real, field))
    spoof.mass = 2.0 * real.mass
    params = replace(CDPRParams(), m=spoof.mass)
    spoof.config_hash = configuration_hash(params, real.controller, real.omega0)
    return spoof


def test_a_spoofed_configuration_is_never_gated_against(suite):
    configurations: list[PlantConfiguration] = []
    suite.test_node.node.create_subscription(PlantConfiguration, "/cdpr/configuration", configurations.append, LATCHED)
    assert suite.spin_until(lambda: configurations, 10.0)
    true_domain = suite.domains[-1].domain_id
    assert not suite.ask(*OUTSIDE).accepted
    rogue = suite.rogue("configurator")
    publisher = rogue.create_publisher(PlantConfiguration, "configuration", LATCHED)
    publisher.publish(spoofed_configuration(configurations[0]))
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.ERROR, 5.0)
    assert "/cdpr/configurator" in suite.status().message
    assert suite.ask(*OUTSIDE).reason == INTEGRITY
    # The rogue leaves; its one message was received but the plant's state never reported its hash.
    suite.drop(rogue)
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.OK, 5.0), suite.log()
    suite.settle(1.5)
    assert suite.domains[-1].domain_id == true_domain and suite.value("domain_id") == true_domain
    verdict = suite.ask(*OUTSIDE)
    assert not verdict.accepted and verdict.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN
    assert suite.ask(0.05, 0.0).accepted
    assert suite.log().count("loading or computing the domain") == 1


def test_a_rogue_state_publisher_faults_the_monitor(suite):
    rogue = suite.rogue("liar")
    publisher = rogue.create_publisher(PlantState, "state", 10)
    for _ in range(10):
        publisher.publish(PlantState(controller="pid", omega0=0.5, config_hash="0" * 16))
        suite.settle(0.1)
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.ERROR, 5.0)
    assert "/cdpr/liar" in suite.status().message
    assert suite.ask(0.02, 0.0).reason == INTEGRITY
    suite.drop(rogue)
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.OK, 5.0), suite.log()
    assert suite.ask(0.02, 0.0).accepted


def test_a_second_monitor_faults_both_and_the_plant_holds_its_reference(suite):
    suite.move_to(0.1, 0.0)
    first = len(suite.states)
    second = suite.start_monitor("monitor_2")
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.ERROR, 20.0), suite.log()
    assert "second monitor" in suite.status().message
    # Each monitor faults at its first graph check after discovering the other (the newcomer may have
    # served for that one check period: the plant, which sees two publishers, followed neither).
    assert suite.spin_until(lambda: "integrity fault" in suite.log(second), 10.0), suite.log(second)
    count = len(suite.verdicts)
    suite.requests.publish(suite.message(0.02, 0.0))
    assert suite.spin_until(lambda: len(suite.verdicts) >= count + 2, 10.0)     # one verdict from each
    assert all(v.reason == INTEGRITY and not v.accepted for v in suite.verdicts[count:])
    suite.settle(2.0)
    assert suite.plant_references(first) == {(0.1, 0.0)}   # the second monitor commanded no motion
    second.send_signal(signal.SIGINT)
    assert second.wait(10) == 0
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.OK, 10.0), suite.log()
    assert suite.plant_references(first) == {(0.1, 0.0)}
    suite.move_to(0.05, 0.0)


@pytest.mark.parametrize("safety_margin, moves", [(0.01, False), (0.05, True)])
def test_a_restarted_monitor_adopts_the_plants_reference_or_applies_the_fallback(suite, safety_margin, moves):
    suite.move_to(0.1, 0.0)                  # margin 0.0255 m: safe at 0.01, not at 0.05
    suite.monitor.send_signal(signal.SIGINT)
    assert suite.monitor.wait(10) == 0
    first = len(suite.states)
    suite.in_force.clear()
    restarted = suite.start_monitor("monitor_restarted", f"safety_margin:={safety_margin}")
    assert suite.spin_until(lambda: suite.in_force, 60.0), suite.log(restarted)
    if not moves:
        assert suite.in_force[-1].point.x == 0.1
        suite.settle(1.0)
        assert suite.plant_references(first) == {(0.1, 0.0)}
        assert "adopted the reference the plant follows: (0.1000, 0.0000)" in suite.log(restarted)
        return
    # The DOMAIN_CHANGED verdict is published once, as the restarted monitor first serves: our verdict
    # reader may not be matched to its new (volatile) writer yet. The latched reference in force and the
    # monitor's log line carry the same decision, and one of the three must show it.
    def domain_changed():
        return [v for v in suite.verdicts if v.reason == ReferenceVerdict.REASON_DOMAIN_CHANGED]
    assert suite.spin_until(lambda: domain_changed() or suite.in_force[-1].point.x != 0.1, 10.0), suite.log(restarted)
    if domain_changed():
        changed = domain_changed()[-1]
        assert changed.request.point.x == 0.1
        fallback = (changed.reference_in_force.x, changed.reference_in_force.y)
    else:
        fallback = (suite.in_force[-1].point.x, suite.in_force[-1].point.y)
    assert suite.spin_until(lambda: "domain changed: the reference in force (0.1000, 0.0000)" in suite.log(restarted),
                            10.0), suite.log(restarted)
    assert 0.07 < fallback[0] < 0.1 and fallback[1] == 0.0
    assert suite.spin_until(lambda: (suite.states[-1].reference.x, suite.states[-1].reference.y) == fallback, 10.0)
    assert suite.plant_references(first) <= {(0.1, 0.0), fallback}       # never the centre, nothing else
    assert suite.ask(*fallback).accepted


def test_a_shrinking_domain_replaces_the_reference_in_force(suite):
    suite.move_to(0.1, 0.0)                  # margin 0.0255 m at min_tension 0; 0.0049 m at 0.9 N
    first = len(suite.states)
    old_domain = suite.domains[-1].domain_id
    assert set_parameter(suite.test_node, "/cdpr/monitor", "min_tension", 0.9).successful
    assert suite.spin_until(lambda: suite.domains[-1].domain_id != old_domain, 60.0)
    assert suite.spin_until(
        lambda: any(v.reason == ReferenceVerdict.REASON_DOMAIN_CHANGED for v in suite.verdicts), 10.0), suite.log()
    changed = [v for v in suite.verdicts if v.reason == ReferenceVerdict.REASON_DOMAIN_CHANGED][-1]
    assert changed.clamped and not changed.accepted and changed.domain_id == suite.domains[-1].domain_id
    assert changed.margin == pytest.approx(0.0049, abs=5e-4)
    x = changed.reference_in_force.x
    assert 0.09 < x < 0.0999 and changed.reference_in_force.y == 0.0
    assert suite.spin_until(lambda: suite.states[-1].reference.x == x, 10.0)
    assert suite.plant_references(first) <= {(0.1, 0.0), (x, 0.0)}
    assert suite.ask(x, 0.0).accepted                # the fallback is safe in the new domain
    assert "domain changed" in suite.log()


def test_a_request_flood_is_answered_or_counted_and_accepts_nothing_unsafe(suite):
    """2,000 requests/s for 3 s from another process, half of them bad (far, absurd, NaN, just outside), and
    a valid request every 50 ms from the test: every request gets a verdict or is counted as unserved (the
    monitor's own counters: the test's reader may itself fall behind a burst of verdicts)."""
    counters = ("accepted", "rejected", "unserved")
    before = {key: int(suite.value(key)) for key in counters}
    flood = suite.processes.start([sys.executable, str(Path(__file__).parent / "flood_script.py"), "2000", "3"],
                                  "flooder", cwd=ROOT)
    valid_sent = 0
    while flood.poll() is None:
        suite.requests.publish(suite.message(0.01, 0.01))
        valid_sent += 1
        suite.spin_until(lambda: False, 0.05)
    suite.settle(2.0)
    sent = int(flood.log_path.read_text().split("SENT ")[-1]) + valid_sent
    counted = {key: int(suite.value(key)) - before[key] for key in counters}
    assert sent > 5000 and sum(counted.values()) >= sent, (counted, sent)
    allowed = set(GOOD) | {(0.01, 0.01)}
    assert len(suite.verdicts) > 1000
    for verdict in suite.verdicts:
        assert not verdict.accepted or (verdict.request.point.x, verdict.request.point.y) in allowed
    valid = [v for v in suite.verdicts if (v.request.point.x, v.request.point.y) == (0.01, 0.01)]
    assert valid and all(v.accepted for v in valid)
    assert suite.monitor.poll() is None and suite.status().level == DiagnosticStatus.OK


def test_a_configuration_flood_from_a_rogue_computes_nothing_and_is_over_within_2_s(suite):
    configurations: list[PlantConfiguration] = []
    suite.test_node.node.create_subscription(PlantConfiguration, "/cdpr/configuration", configurations.append, LATCHED)
    assert suite.spin_until(lambda: configurations, 10.0)
    rogue = suite.rogue("flood_configurator")
    publisher = rogue.create_publisher(PlantConfiguration, "configuration", LATCHED)
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < 5.0:          # 50 Hz of distinct configurations
        spoof = spoofed_configuration(configurations[0])
        spoof.omega0 = 0.5 + 1e-3 * k
        # every other one a consistent lie, the rest with a hash that is not their content's
        spoof.config_hash = (configuration_hash(replace(CDPRParams(), m=spoof.mass), spoof.controller, spoof.omega0)
                             if k % 2 else f"{k:016x}")
        publisher.publish(spoof)
        k += 1
        suite.spin_until(lambda: False, 0.02)
    suite.drop(rogue)
    stopped = time.monotonic()
    assert suite.spin_until(lambda: suite.status().level == DiagnosticStatus.OK, 2.0), suite.log()
    assert time.monotonic() - stopped < 2.0
    assert suite.ask(0.05, 0.0).accepted and not suite.ask(*OUTSIDE).accepted
    assert suite.log().count("loading or computing the domain") == 1
    assert suite.monitor.poll() is None and "not the hash of its content" in suite.log()


def test_a_tampered_cache_entry_is_not_gated_on(ros_processes, test_node, tmp_path):
    """A cached domain whose radii were scaled by 1.5 would accept (0.14, 0): it is checked against the model,
    refused with a warning and recomputed."""
    cache = tmp_path / "cache"
    domain = load_or_compute(CDPRParams(), "pid", 0.5, cache_dir=cache)
    path = next(cache.glob("*.npz"))
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    for key in ("r", "r_stable"):
        arrays[key] = arrays[key] * 1.5
    np.savez(path, **arrays)
    assert domain.margin_at(*OUTSIDE)[0] < 0
    suite = Suite(ros_processes, test_node, cache)
    suite.wait_ready()
    verdict = suite.ask(*OUTSIDE)
    assert not verdict.accepted and verdict.margin < 0, verdict.reason_text
    assert suite.domains[-1].domain_id == domain.domain_id
    assert abs(suite.domains[-1].area - domain.area) < 1e-9
