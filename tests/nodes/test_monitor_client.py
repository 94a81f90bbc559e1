"""MonitorClient against a real monitor (and plant) in their own processes: its names resolve where the
monitor's topics are, a request gets the monitor's verdict and moves the reference in force, a check
answers without applying anything."""

from __future__ import annotations

import sys
from pathlib import Path

from cdpr_stability_msgs.msg import ReferenceVerdict

from cdpr_stability.nodes.monitor_client import MonitorClient
from cdpr_stability.nodes.topics import VERDICT, absolute

sys.path.insert(0, str(Path(__file__).parent))
from ros_helpers import ROOT, node_command  # noqa: E402


def test_request_and_check_reach_the_monitor(ros_processes, test_node, tmp_path):
    ros_processes.start(node_command("plant", "time_scale:=10.0", "rate_hz:=50.0"), "plant", cwd=ROOT)
    ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}"), "monitor", cwd=ROOT)
    verdicts, domains, in_force = [], [], []
    client = MonitorClient(test_node.node, namespace="/cdpr", on_verdict=verdicts.append, on_domain=domains.append,
                           on_reference=in_force.append)
    assert client.name(VERDICT) == absolute(VERDICT) == "/cdpr/verdict"
    assert client.checker is client.checker  # one service client, made at first use
    assert test_node.spin_until(lambda: domains and client.request_subscribers() >= 1, 120.0)
    test_node.spin_until(lambda: False, 0.5)  # matching completes after the graph shows the subscription

    client.request(0.05, 0.02)
    assert test_node.spin_until(lambda: verdicts and in_force and in_force[-1].point.x == 0.05, 10.0), verdicts
    assert verdicts[-1].accepted and (verdicts[-1].request.point.x, verdicts[-1].request.point.y) == (0.05, 0.02)

    answered = len(verdicts)
    answer = test_node.call(client.checker, lambda: client.check_request(0.0, -0.25))
    assert not answer.verdict.accepted and answer.verdict.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN
    assert answer.stamp_fresh and answer.margin.margin < 0
    test_node.spin_until(lambda: False, 0.5)
    assert len(verdicts) == answered and in_force[-1].point.x == 0.05   # a dry run: no verdict, nothing applied
