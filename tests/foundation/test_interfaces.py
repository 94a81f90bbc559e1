"""Every custom message and the service: serialisation round trip, and across two processes over DDS."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message

sys.path.insert(0, str(Path(__file__).parent))
from interface_samples import SAMPLES  # noqa: E402

PEER = str(Path(__file__).parent / "interface_peer.py")


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_serialize_round_trip(name):
    message = SAMPLES[name]()
    data = serialize_message(message)
    back = deserialize_message(data, type(message))
    assert back == message
    assert back != type(message)(), "the sample must differ from the default message"


def test_service_types_round_trip():
    from cdpr_stability_msgs.srv import CheckReference
    from geometry_msgs.msg import Point, PointStamped

    request = CheckReference.Request(reference=PointStamped(point=Point(x=0.2, y=-0.1)))
    assert deserialize_message(serialize_message(request), CheckReference.Request) == request
    response = CheckReference.Response()
    response.verdict.reason_text = "ok"
    response.margin.margin = 0.5
    assert deserialize_message(serialize_message(response), CheckReference.Response) == response


def test_every_message_crosses_processes(ros_processes, test_node):
    ros_processes.start([sys.executable, PEER, "publish"], "publisher")
    received: dict[str, object] = {}
    for name, make in SAMPLES.items():
        test_node.node.create_subscription(
            type(make()), f"sample/{name}", lambda msg, name=name: received.setdefault(name, msg), 10
        )
    assert test_node.spin_until(lambda: len(received) == len(SAMPLES), timeout=30.0), sorted(received)
    for name, make in SAMPLES.items():
        assert received[name] == make(), name


def test_check_reference_service_across_processes(ros_processes, test_node):
    from cdpr_stability_msgs.srv import CheckReference
    from geometry_msgs.msg import Point, PointStamped

    ros_processes.start([sys.executable, PEER, "serve"], "server")
    client = test_node.node.create_client(CheckReference, "check_reference")
    response = test_node.call(client, CheckReference.Request(reference=PointStamped(point=Point(x=0.25, y=0.5))),
                              timeout=30.0)
    assert response.verdict.accepted
    assert response.verdict.request.point.x == 0.25
    assert response.margin.margin == pytest.approx(0.75)
