"""Temporary smoke run until the node suite exists: a message crosses loopback DDS."""

from __future__ import annotations

import time

from cdpr_stability.rosenv import ensure_localhost


def run_smoke() -> int:
    ensure_localhost()
    import rclpy
    from cdpr_stability_msgs.msg import PlantState

    rclpy.init()
    try:
        node = rclpy.create_node("cdpr_smoke")
        received: list[PlantState] = []
        node.create_subscription(PlantState, "smoke_state", received.append, 10)
        pub = node.create_publisher(PlantState, "smoke_state", 10)
        deadline = time.monotonic() + 10.0
        while not received and time.monotonic() < deadline:
            pub.publish(PlantState(controller="pid", omega0=0.5))
            rclpy.spin_once(node, timeout_sec=0.1)
        print("smoke: PlantState round trip over loopback DDS:", "ok" if received else "FAILED")
        return 0 if received else 1
    finally:
        rclpy.try_shutdown()
