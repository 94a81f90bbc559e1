"""Conversions between the core's objects and ROS messages (one place for each)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import PlantConfiguration
from geometry_msgs.msg import Point

from cdpr_stability.domain.artifact import SPACED_JSON, canonical_hash
from cdpr_stability.model import CDPRParams, ControllerKind


def configuration_hash(params: CDPRParams, controller: str, omega0: float) -> str:
    """sha256 (16 hex) of what changes the closed-loop dynamics: model, controller, ω0."""
    return canonical_hash({"params": params.to_dict(), "controller": controller, "omega0": omega0}, SPACED_JSON)[:16]


def configuration_message(params: CDPRParams, controller: ControllerKind, omega0: float, *,
                          unilateral: bool, rate_hz: float, step_s: float, stamp: Time, frame_id: str
                          ) -> PlantConfiguration:
    msg = PlantConfiguration()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.controller = controller.value
    msg.omega0 = float(omega0)
    msg.damping_ratio = params.xi
    msg.mass = params.m
    msg.inertia = params.inertia
    msg.radius = params.radius
    msg.friction = params.b
    msg.mean_torque = params.c_moy
    msg.winders = [Point(x=float(x), y=float(y)) for x, y in params.winders]
    msg.unilateral_cables = bool(unilateral)
    msg.rate_hz = float(rate_hz)
    msg.step_s = float(step_s)
    msg.config_hash = configuration_hash(params, controller.value, omega0)
    return msg


def params_from_configuration(msg: PlantConfiguration) -> tuple[CDPRParams, ControllerKind, float]:
    """Inverse of :func:`configuration_message` (raises ModelParameterError on invalid content)."""
    params = CDPRParams(
        m=msg.mass, inertia=msg.inertia, radius=msg.radius, b=msg.friction, xi=msg.damping_ratio,
        c_moy=msg.mean_torque, winders=tuple((p.x, p.y) for p in msg.winders),
    )
    return params, ControllerKind(msg.controller), float(msg.omega0)
