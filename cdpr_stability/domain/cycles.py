"""The oscillations born where a ray crosses a Hopf boundary: the engine's limit cycles in r.

Along ``q_r = r e(φ)`` the centre-connected equilibrium loses stability at a Hopf point ``r_H``. The
family of periodic orbits born there (:func:`~cdpr_stability.continuation.continue_limit_cycles`,
free parameter r) says what that loss of stability means for the robot:

* **supercritical** (l1 < 0): stable cycles for ``r > r_H``, of position amplitude growing like
  ``sqrt(r - r_H)`` -- a reference just past the boundary gives a small sustained oscillation;
* **subcritical** (l1 > 0): unstable cycles for ``r < r_H``, *inside* the stable domain -- each one
  surrounds the stable equilibrium at its r and bounds its basin of attraction, so close to such a
  boundary a disturbance of about the cycle's size is enough to leave the equilibrium for good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..continuation import Branch, ContinuationSettings, continue_limit_cycles
from ..continuation.limit_cycles import cycle_values
from ..model import ClosedLoop
from .criticality import criticality_of
from .problems import ray_problem
from .rays import continue_ray


class NoHopfOnRayError(ValueError):
    """The ray's first loss of stability is not a Hopf point (a fold, a branch point, or none)."""


@dataclass(frozen=True)
class RayCycle:
    """One periodic orbit of the family: at reference ``r e(φ)``, period [s], position amplitude
    ``max_t |q(t) - mean q|`` [m], orbital stability, and the state ``u(0)`` on it."""

    r: float
    period: float
    position_amplitude: float
    stable: bool
    state0: np.ndarray

    def to_dict(self) -> dict:
        return {"r": self.r, "period": self.period, "position_amplitude": self.position_amplitude,
                "stable": self.stable, "state0": self.state0.tolist()}


@dataclass
class RayCycles:
    """The Hopf point of ray φ (``r_hopf``, ``omega``, ``l1``) and the cycles born there."""

    phi: float
    r_hopf: float
    omega: float
    l1: float
    cycles: list[RayCycle]
    branch: Branch

    @property
    def criticality(self) -> str:
        return criticality_of(self.l1)


def ray_cycles(cl: ClosedLoop, phi: float, *, max_points: int = 40, r_max: float = 0.6,
               amplitude: float = 1e-3, max_step: float = 0.05) -> RayCycles:
    """The limit cycles born at the first Hopf point on ray ``φ``, ``max_points`` of them from a first
    cycle of (state) amplitude ~``amplitude``; :class:`NoHopfOnRayError` if the ray's first loss of
    stability is not a Hopf point."""
    ray = continue_ray(cl, phi, r_max=r_max)
    hopf = ray.first_loss
    if hopf is None or hopf.kind.value != "H":
        raise NoHopfOnRayError(f"the first loss of stability on the ray φ={math.degrees(phi):g}° is "
                               f"{'none' if hopf is None else hopf.kind.value}, not a Hopf point")
    st = ContinuationSettings(max_points=max_points, init_step=0.005, max_step=max_step, bounds={"r": (0.0, r_max)})
    lc = continue_limit_cycles(ray_problem(cl, phi, vectorised=True), hopf, free="r", settings=st, amplitude=amplitude)
    cycles = []
    tau = np.arange(400) / 400.0                        # one period, uniform in time
    for pt in lc.points:
        u = cycle_values(pt, tau)
        q = u[:, 0:2]
        cycles.append(RayCycle(float(pt.p[0]), float(pt.data["period"]),
                               float(np.max(np.linalg.norm(q - q.mean(axis=0), axis=1))), pt.n_unstable == 0,
                               u[0].copy()))
    return RayCycles(float(phi), float(hopf.p[0]), float(hopf.data["omega"]), float(hopf.data["l1"]), cycles, lc)
