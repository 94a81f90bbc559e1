"""A separate ROS process for the interface tests.

``publish``: publishes every sample message on topic ``sample/<name>`` until killed.
``serve``: serves ``check_reference`` (CheckReference), answering a verdict that echoes the
request and a margin whose value is the request's x + y.
"""

from __future__ import annotations

import sys

import rclpy
from cdpr_stability_msgs.msg import BoundaryKind, ReferenceVerdict, StabilityMargin
from cdpr_stability_msgs.srv import CheckReference
from rclpy.executors import ExternalShutdownException

from interface_samples import SAMPLES


def publish(node) -> None:
    publishers = {name: node.create_publisher(type(make()), f"sample/{name}", 10) for name, make in SAMPLES.items()}

    def tick() -> None:
        for name, make in SAMPLES.items():
            publishers[name].publish(make())

    node.create_timer(0.05, tick)


def serve(node) -> None:
    def check(request: CheckReference.Request, response: CheckReference.Response) -> CheckReference.Response:
        point = request.reference.point
        response.verdict = ReferenceVerdict(request=request.reference, accepted=True, reason=ReferenceVerdict.REASON_ACCEPTED)
        response.margin = StabilityMargin(
            reference=point, margin=point.x + point.y, inside=True, nearest_kind=BoundaryKind(value=BoundaryKind.FOLD)
        )
        return response

    node.create_service(CheckReference, "check_reference", check)


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("interface_peer")
    {"publish": publish, "serve": serve}[sys.argv[1]](node)
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
