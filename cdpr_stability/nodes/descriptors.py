"""Parameter declaration with descriptors (range, read-only, description text)."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter


def declare_float(node: Node, name: str, default: float, low: float, high: float, text: str,
                  *, read_only: bool = False) -> float:
    """Declare a double parameter restricted to [low, high]; returns its value."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        description=text,
        read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)],
    )
    return float(node.declare_parameter(name, float(default), descriptor).value)


def declare_int(node: Node, name: str, default: int, low: int, high: int, text: str,
                *, read_only: bool = False) -> int:
    """Declare an integer parameter restricted to [low, high]; returns its value."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER,
        description=text,
        read_only=read_only,
        integer_range=[IntegerRange(from_value=int(low), to_value=int(high), step=1)],
    )
    return int(node.declare_parameter(name, int(default), descriptor).value)


def declare_value(node: Node, name: str, default, parameter_type: int, text: str,
                  *, read_only: bool = False, constraints: str = ""):
    """Declare a bool / string / array parameter; ``constraints`` documents what is accepted."""
    descriptor = ParameterDescriptor(
        type=parameter_type, description=text, read_only=read_only, additional_constraints=constraints
    )
    return node.declare_parameter(name, default, descriptor).value


def declare_string_list(node: Node, name: str, text: str, *, read_only: bool = False) -> list[str]:
    """Declare a string-array parameter that may stay unset (an empty list literal, ``[]``, would be read
    as a byte array); returns its non-empty items, [] when it is unset."""
    descriptor = ParameterDescriptor(type=ParameterType.PARAMETER_STRING_ARRAY, description=text, read_only=read_only)
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor).value
    return [item for item in value or () if item]
