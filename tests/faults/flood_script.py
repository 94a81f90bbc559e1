"""Test / bench helper (run as a subprocess): floods ``<ns>/reference_request`` with mixed requests.

usage: flood_script.py RATE_HZ DURATION_S [--namespace /cdpr] [--name flooder]

Waits for the monitor's subscription, then publishes RATE_HZ requests per second for DURATION_S
seconds, in bursts of 1 ms: half of them bad (far outside, absurd, NaN, just outside, on a winder's
edge, outside the triangle), half inside the domain, alternating; prints "SENT <n>" on stdout when done.
"""

import sys
import time

from cdpr_stability.rosenv import ensure_localhost

BAD = [(0.3, 0.0), (1e308, -1e308), (float("nan"), 0.0), (0.14, 0.0), (0.0, 0.5), (5.0, 5.0)]
GOOD = [(0.02, 0.0), (0.0, 0.03), (-0.03, -0.01), (0.05, 0.02)]


def main() -> int:
    rate, duration = float(sys.argv[1]), float(sys.argv[2])
    ns = sys.argv[sys.argv.index("--namespace") + 1] if "--namespace" in sys.argv else "/cdpr"
    name = sys.argv[sys.argv.index("--name") + 1] if "--name" in sys.argv else "flooder"
    ensure_localhost()
    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PointStamped

    rclpy.init()
    node = rclpy.create_node(name, namespace=ns)
    publisher = node.create_publisher(PointStamped, "reference_request", 1000)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    from rclpy.serialization import serialize_message

    points = [p for pair in zip(GOOD * 3, BAD * 2) for p in pair]    # good, bad, good, bad, ...

    def serialised(now_ns: int) -> list[bytes]:
        """Every request of the cycle, stamped now and serialised once: the flooder's cost per request
        is one raw publish, so that it leaves the CPU to the monitor (an attacker would)."""
        out = []
        for x, y in points:
            msg = PointStamped()
            msg.header.frame_id = "cdpr_base"
            msg.header.stamp = Time(sec=now_ns // 10**9, nanosec=now_ns % 10**9)
            msg.point.x, msg.point.y = x, y
            out.append(serialize_message(msg))
        return out

    sent = 0
    start = time.monotonic()
    batch, batch_time = serialised(node.get_clock().now().nanoseconds), start
    while time.monotonic() - start < duration:
        now = time.monotonic()
        if now - batch_time > 0.1:       # fresh stamps ten times a second
            batch, batch_time = serialised(node.get_clock().now().nanoseconds), now
        due = int((now - start) * rate) + 1
        while sent < due:
            publisher.publish(batch[sent % len(batch)])
            sent += 1
        time.sleep(0.001)
    time.sleep(1.0)      # let the reliable writer deliver what is in flight
    print(f"SENT {sent}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
