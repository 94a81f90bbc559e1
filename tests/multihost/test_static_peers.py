"""Across hosts without multicast: every process keeps ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (the project's
default) and the plant and the monitor name each other in ROS_STATIC_PEERS. A third host on the same subnet
that names nobody sees nothing of them."""

from __future__ import annotations

import time

from netns_helpers import HOSTS

OK = 0


def test_localhost_with_static_peers_connects_plant_and_monitor_and_nobody_else(network, tmp_path, report):
    plant = network.node("A", "plant", "time_scale:=10.0", "rate_hz:=50.0",
                         discovery="LOCALHOST", peers=(HOSTS["B"],))
    monitor = network.node("B", "monitor", f"cache_dir:={tmp_path / 'cache'}",
                           discovery="LOCALHOST", peers=(HOSTS["A"],))
    probe_a = network.probe("A", "mh_peer_probe_a", "--state", discovery="LOCALHOST")
    probe_b = network.probe("B", "mh_peer_probe_b", "--diagnostics", discovery="LOCALHOST")
    probe_c = network.probe("C", "mh_peer_probe_c", "--diagnostics", discovery="LOCALHOST")
    ok = probe_b.wait_for(lambda e: e["event"] == "diag" and e["level"] == OK, 150.0)
    assert plant.poll() is None and monitor.poll() is None
    assert ok is not None, probe_b.snapshot("diag")[-3:]
    samples = probe_b.ask({"cmd": "latency", "n": 50, "x": 0.03, "y": 0.01, "gap": 0.005}, "latency",
                          timeout=60.0)["samples"]
    assert None not in samples
    ordered = sorted(samples)
    report(f"static peers (LOCALHOST + ROS_STATIC_PEERS): request (B) -> verdict latency p50 "
          f"{ordered[len(ordered) // 2] * 1e3:.2f} ms, max {ordered[-1] * 1e3:.2f} ms (50 requests)")
    # the accepted reference crossed to the plant's host and is followed there
    followed = probe_a.wait_for(lambda e: e["event"] == "state" and e["ref"] == [0.03, 0.01]
                                and e["reference_status"] == 0, 10.0)
    assert followed is not None, probe_a.snapshot("state")[-3:]
    # host C names no peer and is named by nobody: nothing of A or B reaches it
    time.sleep(1.0)
    assert probe_c.ask({"cmd": "nodes"}, "nodes")["names"] == ["/mh_peer_probe_c"]
    assert probe_c.snapshot("diag") == []
    network.check()
