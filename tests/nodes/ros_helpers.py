"""Helpers for node tests: start a suite node as a process, set its parameters over the ROS API."""

from __future__ import annotations

import sys
from pathlib import Path

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

ROOT = Path(__file__).resolve().parents[2]
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def node_command(name: str, *parameters: str, namespace: str = "/cdpr") -> list[str]:
    argv = [sys.executable, "-m", f"cdpr_stability.nodes.{name}", "--ros-args", "-r", f"__ns:={namespace}"]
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
