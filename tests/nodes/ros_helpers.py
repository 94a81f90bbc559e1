"""Helpers for node tests: start a suite node as a process, set its parameters over the ROS API."""

from __future__ import annotations

import sys
from pathlib import Path

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from cdpr_stability.nodes.topics import LATCHED

ROOT = Path(__file__).resolve().parents[2]


def node_command(name: str, *parameters: str, namespace: str = "/cdpr", params_file: str | Path | None = None
                 ) -> list[str]:
    """``python -m cdpr_stability.nodes.<name> --ros-args -r __ns:=<namespace> [--params-file F] -p P ...``
    (the ``-p`` overrides after the file, so that they win)."""
    argv = [sys.executable, "-m", f"cdpr_stability.nodes.{name}", "--ros-args", "-r", f"__ns:={namespace}"]
    if params_file is not None:
        argv += ["--params-file", str(params_file)]
    for parameter in parameters:
        argv += ["-p", parameter]
    return argv


def parameter_value(value) -> ParameterValue:
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, list) and all(isinstance(v, float) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    if isinstance(value, list):
        return ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=[str(v) for v in value])
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(value))


def set_parameter(test_node, node_name: str, name: str, value, timeout: float = 10.0):
    """Set one parameter through the node's set_parameters service; returns the SetParametersResult."""
    client = test_node.node.create_client(SetParameters, f"{node_name}/set_parameters")
    response = test_node.call(client, SetParameters.Request(parameters=[Parameter(name=name, value=parameter_value(value))]),
                              timeout)
    test_node.node.destroy_client(client)
    return response.results[0]


class StandInMonitor:
    """A node named ``monitor`` in the plant's namespace (the only publisher a plant follows): it publishes a
    square domain of half-side ``half`` [m] for the plant's configuration and references, as the monitor
    would.  For plant tests that drive the plant without the real gate in front of it."""

    def __init__(self, test_node, config_hash: str, half: float = 0.45, namespace: str = "/cdpr") -> None:
        import rclpy
        from cdpr_stability_msgs.msg import BoundaryKind, BoundaryPolyline, DomainDescription
        from geometry_msgs.msg import Point, PointStamped

        self.test_node = test_node
        self.node = rclpy.create_node("monitor", namespace=namespace, context=test_node.context)
        test_node.executor.add_node(self.node)
        self.reference_pub = self.node.create_publisher(PointStamped, "reference", LATCHED)
        self.domain_pub = self.node.create_publisher(DomainDescription, "domain", LATCHED)
        domain = DomainDescription(domain_id=f"square-{half}", config_hash=config_hash, controller="pid")
        corners = [(half, -half), (half, half), (-half, half), (-half, -half)]
        domain.boundaries = [BoundaryPolyline(vertices=[Point(x=x, y=y) for x, y in corners],
                                              kinds=[BoundaryKind.FOLD] * 4, closed=True)]
        self.domain_pub.publish(domain)

    def send(self, x: float, y: float):
        from geometry_msgs.msg import PointStamped

        msg = PointStamped()
        msg.header.frame_id = "cdpr_base"
        msg.point.x, msg.point.y = x, y
        self.reference_pub.publish(msg)

    def close(self) -> None:
        self.test_node.executor.remove_node(self.node)
        self.node.destroy_node()
