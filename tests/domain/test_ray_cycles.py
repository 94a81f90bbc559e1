"""Oscillations born at the PID Hopf boundary along rays (limit cycles in r), checked against the
plant model's own time simulation."""

import math

import numpy as np
import pytest

from cdpr_stability.domain.cycles import NoHopfOnRayError, ray_cycles
from cdpr_stability.domain.kinds import ray_direction
from cdpr_stability.model.simulate import simulate


@pytest.fixture(scope="module")
def families(loops):
    return {deg: ray_cycles(loops["pid"], math.radians(deg), max_points=30) for deg in (0, 90)}


def test_supercritical_ray_gives_stable_cycles_past_the_boundary(families):
    fam = families[0]
    assert fam.criticality == "supercritical"
    later = fam.cycles[1:]
    assert all(c.r > fam.r_hopf and c.stable for c in later)
    assert later[-1].position_amplitude > 10 * later[0].position_amplitude > 0


def test_subcritical_ray_gives_unstable_cycles_inside_the_domain(families):
    fam = families[90]
    assert fam.criticality == "subcritical"
    later = fam.cycles[1:]
    assert all(c.r < fam.r_hopf and not c.stable for c in later)


@pytest.mark.parametrize("deg", [0, 90])
def test_the_cycles_start_at_the_hopf_frequency(families, deg):
    fam = families[deg]
    assert fam.cycles[0].period == pytest.approx(2 * math.pi / fam.omega, rel=1e-4)
    assert abs(fam.cycles[0].r - fam.r_hopf) < 1e-5


@pytest.mark.parametrize("deg", [0, 90])
def test_a_cycle_is_a_periodic_orbit_of_the_simulated_plant(loops, families, deg):
    """Independent of the collocation: integrate the closed loop (solve_ivp, DOP853) from u(0) for one
    period at its reference: the state comes back to u(0)."""
    c = families[deg].cycles[-1]
    q_ref = c.r * ray_direction(math.radians(deg))
    sim = simulate(loops["pid"], c.state0, q_ref, c.period, t_eval=np.linspace(0, c.period, 2001),
                   rtol=1e-12, atol=1e-13)
    X = sim.states
    assert np.linalg.norm(sim.final_state - c.state0) < 1e-5 * np.max(np.linalg.norm(X - X.mean(axis=0), axis=1))
    q = X[:-1, 0:2]
    assert np.max(np.linalg.norm(q - q.mean(axis=0), axis=1)) == pytest.approx(c.position_amplitude, rel=1e-3)


def test_a_ray_without_hopf_is_refused(loops):
    with pytest.raises(NoHopfOnRayError, match="LP"):
        ray_cycles(loops["pd"], 0.0)
