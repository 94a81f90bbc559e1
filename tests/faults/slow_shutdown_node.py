"""A node whose destroy_node takes ``argv[1]`` seconds, run by run_node (the double-SIGINT tests)."""

import sys
import time

from cdpr_stability.nodes.common import run_node


def make_node():
    from rclpy.node import Node

    class SlowShutdown(Node):
        def __init__(self):
            super().__init__("slow_shutdown")
            self.create_timer(0.1, lambda: None)
            print("ready", flush=True)

        def destroy_node(self):
            print("destroying", flush=True)
            time.sleep(float(sys.argv[1]))
            print("destroyed", flush=True)
            super().destroy_node()

    return SlowShutdown()


if __name__ == "__main__":
    sys.exit(run_node(make_node, "usage", [sys.argv[0]]))
