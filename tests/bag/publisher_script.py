"""Test helper (run as a subprocess): publishes known messages once the recorder subscribed.

usage: publisher_script.py N_STRINGS M_POSES [--namespace /cdpr]

Publishes on <ns>/chatter (std_msgs/String, reliable volatile depth 100), <ns>/pose
(geometry_msgs/PoseStamped, reliable volatile depth 50) and a latched <ns>/config
(std_msgs/String, transient_local depth 1, published once *before* any subscriber).
Waits for a subscription on each volatile topic, publishes, then waits for the
subscriber to have had time to receive, and prints "DONE" on stdout.
"""

import sys
import time

from cdpr_stability.rosenv import ensure_localhost


def main() -> int:
    n_strings, n_poses = int(sys.argv[1]), int(sys.argv[2])
    ns = sys.argv[sys.argv.index("--namespace") + 1] if "--namespace" in sys.argv else ""
    ensure_localhost()
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node("bag_test_publisher")
    latched = node.create_publisher(
        String, f"{ns}/config", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                           reliability=ReliabilityPolicy.RELIABLE))
    latched.publish(String(data="latched-config"))
    chatter = node.create_publisher(String, f"{ns}/chatter", 100)
    pose = node.create_publisher(PoseStamped, f"{ns}/pose", 50)
    print("READY", flush=True)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and (
        chatter.get_subscription_count() == 0 or pose.get_subscription_count() == 0
        or latched.get_subscription_count() == 0
    ):
        rclpy.spin_once(node, timeout_sec=0.05)
    if chatter.get_subscription_count() == 0 or pose.get_subscription_count() == 0:
        print("NO SUBSCRIBER", flush=True)
        return 3
    time.sleep(0.3)  # let the reliable connection settle in both directions
    for i in range(max(n_strings, n_poses)):
        if i < n_strings:
            chatter.publish(String(data=f"message {i}"))
        if i < n_poses:
            msg = PoseStamped()
            msg.header.frame_id = "cdpr_base"
            msg.header.stamp.sec = i
            msg.pose.position.x = float(i)
            msg.pose.position.y = -0.5 * i
            msg.pose.orientation.w = 1.0
            pose.publish(msg)
        time.sleep(0.002)
    # keep the publishers alive until the subscriber has drained them
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("DONE", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
