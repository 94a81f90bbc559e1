"""Non-default sample values of every cdpr_stability_msgs interface, shared by the peer and the tests."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import (
    BoundaryKind,
    BoundaryPolyline,
    DomainDescription,
    PlantConfiguration,
    PlantState,
    ReferenceVerdict,
    StabilityMargin,
)
from geometry_msgs.msg import Point, PointStamped, Vector3
from std_msgs.msg import Header


def _header(frame: str = "cdpr_base") -> Header:
    return Header(stamp=Time(sec=12, nanosec=345), frame_id=frame)


def plant_state() -> PlantState:
    return PlantState(
        header=_header(),
        position=Point(x=0.01, y=-0.02),
        velocity=Vector3(x=0.3, y=0.4),
        integral=Vector3(x=-1e-3, y=2e-3),
        cable_tensions=[1.0, 2.0, 3.5],
        winding_torques=[0.05, 0.1, 0.175],
        reference=Point(x=0.1, y=0.05),
        controller="pid",
        omega0=0.5,
        sim_time=3.25,
        status=PlantState.STATUS_LEFT_WORKSPACE,
        status_text="left the workspace",
    )


def stability_margin() -> StabilityMargin:
    return StabilityMargin(
        header=_header(),
        reference=Point(x=0.05, y=0.0),
        margin=0.0712,
        inside=True,
        nearest_kind=BoundaryKind(value=BoundaryKind.HOPF),
        nearest_point=Point(x=0.121, y=0.0),
        domain_id="abc123",
    )


def domain_description() -> DomainDescription:
    ring = [Point(x=math.cos(a), y=math.sin(a)) for a in (0.0, 2.0, 4.0)]
    return DomainDescription(
        header=_header(),
        domain_id="abc123",
        controller="pd",
        omega0=0.8,
        parameter_names=["mass", "radius"],
        parameter_values=[1.0, 0.05],
        boundaries=[
            BoundaryPolyline(
                vertices=ring,
                kinds=[BoundaryKind.FOLD, BoundaryKind.BRANCH_POINT, BoundaryKind.TENSION],
                closed=True,
            )
        ],
        area=0.042,
        interior_certified=True,
        interior_min_decay_rate=0.01,
        interior_samples=4096,
        code_version="0.1.0",
    )


def plant_configuration() -> PlantConfiguration:
    return PlantConfiguration(
        header=_header(),
        controller="pd",
        omega0=0.8,
        damping_ratio=0.7,
        mass=1.0,
        inertia=50e-6,
        radius=0.05,
        friction=0.7,
        mean_torque=0.05,
        winders=[Point(x=0.866, y=0.5), Point(x=-0.866, y=0.5), Point(x=0.0, y=-1.0)],
        unilateral_cables=True,
        rate_hz=100.0,
        step_s=0.001,
        config_hash="deadbeef",
    )


def reference_verdict() -> ReferenceVerdict:
    return ReferenceVerdict(
        header=_header(),
        request=PointStamped(header=_header("world"), point=Point(x=0.4, y=0.1)),
        accepted=False,
        clamped=False,
        reason=ReferenceVerdict.REASON_WRONG_FRAME,
        reason_text="frame 'world' is not 'cdpr_base'",
        boundary_kind=BoundaryKind(value=BoundaryKind.WORKSPACE),
        margin=-0.2,
        reference_in_force=Point(x=0.01, y=0.0),
        domain_id="abc123",
    )


SAMPLES = {
    "plant_state": plant_state,
    "stability_margin": stability_margin,
    "domain_description": domain_description,
    "plant_configuration": plant_configuration,
    "reference_verdict": reference_verdict,
}
