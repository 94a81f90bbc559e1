"""Cable-tension limits along a ray, two independent ways: the engine's user functions (UZ points of
Γ_k(x*, q_r) − Γ_min on the continued equilibrium branch) against the radial bisection of
``scan_feasibility`` (batched Newton, no continuation)."""

import math

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationSettings, continue_equilibrium
from cdpr_stability.domain.feasibility import scan_feasibility
from cdpr_stability.domain.rays import ray_problem

GAMMA_MIN = 0.02


def _tension(cl, k):
    def g(x, p):
        q = p[0] * np.array([math.cos(p[1]), math.sin(p[1])])
        return float(cl.winding_torques(x[None, :], q[None, :])[0, k]) - GAMMA_MIN
    return g


@pytest.mark.parametrize("phi", [0.0, math.pi / 2, 2.0, -2.5])
def test_first_tension_zero_on_the_ray_matches_the_radial_bisection(loops, phi):
    cl = loops["pid"]
    st = ContinuationSettings(init_step=0.005, max_step=0.02, max_points=400, bounds={"r": (-1e-9, 0.7)},
                              user_functions={f"cable{k}": _tension(cl, k) for k in range(3)})
    br = continue_equilibrium(ray_problem(cl, phi), free="r", settings=st)
    uz = br.special("UZ")
    assert uz, "no tension limit met on the ray"
    first = min(uz, key=lambda sp: sp.p[0])
    r_bisect = float(scan_feasibility(cl, np.array([phi]), gamma_min=GAMMA_MIN).r_tension[0])
    assert math.isfinite(r_bisect)
    assert first.p[0] == pytest.approx(r_bisect, abs=1e-8)
    k = int(first.data["function"][-1])
    q = first.p[0] * np.array([math.cos(phi), math.sin(phi)])
    assert cl.winding_torques(first.x[None, :], q[None, :])[0, k] == pytest.approx(GAMMA_MIN, abs=1e-10)
