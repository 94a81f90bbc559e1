"""``visualizer`` node: the suite as RViz / Foxglove markers (``visualization_msgs/MarkerArray``).

A thin adapter over :mod:`cdpr_stability.nodes.markers` (which documents every marker: namespaces,
ids, colours). Subscribes ``domain`` and ``configuration`` (transient local), ``state``,
``reference`` (transient local) and ``verdict``; publishes

- ``markers/domain`` (transient local, depth 1): on every new domain or winder set, the usable
  boundary coloured by kind, its labels and the winder triangle, after a DELETEALL;
- ``markers/live`` at ``rate_hz``: cables, platform, reference in force, last rejected request.

Run::

    python -m cdpr_stability.nodes.visualizer --ros-args -r __ns:=/cdpr
"""

from __future__ import annotations

import sys

from cdpr_stability_msgs.msg import DomainDescription, PlantConfiguration, PlantState, ReferenceVerdict
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from cdpr_stability.nodes.common import WORKSPACE_FRAME, run_node
from cdpr_stability.nodes.descriptors import declare_float, declare_value
from cdpr_stability.nodes.markers import domain_markers, live_markers, winders_of
from cdpr_stability.nodes.topics import CONFIGURATION, DOMAIN, LATCHED, REFERENCE, STATE, VERDICT

USAGE = """visualizer: the suite's domain, plant and verdicts as RViz / Foxglove markers.

  ros2 run cdpr_stability visualizer --ros-args -r __ns:=/cdpr

Topics: sub domain, configuration, reference (transient local), state, verdict; pub markers/domain
(MarkerArray, transient local), markers/live (MarkerArray at rate_hz). Parameters (read-only):
frame_id (cdpr_base: RViz's fixed frame), rate_hz (10), line_width (0.003 m), text_height (0.015 m)."""


class Visualizer(Node):
    def __init__(self) -> None:
        super().__init__("visualizer")
        self.frame_id = declare_value(self, "frame_id", WORKSPACE_FRAME, ParameterType.PARAMETER_STRING,
                                      "Frame of every marker (the suite's workspace frame; RViz's fixed frame).",
                                      read_only=True)
        rate_hz = declare_float(self, "rate_hz", 10.0, 0.1, 100.0, "Publication rate of markers/live [Hz].",
                                read_only=True)
        self.line_width = declare_float(self, "line_width", 0.003, 1e-4, 0.1,
                                        "Width of boundary, triangle and cable lines [m].", read_only=True)
        self.text_height = declare_float(self, "text_height", 0.015, 1e-3, 1.0, "Height of the labels [m].",
                                         read_only=True)
        self.domain: DomainDescription | None = None
        self.configuration: PlantConfiguration | None = None
        self.state: PlantState | None = None
        self.reference: PointStamped | None = None
        self.rejected: ReferenceVerdict | None = None
        self.domain_pub = self.create_publisher(MarkerArray, "markers/domain", LATCHED)
        self.live_pub = self.create_publisher(MarkerArray, "markers/live", 10)
        self.create_subscription(DomainDescription, DOMAIN, self._on_domain, LATCHED)
        self.create_subscription(PlantConfiguration, CONFIGURATION, self._on_configuration, LATCHED)
        self.create_subscription(PlantState, STATE, self._on_state, 10)
        self.create_subscription(PointStamped, REFERENCE, self._on_reference, LATCHED)
        self.create_subscription(ReferenceVerdict, VERDICT, self._on_verdict, 50)
        self.create_timer(1.0 / rate_hz, self._publish_live)

    @property
    def winders(self):
        return winders_of(self.domain, self.configuration)

    def _on_domain(self, msg: DomainDescription) -> None:
        self.domain = msg
        count = self._publish_domain()
        self.get_logger().info(f"domain {msg.domain_id[:12]}: {count} markers on markers/domain")

    def _on_configuration(self, msg: PlantConfiguration) -> None:
        self.configuration = msg
        self._publish_domain()

    def _on_state(self, msg: PlantState) -> None:
        self.state = msg

    def _on_reference(self, msg: PointStamped) -> None:
        self.reference = msg

    def _on_verdict(self, msg: ReferenceVerdict) -> None:
        if not msg.accepted:
            self.rejected = msg

    def _publish_domain(self) -> int:
        markers = domain_markers(self.domain, self.winders, frame_id=self.frame_id,
                                 stamp=self.get_clock().now().to_msg(), line_width=self.line_width,
                                 text_height=self.text_height)
        self.domain_pub.publish(markers)
        return len(markers.markers)

    def _publish_live(self) -> None:
        if self.state is None and self.reference is None and self.rejected is None:
            return
        markers = live_markers(self.state, self.winders, None if self.reference is None else self.reference.point,
                               self.rejected, frame_id=self.frame_id, stamp=self.get_clock().now().to_msg(),
                               line_width=self.line_width, text_height=self.text_height)
        self.live_pub.publish(markers)


def main() -> int:
    return run_node(Visualizer, USAGE)


if __name__ == "__main__":
    sys.exit(main())
