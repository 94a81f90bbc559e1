"""Issue 16, "Run across machines": plant, monitor and recorder on three emulated hosts (network namespaces
A, B, C on one bridge, see conftest.py), with SUBNET discovery inside the namespaces only.

The tests share one running system (module scope) and run in file order: discovery, the demo-like scenario
(compared with the same scenario on one host, loopback), request -> verdict latency, a partition of the
plant's link, and last the recorder's bag against a probe on the recorder's host.
"""

from __future__ import annotations

import json
import signal
import statistics
import subprocess
import time
from pathlib import Path

import pytest

from netns_helpers import ROOT, node_argv

OK, WARN, ERROR, STALE = 0, 1, 2, 3
SCENARIO = ROOT / "bags" / "samples" / "scenario.yaml"
TIME_SCALE = "10.0"
DOMAIN_TIMEOUT_S = 150.0  # the first domain is computed (empty cache); later monitors load it


@pytest.fixture(scope="module")
def system(network, tmp_path_factory):
    """recorder in C, plant in A, monitor in B (temp cache), and a probe on each host."""
    work = tmp_path_factory.mktemp("multihost_system")
    cache = work / "cache"
    recorder = network.node("C", "recorder", f"output_dir:={work}", "bag_name:=multihost", "flush_period_s:=0.2")
    probe_c = network.probe("C", "mh_probe_c", "--verdicts", "--diagnostics")
    plant = network.node("A", "plant", f"time_scale:={TIME_SCALE}", "rate_hz:=50.0")
    monitor = network.node("B", "monitor", f"cache_dir:={cache}")
    probe_a = network.probe("A", "mh_probe_a", "--state")
    probe_b = network.probe("B", "mh_probe_b", "--diagnostics")
    running = {"work": work, "cache": cache, "recorder": recorder, "plant": plant, "monitor": monitor,
               "A": probe_a, "B": probe_b, "C": probe_c, "network": network}
    _wait_until_serving(running)
    yield running


WANTED_NODES = {"/cdpr/plant", "/cdpr/monitor", "/cdpr/recorder"}


def _wait_until_serving(system) -> None:
    """Every host sees the three nodes, the monitor's diagnostics are OK (on B and across the bridge on C), the
    plant follows its monitor's reference, and the recorder has subscribed to the verdicts (before any request:
    the bag test relies on it)."""
    for host in "ABC":
        deadline = time.monotonic() + 60.0
        while not WANTED_NODES <= set(names := system[host].ask({"cmd": "nodes"}, "nodes")["names"]):
            _alive(system)
            assert time.monotonic() < deadline, f"host {host} sees only {names}"
            time.sleep(0.2)
    for host in "BC":
        ok = system[host].wait_for(lambda e: e["event"] == "diag" and e["level"] == OK, DOMAIN_TIMEOUT_S)
        _alive(system)
        assert ok is not None, (host, system[host].snapshot("diag")[-3:])
    state = system["A"].wait_for(lambda e: e["event"] == "state" and e["reference_status"] == 0, 30.0)
    assert state is not None, system["A"].snapshot("state")[-3:]
    deadline = time.monotonic() + 30.0
    while "recorder" not in system["C"].ask({"cmd": "subscribers", "topic": "/cdpr/verdict"}, "subscribers")["names"]:
        assert time.monotonic() < deadline, "the recorder never subscribed to /cdpr/verdict"
        time.sleep(0.2)
    assert system["C"].ask({"cmd": "wait_matched", "timeout": 30.0}, "matched")["ok"]
    time.sleep(1.0)  # matching completes after the graph shows the subscription


def _alive(system) -> None:
    for name in ("plant", "monitor", "recorder"):
        proc = system[name]
        assert proc.poll() is None, f"{name} exited ({proc.returncode}): {Path(proc.log_path).read_text()[-2000:]}"


def test_nodes_discover_each_other_across_hosts_and_the_monitor_serves(system):
    """(The system fixture waited for all of it; checked here once more, explicitly.)"""
    for host in "ABC":
        names = set(system[host].ask({"cmd": "nodes"}, "nodes")["names"])
        assert WANTED_NODES <= names, (host, names)
    for host in "BC":
        mark = len(system[host].snapshot())
        latest = system[host].wait_for(lambda e: e["event"] == "diag", 5.0, since=mark)
        assert latest is not None and latest["level"] == OK, (host, latest)
    latest = system["A"].wait_for(lambda e: e["event"] == "state", 5.0, since=len(system["A"].snapshot()))
    assert latest is not None and latest["reference_status"] == 0 and latest["status"] == 0, latest
    system["network"].check()


def _play(start, summary: Path, timeout: float = 90.0) -> dict:
    player = start(node_argv("scenario_player", f"scenario_file:={SCENARIO}", f"summary_file:={summary}",
                             f"time_scale:={TIME_SCALE}", f"wait_for_domain_s:={DOMAIN_TIMEOUT_S}",
                             "wait_for_subscribers:=1", "wait_for_state_subscribers:=1", "settle_s:=1.0",
                             "linger_s:=3.0", "wait_timeout_s:=60.0"))
    assert player.wait(timeout=timeout) == 0, Path(player.log_path).read_text()[-3000:]
    return json.loads(summary.read_text())


def test_scenario_gives_the_same_verdict_reasons_as_on_one_host(system, ros_env, tmp_path, report):
    network = system["network"]
    across = _play(lambda argv: network.start("C", argv, "player_multihost"), tmp_path / "multihost.json")
    _alive(system)
    # the reference: the same scenario with plant and monitor in the root namespace, LOCALHOST, same cache
    local = []

    def start_local(argv, name):
        out = open(tmp_path / f"{name}.log", "w")
        proc = subprocess.Popen(argv, env=ros_env, stdout=out, stderr=subprocess.STDOUT, cwd=ROOT)
        proc.log_path = tmp_path / f"{name}.log"
        local.append(proc)
        return proc

    try:
        start_local(node_argv("plant", f"time_scale:={TIME_SCALE}", "rate_hz:=50.0"), "plant_local")
        start_local(node_argv("monitor", f"cache_dir:={system['cache']}"), "monitor_local")
        one_host = _play(lambda argv: start_local(argv, "player_local"), tmp_path / "local.json")
    finally:
        for proc in local:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in local:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    report(f"scenario across hosts: {across['by_reason']}\nscenario on one host:  {one_host['by_reason']}")
    # what the scenario file implies: inside, near the boundary and the centre accepted; one of each refusal
    implied = {"ACCEPTED": 3, "OUTSIDE_STABLE_DOMAIN": 1, "NOT_FINITE": 1, "WRONG_FRAME": 1, "STALE_STAMP": 1}
    assert one_host["by_reason"] == implied, one_host
    assert across["by_reason"] == one_host["by_reason"]
    assert across["requests_published"] == across["verdicts"] == one_host["verdicts"]


def _percentiles(samples: list[float]) -> tuple[float, float]:
    ordered = sorted(samples)
    p99 = ordered[min(len(ordered) - 1, int(round(0.99 * (len(ordered) - 1))))]
    return statistics.median(ordered), p99


def test_request_to_verdict_latency_across_hosts(system, report):
    results = {}
    for host, label in (("C", "across hosts (C -> monitor in B -> C)"), ("B", "same host as the monitor (B)")):
        samples = system[host].ask({"cmd": "latency", "n": 200, "x": 0.05, "y": 0.0, "gap": 0.005}, "latency",
                                   timeout=120.0)["samples"]
        lost = sum(s is None for s in samples)
        assert lost == 0, f"{lost} of 200 requests from {host} got no verdict"
        p50, p99 = _percentiles(samples)
        results[label] = (p50, p99, max(samples))
    for label, (p50, p99, worst) in results.items():
        report(f"request -> verdict latency, {label}: p50 {p50 * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms, "
              f"max {worst * 1e3:.2f} ms (200 requests)")
    _alive(system)


def test_partition_of_the_plant_goes_stale_and_recovers_without_restarts(system, report):
    network, probe_a, probe_b = system["network"], system["A"], system["B"]
    held = probe_a.wait_for(lambda e: e["event"] == "state", 10.0, since=len(probe_a.snapshot()))
    assert held is not None and held["reference_status"] == 0, held
    reference = held["ref"]  # the last accepted reference, followed by the plant
    assert probe_b.wait_for(lambda e: e["event"] == "diag" and e["level"] == OK, 10.0,
                            since=len(probe_b.snapshot())) is not None
    pids = {name: system[name].pid for name in ("plant", "monitor", "recorder")}
    a_mark, b_mark = len(probe_a.snapshot()), len(probe_b.snapshot())
    t_down = time.monotonic()
    network.set_link("A", up=False)
    try:
        stale = probe_b.wait_for(lambda e: e["event"] == "diag" and e["level"] == STALE, 10.0, since=b_mark)
        assert stale is not None, probe_b.snapshot("diag", since=b_mark)[-3:]
        stale_after = stale["t"] - t_down
        time.sleep(max(0.0, 3.0 - (time.monotonic() - t_down)))  # a 3 s partition
    finally:
        t_up = time.monotonic()
        network.set_link("A", up=True)
    during = [e for e in probe_a.snapshot("state", since=a_mark) if e["t"] < t_up]
    assert len(during) > 10, "the plant's own host saw no state during the partition"
    assert all(e["ref"] == reference and e["status"] == 0 for e in during), during[-3:]
    up_mark = len(probe_b.snapshot())
    ok = probe_b.wait_for(lambda e: e["event"] == "diag" and e["level"] == OK and e["t"] > t_up, 30.0, since=up_mark)
    assert ok is not None, probe_b.snapshot("diag", since=up_mark)[-3:]
    recovered_after = ok["t"] - t_up
    report(f"partition of A: monitor diagnostics STALE {stale_after:.2f} s after link down "
          f"(stale_timeout_s 1.0); OK again {recovered_after:.2f} s after link up")
    assert stale_after < 2.0
    _alive(system)
    assert {name: system[name].pid for name in pids} == pids  # no restart
    after = probe_a.wait_for(lambda e: e["event"] == "state" and e["t"] > t_up + 0.5, 10.0, since=a_mark)
    assert after is not None and after["ref"] == reference and after["reference_status"] == 0, after
    network.check()


def test_bag_holds_every_verdict_published_while_the_recorder_was_connected(system, report):
    probe_c, recorder = system["C"], system["recorder"]
    samples = probe_c.ask({"cmd": "latency", "n": 20, "x": 0.04, "y": -0.01, "gap": 0.01}, "latency")["samples"]
    assert None not in samples
    time.sleep(0.5)
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=30) == 0, Path(recorder.log_path).read_text()[-2000:]
    seen = probe_c.ask({"cmd": "count", "settle": 0.5}, "count")
    from rosbags.rosbag2 import Reader

    counts: dict[str, int] = {}
    with Reader(system["work"] / "multihost") as reader:
        for connection, _timestamp, _raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    report(f"bag (recorder in C): {dict(sorted(counts.items()))}; probe in C saw {seen['verdicts']} verdicts")
    assert seen["verdicts"] >= 20  # 427 after the whole module: scenario 7, latency 2 x 200, these 20
    assert counts.get("/cdpr/verdict", 0) == seen["verdicts"]
