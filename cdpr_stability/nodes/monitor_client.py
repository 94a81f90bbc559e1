"""The client's side of the monitor, as nav2's ``BasicNavigator`` is the client's side of Nav2.

A :class:`MonitorClient` lives on a node its caller owns and spins; it knows the monitor's topic and
service names (:mod:`cdpr_stability.nodes.topics`, resolved in that node's namespace unless the
caller gives another) and their QoS, so a client writes ``client.request(0.05, 0.0)`` and
``client.check(0.3, 0.0)`` instead of repeating them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cdpr_stability_msgs.msg import DomainDescription, ReferenceVerdict, StabilityMargin
from cdpr_stability_msgs.srv import CheckReference
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.task import Future

from cdpr_stability.nodes.common import WORKSPACE_FRAME
from cdpr_stability.nodes.topics import CHECK_REFERENCE, DOMAIN, LATCHED, MARGIN, REFERENCE, REFERENCE_REQUEST, VERDICT

Callback = Callable[[Any], None]


class MonitorClient:
    """Requests to the monitor, and its answers.

    ``on_verdict`` / ``on_margin`` / ``on_domain`` / ``on_reference``: a subscription is made for each
    callback given (the domain and the reference in force latched, so a late client still gets them).
    ``namespace``: where the monitor's names resolve (``"/cdpr"``); None: the node's own namespace.
    The ``check_reference`` client is created at the first :meth:`check`, so a client that only
    requests adds nothing else to the graph.
    """

    def __init__(self, node: Node, *, namespace: str | None = None, on_verdict: Callback | None = None,
                 on_margin: Callback | None = None, on_domain: Callback | None = None,
                 on_reference: Callback | None = None, request_depth: int = 10, verdict_depth: int = 50) -> None:
        self.node = node
        self._prefix = "" if namespace is None else namespace.rstrip("/") + "/"
        self.requests = node.create_publisher(PointStamped, self.name(REFERENCE_REQUEST), request_depth)
        subscriptions = ((ReferenceVerdict, VERDICT, on_verdict, verdict_depth),
                         (StabilityMargin, MARGIN, on_margin, 10),
                         (DomainDescription, DOMAIN, on_domain, LATCHED),
                         (PointStamped, REFERENCE, on_reference, LATCHED))
        self.subscriptions = {topic: node.create_subscription(msg_type, self.name(topic), callback, qos)
                              for msg_type, topic, callback, qos in subscriptions if callback is not None}
        self._check_client = None

    def name(self, topic: str) -> str:
        """The name of one of the monitor's topics or services as this client uses it."""
        return self._prefix + topic

    def request_message(self, x: float, y: float, *, stamp=None, frame_id: str = WORKSPACE_FRAME) -> PointStamped:
        """A request for (x, y) in ``frame_id``, stamped ``stamp`` (an rclpy Time; None: now)."""
        msg = PointStamped()
        msg.header.stamp = (stamp if stamp is not None else self.node.get_clock().now()).to_msg()
        msg.header.frame_id = frame_id
        msg.point.x, msg.point.y = float(x), float(y)
        return msg

    def request(self, x: float, y: float, *, stamp=None, frame_id: str = WORKSPACE_FRAME) -> PointStamped:
        """Publish a request on ``reference_request``; the monitor answers on ``verdict``. Returns it."""
        msg = self.request_message(x, y, stamp=stamp, frame_id=frame_id)
        self.requests.publish(msg)
        return msg

    def request_subscribers(self) -> int:
        """How many subscriptions the requests are matched with (the monitor's, a recorder's, ...)."""
        return self.requests.get_subscription_count()

    def check_request(self, x: float, y: float, *, stamp=None,
                      frame_id: str = WORKSPACE_FRAME) -> CheckReference.Request:
        """The ``check_reference`` request for (x, y) (see :meth:`request_message`)."""
        return CheckReference.Request(reference=self.request_message(x, y, stamp=stamp, frame_id=frame_id))

    def check(self, x: float, y: float, *, stamp=None, frame_id: str = WORKSPACE_FRAME) -> Future:
        """Ask ``check_reference`` (a dry run: the verdict without applying it); the future's result is a
        ``CheckReference.Response``. A call made right after discovery may go unanswered (the reply writer
        matches later than the request reader): repeat it, as the tests' ``SpinningNode.call`` does."""
        return self.checker.call_async(self.check_request(x, y, stamp=stamp, frame_id=frame_id))

    @property
    def checker(self):
        """The ``check_reference`` service client (created at first use)."""
        if self._check_client is None:
            self._check_client = self.node.create_client(CheckReference, self.name(CHECK_REFERENCE))
        return self._check_client
