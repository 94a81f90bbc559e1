"""Helpers of the fault tests: node processes, a request publisher, parameters over the ROS API, RSS."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import DomainDescription, PlantState, ReferenceVerdict
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "nodes"))
from ros_helpers import node_command, set_parameter  # noqa: E402,F401  (one home for both)
from cdpr_stability.nodes.topics import LATCHED  # noqa: E402

PLANT_ARGS = ("time_scale:=10.0", "rate_hz:=50.0")


class Link:
    """The test node's end of the suite: subscriptions to what the monitor / plant publish, a request publisher."""

    def __init__(self, test_node, verdict_depth: int = 100) -> None:
        self.test_node = test_node
        n = test_node.node
        self.verdicts: list[ReferenceVerdict] = []
        self.domains: list[DomainDescription] = []
        self.states: list[PlantState] = []
        self.diagnostics: list[DiagnosticArray] = []
        n.create_subscription(ReferenceVerdict, "/cdpr/verdict", self.verdicts.append, verdict_depth)
        n.create_subscription(DomainDescription, "/cdpr/domain", self.domains.append, LATCHED)
        n.create_subscription(PlantState, "/cdpr/state", self.states.append, 50)
        n.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 50)
        self.requests = n.create_publisher(PointStamped, "/cdpr/reference_request", 10)

    def spin_until(self, condition, timeout: float) -> bool:
        return self.test_node.spin_until(condition, timeout)

    def now_ns(self) -> int:
        return self.test_node.node.get_clock().now().nanoseconds

    def message(self, x: float, y: float, frame: str = "cdpr_base", stamp_ns: int | None = None,
                stamp: Time | None = None) -> PointStamped:
        msg = PointStamped()
        msg.header.frame_id = frame
        if stamp is None:
            ns = self.now_ns() if stamp_ns is None else stamp_ns
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        msg.header.stamp = stamp
        msg.point.x, msg.point.y = x, y
        return msg

    def request(self, msg: PointStamped, timeout: float = 10.0) -> ReferenceVerdict:
        count = len(self.verdicts)
        self.requests.publish(msg)
        assert self.spin_until(lambda: len(self.verdicts) > count, timeout), "no verdict"
        return self.verdicts[-1]


def rss_kib(pid: int) -> int:
    """VmRSS of a process [KiB] from /proc/<pid>/status."""
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"^VmRSS:\s+(\d+) kB", status, re.MULTILINE).group(1))


def ready_seconds(log_path: Path) -> list[float]:
    """Every 'domain ... ready in X s' the monitor logged."""
    return [float(t) for t in re.findall(r"domain \w+ ready in ([0-9.]+) s", Path(log_path).read_text())]
