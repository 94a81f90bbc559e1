"""Publisher rules, duplicate nodes and the request-loss estimate from DDS sequence numbers."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind
from cdpr_stability.gate.integrity import (UNKNOWN_NODE, PublisherRule, SequenceGapCounter, duplicate_nodes,
                                           first_violation, qualified_name)
from cdpr_stability.gate.plant_guard import MAX_DOMAIN_VERTICES, GuardDomain, PlantReferenceGuard, ReferenceStatus

MONITOR = "/cdpr/monitor"
UNKNOWN = qualified_name("_NODE_NAMESPACE_UNKNOWN_", UNKNOWN_NODE)


def test_qualified_names():
    assert qualified_name("/cdpr", "plant") == "/cdpr/plant"
    assert qualified_name("/", "plant") == "/plant"


@pytest.mark.parametrize("publishers, expected", [
    ([], ""),
    ([MONITOR], ""),
    ([MONITOR, "/cdpr/rogue"], "also published by /cdpr/rogue"),
    (["/other/monitor"], "also published by /other/monitor"),
    ([MONITOR, MONITOR], "2 publishers in /cdpr/monitor"),
    ([UNKNOWN], "an unidentified node"),
])
def test_publisher_rule(publishers, expected):
    text = PublisherRule("reference", MONITOR).violation(publishers)
    assert (expected in text) if expected else text == ""


def test_a_required_publisher_must_exist():
    assert "no publisher" in PublisherRule("reference", MONITOR, required=True).violation([])


def test_only_unidentified_tolerates_discovery_lag_not_a_second_source():
    rule = PublisherRule("reference", MONITOR)
    assert rule.only_unidentified([UNKNOWN])
    assert not rule.only_unidentified([UNKNOWN, "/cdpr/rogue"])
    assert not rule.only_unidentified([MONITOR])


def test_first_violation_and_duplicates():
    rules = [PublisherRule("configuration", "/cdpr/plant"), PublisherRule("reference", MONITOR)]
    graph = {"configuration": ["/cdpr/plant"], "reference": [MONITOR, "/x/y"]}
    assert "/x/y" in first_violation(rules, graph.get)[0]
    assert first_violation(rules, {"configuration": [], "reference": []}.get) == ("", "")
    violation, unidentified = first_violation(rules, {"configuration": [UNKNOWN], "reference": [MONITOR]}.get)
    assert violation == "" and "an unidentified node" in unidentified
    assert duplicate_nodes(MONITOR, [MONITOR, "/cdpr/plant"]) == ""
    assert "2 nodes named /cdpr/monitor" in duplicate_nodes(MONITOR, [MONITOR, "/cdpr/plant", MONITOR])


def test_gap_counter_one_writer():
    counter = SequenceGapCounter()
    assert [counter.observe(s) for s in (5, 6, 7, 10, 11, 20)] == [0, 0, 0, 2, 0, 8]
    assert counter.lost == 10
    assert counter.observe(None) == 0 and counter.lost == 10


def test_gap_counter_interleaved_writers_counts_the_total():
    rng = np.random.default_rng(3)
    counter = SequenceGapCounter()
    streams = {"a": 1000, "b": 1}     # a flooder far ahead, a slow requester
    dropped = 0
    for _ in range(5000):
        name = "a" if rng.random() < 0.9 else "b"
        step = 1 + (rng.integers(0, 4) if rng.random() < 0.2 else 0)   # sometimes samples overwritten
        dropped += step - 1
        streams[name] += step
        counter.observe(int(streams[name]))
    assert counter.lost == dropped


def test_gap_counter_memory_is_bounded():
    counter = SequenceGapCounter(max_streams=4)
    for s in range(100, 0, -1):        # every sample looks like a new writer
        counter.observe(s)
    assert len(counter._last) == 4


def square(half: float = 0.1):
    V = np.array([[half, -half], [half, half], [-half, half], [-half, -half]], float)
    return GuardDomain.build("cfg", "dom", V, [BoundaryKind.FOLD] * 4)


def test_plant_guard_follows_only_the_monitor_inside_its_domain():
    guard = PlantReferenceGuard(MONITOR)
    assert guard.judge(0.01, 0.0, [MONITOR], "cfg").status is ReferenceStatus.PENDING   # no domain yet
    guard.domain = square()
    assert guard.judge(0.05, 0.0, [MONITOR], "cfg").follow
    assert guard.judge(0.05, 0.0, [MONITOR], "other").pending                          # other configuration
    outside = guard.judge(0.2, 0.0, [MONITOR], "cfg")
    assert outside.status is ReferenceStatus.IGNORED_OUTSIDE and "0.1000 m outside" in outside.text
    rogue = guard.judge(0.05, 0.0, [MONITOR, "/cdpr/rogue"], "cfg")
    assert rogue.status is ReferenceStatus.IGNORED_PUBLISHER and "/cdpr/rogue" in rogue.text
    assert guard.judge(0.05, 0.0, ["/cdpr/rogue"], "cfg").status is ReferenceStatus.IGNORED_PUBLISHER
    assert guard.judge(0.05, 0.0, [], "cfg").status is ReferenceStatus.IGNORED_PUBLISHER
    assert guard.judge(0.05, 0.0, [UNKNOWN], "cfg").pending
    for x in (float("nan"), float("inf")):
        assert guard.judge(x, 0.0, [MONITOR], "cfg").status is ReferenceStatus.IGNORED_NOT_FINITE
    for x in (1e308, -1e308, 1e-320):
        status = guard.judge(x, 0.0, [MONITOR], "cfg").status
        assert status is (ReferenceStatus.FOLLOWED if abs(x) < 1 else ReferenceStatus.IGNORED_OUTSIDE)


def test_plant_guard_domain_is_validated():
    with pytest.raises(ValueError, match="vertices"):
        GuardDomain.build("c", "d", np.zeros((2, 2)), [1, 1])
    with pytest.raises(ValueError, match="vertices"):
        GuardDomain.build("c", "d", np.zeros((MAX_DOMAIN_VERTICES + 1, 2)), [1] * (MAX_DOMAIN_VERTICES + 1))
    with pytest.raises(ValueError, match="non-finite"):
        GuardDomain.build("c", "d", np.array([[0.1, 0], [0, np.nan], [-0.1, 0]]), [1, 1, 1])


def test_throttled_logs_of_different_severities_share_no_call_site():
    """rclpy pins the severity of each logging call site: throttled warn and error lines must not clash."""
    import rclpy.logging

    from cdpr_stability.nodes.throttle import ThrottledLog

    logger = rclpy.logging.get_logger("test_throttle")
    warn, error, info = (ThrottledLog(logger, severity, 0.0) for severity in ("warn", "error", "info"))
    for log in (warn, error, info, warn, error):
        assert log("a line")
    slow = ThrottledLog(logger, "warn", 3600.0)
    assert slow("first") and not slow("second") and slow.suppressed == 1
    with pytest.raises(ValueError, match="severity"):
        ThrottledLog(logger, "debug", 1.0)


def test_plant_guard_domain_source():
    guard = PlantReferenceGuard(MONITOR)
    assert guard.domain_source([MONITOR]) == ""
    assert guard.domain_source([UNKNOWN]) is None                   # not identified yet: judge it again
    assert "/cdpr/rogue" in guard.domain_source([MONITOR, "/cdpr/rogue"])
    assert "2 publishers" in guard.domain_source([MONITOR, MONITOR])
