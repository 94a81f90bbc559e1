"""Monitor faults: SIGKILL + restart (cached domain, refuses until ready), a 1 kHz reference flood."""

from __future__ import annotations

import signal
import time

import pytest
from cdpr_stability_msgs.msg import ReferenceVerdict

from fault_helpers import PLANT_ARGS, ROOT, Link, node_command, ready_seconds, rss_kib

NOT_READY = ReferenceVerdict.REASON_DOMAIN_NOT_READY


def start_monitor_and_flood(ros_processes, link: Link, cache_dir, name: str, timeout: float = 60.0):
    """Start a monitor and publish an inside request every 10 ms from that moment until 0.3 s after its domain
    arrives.

    Returns (process, seconds from start to the latched domain, verdicts received meanwhile and just after).
    """
    link.domains.clear()
    first = len(link.verdicts)
    started = time.monotonic()
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={cache_dir}", "max_reference_age_s:=5.0"),
                                  name, cwd=ROOT)
    deadline = started + timeout
    while not link.domains and time.monotonic() < deadline and monitor.poll() is None:
        link.requests.publish(link.message(0.02, 0.0))
        link.test_node.executor.spin_once(timeout_sec=0.01)
    elapsed = time.monotonic() - started
    assert link.domains, monitor.log_path.read_text()[-3000:]
    # the flood goes on for 0.3 s once the domain is out: those requests must be accepted
    until = time.monotonic() + 0.3
    while time.monotonic() < until:
        link.requests.publish(link.message(0.02, 0.0))
        link.test_node.executor.spin_once(timeout_sec=0.01)
    link.spin_until(lambda: False, 0.3)  # verdicts still in flight
    return monitor, elapsed, link.verdicts[first:]


def check_fail_safe(verdicts, domain) -> int:
    """Every verdict given before the domain was ready is DOMAIN_NOT_READY; the later ones accept."""
    ready_ns = domain.header.stamp.sec * 10**9 + domain.header.stamp.nanosec
    refused = 0
    for verdict in verdicts:
        stamp = verdict.header.stamp.sec * 10**9 + verdict.header.stamp.nanosec
        if not verdict.domain_id:
            assert verdict.reason == NOT_READY and not verdict.accepted, verdict.reason_text
            assert stamp <= ready_ns + 100_000_000
            refused += 1
        else:
            assert stamp >= ready_ns - 100_000_000
            assert verdict.accepted and verdict.domain_id == domain.domain_id, verdict.reason_text
    return refused


@pytest.mark.timeout(90)
def test_monitor_killed_and_restarted_reloads_its_cached_domain_and_refuses_until_ready(
        ros_processes, test_node, tmp_path):
    cache = tmp_path / "cache"
    ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    link = Link(test_node, verdict_depth=1000)
    assert link.spin_until(lambda: link.states, 30.0)

    fresh, fresh_s, fresh_verdicts = start_monitor_and_flood(ros_processes, link, cache, "monitor_fresh")
    domain = link.domains[-1]
    # Every verdict before the domain is refused (asserted inside). How many fall in that window depends on
    # how fast the domain computes versus DDS matching; the no-plant case in tests/nodes has a certain refusal.
    check_fail_safe(fresh_verdicts, domain)
    assert any(v.accepted for v in fresh_verdicts)
    assert len(list(cache.glob("*.npz"))) == 1

    fresh.send_signal(signal.SIGKILL)
    fresh.wait(timeout=10)
    restarted, cached_s, cached_verdicts = start_monitor_and_flood(ros_processes, link, cache, "monitor_restarted")
    assert link.domains[-1].domain_id == domain.domain_id
    refused = check_fail_safe(cached_verdicts, link.domains[-1])
    assert any(v.accepted for v in cached_verdicts)

    (fresh_compute,), (cached_load,) = ready_seconds(fresh.log_path), ready_seconds(restarted.log_path)
    print(f"start -> domain: fresh {fresh_s:.2f} s (compute {fresh_compute:.2f} s), "
          f"restart {cached_s:.2f} s (load {cached_load:.2f} s); refused after restart: {refused}")
    # the restart read the domain and its margin index from the file (nothing rebuilt) ...
    assert "loaded from the cache" in restarted.log_path.read_text()
    # ... hence a fraction of a fresh compute, both measured here under the same load (0.04-0.14 s against
    # 0.5-2 s seen on a loaded 2-core machine: the ratio reaches ~0.3 when the compute is fast, hence 0.5)
    assert cached_load < 0.5 * fresh_compute and cached_load < 1.0
    # (start -> domain is now process start-up + DDS matching on both sides, ~1 s of noise on a loaded machine:
    # not compared; the log line and the load time above are what tell a cache hit from a recompute)
    assert restarted.poll() is None


@pytest.mark.timeout(90)
def test_reference_flood_keeps_memory_bounded_and_the_latest_verdict_comes_out(ros_processes, test_node, tmp_path):
    ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path}", "max_reference_age_s:=5.0"),
                                  "monitor", cwd=ROOT)
    link = Link(test_node, verdict_depth=1000)
    assert link.spin_until(lambda: link.domains and link.requests.get_subscription_count() > 0, 60.0)
    assert link.request(link.message(0.02, 0.0)).accepted

    rss_per_second: list[list[int]] = []
    sent, period = 0, 1e-3
    start = time.monotonic()
    while (elapsed := time.monotonic() - start) < 5.0:
        second = int(elapsed)
        if len(rss_per_second) <= second:
            rss_per_second.append([])
        # alternate inside / outside / bad requests
        x = (0.01, 0.3, float("nan"), 0.05)[sent % 4]
        link.requests.publish(link.message(x, 0.001 * (sent % 7)))
        sent += 1
        if sent % 50 == 0:
            rss_per_second[second].append(rss_kib(monitor.pid))
            link.test_node.executor.spin_once(timeout_sec=0)
        next_at = start + sent * period
        while time.monotonic() < next_at:
            pass
    rate = sent / (time.monotonic() - start)
    last = link.message(0.0123, 0.0045)
    link.requests.publish(last)
    assert link.spin_until(lambda: any(v.request.point.x == 0.0123 and v.request.point.y == 0.0045
                                       for v in link.verdicts[-50:]), 20.0), "the latest request got no verdict"
    verdict = next(v for v in reversed(link.verdicts) if v.request.point.x == 0.0123)
    assert verdict.accepted and verdict.request.header.stamp == last.header.stamp
    first_s, last_s = max(rss_per_second[0]), max(rss_per_second[-1])
    print(f"flood: {sent} requests at {rate:.0f} Hz, {len(link.verdicts)} verdicts; "
          f"monitor RSS {first_s / 1024:.1f} -> {last_s / 1024:.1f} MiB")
    assert rate > 700
    assert last_s < first_s * 1.15 + 10 * 1024  # no unbounded growth (slack: allocator, DDS buffers)
    assert monitor.poll() is None
    assert link.spin_until(lambda: link.diagnostics, 5.0)
