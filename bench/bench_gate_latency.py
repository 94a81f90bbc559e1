"""Reference request -> verdict and margin received over DDS (loopback): p50 / p99 at 200 Hz.

Runs the real plant and monitor as separate processes. Baseline in the same run: a bare echo node
(a process that republishes each PointStamped it receives), i.e. the DDS round trip with no work.
Target: monitor p99 <= 5 ms. Prints one table.
"""

from __future__ import annotations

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
COUNT = 1000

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


def measure(node, request_topic: str, reply_type, reply_topic: str, key) -> list[float]:
    """Publish COUNT requests at RATE_HZ; latency = first reply carrying the request's id."""
    import rclpy
    from geometry_msgs.msg import PointStamped

    sent: dict[float, float] = {}
    latencies: list[float] = []

    def on_reply(msg) -> None:
        ident = key(msg)
        if ident in sent:
            latencies.append(time.perf_counter() - sent.pop(ident))

    node.create_subscription(reply_type, reply_topic, on_reply, 100)
    pub = node.create_publisher(PointStamped, request_topic, 100)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    period = 1.0 / RATE_HZ
    next_time = time.perf_counter()
    for i in range(COUNT):
        msg = PointStamped()
        msg.header.frame_id = "cdpr_base"
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.point.x = 0.02 + 1e-6 * i  # unique id, inside the domain
        sent[msg.point.x] = time.perf_counter()
        pub.publish(msg)
        next_time += period
        while time.perf_counter() < next_time:
            rclpy.spin_once(node, timeout_sec=max(0.0, next_time - time.perf_counter()))
    end = time.monotonic() + 2.0
    while sent and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return latencies


def main() -> None:
    ensure_localhost()
    import rclpy
    from cdpr_stability_msgs.msg import ReferenceVerdict, StabilityMargin
    from geometry_msgs.msg import PointStamped

    domain_id = random.randint(1, 100)
    env = child_environment(domain_id)
    cache = tempfile.mkdtemp(prefix="cdpr_bench_cache_")
    args = ["--ros-args", "-r", "__ns:=/cdpr"]
    procs = [
        subprocess.Popen([sys.executable, "-c", ECHO], env=env, cwd=ROOT),
        subprocess.Popen([sys.executable, "-m", "cdpr_stability.nodes.plant", *args], env=env, cwd=ROOT,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
        subprocess.Popen([sys.executable, "-m", "cdpr_stability.nodes.monitor", *args, "-p", f"cache_dir:={cache}"],
                         env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
    ]
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    rclpy.init()
    node = rclpy.create_node("latency_bench")
    try:
        ready = []
        from cdpr_stability_msgs.msg import DomainDescription
        from rclpy.qos import DurabilityPolicy, QoSProfile

        node.create_subscription(DomainDescription, "/cdpr/domain", ready.append,
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        deadline = time.monotonic() + 120
        while not ready and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not ready:
            raise SystemExit("monitor did not publish a domain in 120 s")
        echo = measure(node, "/cdpr/echo_in", PointStamped, "/cdpr/echo_out", lambda m: m.point.x)
        verdict = measure(node, "/cdpr/reference_request", ReferenceVerdict, "/cdpr/verdict",
                          lambda m: m.request.point.x)
        margin = measure(node, "/cdpr/reference_request", StabilityMargin, "/cdpr/margin",
                         lambda m: m.reference.x)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=10)
    base50, base99 = percentiles(echo)
    print(f"{'path (200 Hz, loopback DDS)':40} {'n':>5} {'p50 ms':>8} {'p99 ms':>8} {'p99 ratio':>10}  target p99 <= 5 ms")
    for name, samples in (("echo node (baseline)", echo), ("request -> verdict", verdict),
                          ("request -> margin", margin)):
        p50, p99 = percentiles(samples)
        print(f"{name:40} {len(samples):5d} {p50:8.3f} {p99:8.3f} {p99 / base99:10.2f}")


if __name__ == "__main__":
    main()
