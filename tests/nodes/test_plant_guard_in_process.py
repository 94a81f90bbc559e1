"""The plant's judgement of what it is sent, in-process with the graph answers chosen by the test: a domain or a
reference whose publisher discovery has not identified yet waits, and is taken once it is identified."""

from __future__ import annotations

import time

import pytest
from cdpr_stability_msgs.msg import BoundaryPolyline, DomainDescription, PlantState
from geometry_msgs.msg import Point, PointStamped

from cdpr_stability.gate.integrity import UNKNOWN_NODE, qualified_name
from cdpr_stability.nodes.plant import PlantNode

UNKNOWN = qualified_name("_NODE_NAMESPACE_UNKNOWN_", UNKNOWN_NODE)


@pytest.fixture
def plant(monkeypatch):
    import rclpy

    rclpy.init()
    node = PlantNode()
    graph = {"domain": [UNKNOWN], "reference": [UNKNOWN]}
    monkeypatch.setattr(node, "_publishers_of", lambda topic: graph[topic])
    node.graph = graph
    yield node
    node.destroy_node()
    rclpy.shutdown()


def square_domain(config_hash: str, half: float = 0.2) -> DomainDescription:
    corners = [(half, -half), (half, half), (-half, half), (-half, -half)]
    return DomainDescription(domain_id="square", config_hash=config_hash, boundaries=[BoundaryPolyline(
        vertices=[Point(x=x, y=y) for x, y in corners], kinds=[1, 1, 1, 1], closed=True)])


def wait_for(condition, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.01)
    return condition()


def test_a_domain_from_an_unidentified_publisher_waits_and_is_indexed_once_identified(plant):
    plant._on_domain(square_domain(plant.config_hash))
    time.sleep(0.3)
    assert plant.guard.domain is None and plant._pending_domain is not None
    plant.graph["domain"] = ["/monitor"]          # identified: the plant's namespace is / here
    plant._judge_pending_messages()
    assert wait_for(lambda: plant.guard.domain is not None)
    assert plant.guard.domain.domain_id == "square" and plant._pending_domain is None


def test_a_domain_from_another_node_is_dropped(plant):
    plant.graph["domain"] = ["/rogue"]
    plant._on_domain(square_domain(plant.config_hash))
    assert plant._pending_domain is None and plant.guard.domain is None


def test_a_reference_waits_for_its_publisher_and_its_domain(plant):
    msg = PointStamped()
    msg.point.x = 0.05
    plant._on_reference(msg)
    assert plant._judgement.status == PlantState.REFERENCE_PENDING and tuple(plant.integrator.q_ref) == (0.0, 0.0)
    plant.graph["reference"] = ["/monitor"]
    plant._judge_pending_messages()           # identified, but no domain yet: still pending
    assert plant._judgement.status == PlantState.REFERENCE_PENDING
    plant.graph["domain"] = ["/monitor"]
    plant._on_domain(square_domain(plant.config_hash))
    assert wait_for(lambda: plant.guard.domain is not None)
    plant._judge_pending_messages()
    assert plant._judgement.status == PlantState.REFERENCE_FOLLOWED and tuple(plant.integrator.q_ref) == (0.05, 0.0)
