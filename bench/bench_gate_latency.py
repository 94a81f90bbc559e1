"""Reference request -> verdict and margin received over DDS (loopback): p50 / p99 at 200 Hz.

Runs the real plant and monitor as separate processes. Baseline in the same run: a bare echo node
(a process that republishes each PointStamped it receives), i.e. the DDS round trip with no work.
Echo and monitor requests alternate in blocks of BLOCK, so both see the same machine load (other
processes on a shared 2-core machine come and go within seconds); each monitor request is timed to
its verdict and to its margin. Also printed: the CPU time the monitor spent per request.
Target: monitor p99 <= 5 ms. Prints one table.
"""

from __future__ import annotations

import gc
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cdpr_stability.rosenv import child_environment, ensure_localhost

ROOT = Path(__file__).resolve().parents[1]
RATE_HZ = 200.0
COUNT = 1000  # requests per path
BLOCK = 100   # requests per block; echo and monitor blocks alternate

ECHO = """
import rclpy
from rclpy.executors import ExternalShutdownException
from geometry_msgs.msg import PointStamped
rclpy.init()
node = rclpy.create_node("echo")
pub = node.create_publisher(PointStamped, "/cdpr/echo_out", 50)
node.create_subscription(PointStamped, "/cdpr/echo_in", pub.publish, 50)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def percentiles(samples_s: list[float]) -> tuple[float, float]:
    ms = np.array(samples_s) * 1e3
    return float(np.percentile(ms, 50)), float(np.percentile(ms, 99))


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (/proc/<pid>/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Probe:
    """One request topic and the replies timed against it: reply topic -> (id of a reply, latencies)."""

    def __init__(self, node, request_topic: str, replies: dict) -> None:
        from geometry_msgs.msg import PointStamped

        self.pub = node.create_publisher(PointStamped, request_topic, 100)
        self.sent: dict[str, dict[float, float]] = {name: {} for name in replies}
        self.latencies: dict[str, list[float]] = {name: [] for name in replies}
        for name, (reply_type, topic, key) in replies.items():
            node.create_subscription(reply_type, topic, self._on_reply(name, key), 100)

    def _on_reply(self, name: str, key):
        sent, latencies = self.sent[name], self.latencies[name]

        def on_reply(msg) -> None:
            t = sent.pop(key(msg), None)
            if t is not None:
                latencies.append(time.perf_counter() - t)
        return on_reply

    def publish(self, node, x: float) -> None:
        from geometry_msgs.msg import PointStamped

        msg = PointStamped()
        msg.header.frame_id = "cdpr_base"
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.point.x = x  # unique id, inside the domain
        now = time.perf_counter()
        for sent in self.sent.values():
            sent[x] = now
        self.pub.publish(msg)


def run(node, paths: list[Probe]) -> None:
    """COUNT requests per path at RATE_HZ, paths alternating by blocks of BLOCK."""
    import rclpy

    deadline = time.monotonic() + 30
    while any(p.pub.get_subscription_count() == 0 for p in paths) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    period = 1.0 / RATE_HZ
    next_time = time.perf_counter()
    for i in range(COUNT * len(paths)):
        block, j = divmod(i, BLOCK)
        path = paths[block % len(paths)]
        path.publish(node, 0.02 + 1e-6 * (block // len(paths) * BLOCK + j))
        next_time += period
        while time.perf_counter() < next_time:
            rclpy.spin_once(node, timeout_sec=max(0.0, next_time - time.perf_counter()))
    end = time.monotonic() + 2.0
    while any(s for p in paths for s in p.sent.values()) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def stop(procs: list[subprocess.Popen]) -> None:
    """SIGTERM, then SIGKILL what is still running after 10 s (no orphan keeps DDS traffic or a pipe alive)."""
    for proc in procs:
        proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def bench_environment() -> tuple[dict[str, str], str]:
    """A random domain id and a temporary log dir for this process and its children (loopback DDS)."""
    domain_id = random.randint(1, 100)
    log_dir = tempfile.mkdtemp(prefix="cdpr_bench_log_")
    os.environ.update(ROS_DOMAIN_ID=str(domain_id), ROS_LOG_DIR=log_dir)
    return child_environment(domain_id, log_dir), log_dir


def main() -> None:
    ensure_localhost()
    env, log_dir = bench_environment()
    import rclpy
    from cdpr_stability_msgs.msg import DomainDescription, ReferenceVerdict, StabilityMargin
    from geometry_msgs.msg import PointStamped

    from cdpr_stability.nodes.topics import DOMAIN, LATCHED, MARGIN, REFERENCE_REQUEST, VERDICT, absolute

    cache = tempfile.mkdtemp(prefix="cdpr_bench_cache_")
    args = ["--ros-args", "-r", "__ns:=/cdpr"]
    procs = [
        subprocess.Popen([sys.executable, "-c", ECHO], env=env, cwd=ROOT),
        subprocess.Popen([sys.executable, "-m", "cdpr_stability.nodes.plant", *args], env=env, cwd=ROOT,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
        subprocess.Popen([sys.executable, "-m", "cdpr_stability.nodes.monitor", *args, "-p", f"cache_dir:={cache}"],
                         env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
    ]
    monitor_pid = procs[2].pid
    rclpy.init()
    node = rclpy.create_node("latency_bench")
    try:
        ready = []
        node.create_subscription(DomainDescription, absolute(DOMAIN), ready.append, LATCHED)
        deadline = time.monotonic() + 120
        while not ready and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not ready:
            raise SystemExit("monitor did not publish a domain in 120 s")
        echo = Probe(node, "/cdpr/echo_in", {"echo": (PointStamped, "/cdpr/echo_out", lambda m: m.point.x)})
        monitor = Probe(node, absolute(REFERENCE_REQUEST), {
            "verdict": (ReferenceVerdict, absolute(VERDICT), lambda m: m.request.point.x),
            "margin": (StabilityMargin, absolute(MARGIN), lambda m: m.reference.x)})
        gc.collect()
        gc.freeze()  # the bench's own collections would land in the samples of both paths
        cpu0, wall0 = cpu_seconds(monitor_pid), time.monotonic()
        run(node, [echo, monitor])
        cpu1, wall1 = cpu_seconds(monitor_pid), time.monotonic()
        load = os.getloadavg()[0]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop(procs)
    base50, base99 = percentiles(echo.latencies["echo"])
    print(f"{'path (200 Hz, loopback DDS)':40} {'n':>5} {'p50 ms':>8} {'p99 ms':>8} {'p99 ratio':>10}  target p99 <= 5 ms")
    for name, samples in (("echo node (baseline)", echo.latencies["echo"]),
                          ("request -> verdict", monitor.latencies["verdict"]),
                          ("request -> margin", monitor.latencies["margin"])):
        p50, p99 = percentiles(samples)
        print(f"{name:40} {len(samples):5d} {p50:8.3f} {p99:8.3f} {p99 / base99:10.2f}")
    print(f"monitor CPU {cpu1 - cpu0:.2f} s in {wall1 - wall0:.1f} s ({(cpu1 - cpu0) / (wall1 - wall0):.0%} of a core) "
          f"for {COUNT} requests + plant state + timers; machine load average {load:.2f}")


if __name__ == "__main__":
    main()
