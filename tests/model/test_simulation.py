"""Time simulations: the Fig. 3 scenarios, RK4 vs solve_ivp, integrator status and events."""

import numpy as np
import pytest

from cdpr_stability.model import (CDPRParams, ClosedLoop, ControllerKind, EventKind, FixedStepIntegrator,
                                  IntegratorStatus, TerminationReason, fig3_scenarios, run_scenario, simulate)

P = CDPRParams()


@pytest.fixture(scope="module")
def fig3():
    return {(s.kind, s.x_step): (s, run_scenario(s)) for s in fig3_scenarios()}


def test_fig3_scenario_specs():
    specs = fig3_scenarios()
    assert len(specs) == 6
    assert {(s.kind, s.omega0) for s in specs} == {(ControllerKind.PID, 0.5), (ControllerKind.PD, 0.8)}
    assert sorted({s.x_step for s in specs}) == [0.01, 0.1, 0.3]
    assert all(s.y_step == 0.0 for s in specs)


def test_fig3_small_step_pid_reaches_reference(fig3):
    s, r = fig3[(ControllerKind.PID, 0.01)]
    assert r.termination is TerminationReason.COMPLETED
    np.testing.assert_allclose(r.final_state[:2], s.q_ref, atol=1e-6)
    np.testing.assert_allclose(r.final_state[2:4], 0.0, atol=1e-6)
    assert np.all(r.tensions > 0)


def test_fig3_small_step_pd_has_static_error(fig3):
    s, r = fig3[(ControllerKind.PD, 0.01)]
    assert r.termination is TerminationReason.COMPLETED
    err = np.hypot(*(r.final_state[:2] - s.q_ref))
    assert 1e-6 < err < 0.1 * s.x_step  # near the reference, but not on it
    eq = ClosedLoop(P, "pd", s.omega0).solve_equilibrium(s.q_ref)
    np.testing.assert_allclose(r.final_state, eq, atol=1e-6)


def test_fig3_medium_step(fig3):
    s, r = fig3[(ControllerKind.PD, 0.1)]
    assert r.termination is TerminationReason.COMPLETED
    eq = ClosedLoop(P, "pd", s.omega0).solve_equilibrium(s.q_ref)
    np.testing.assert_allclose(r.final_state, eq, atol=1e-5)
    assert eq[1] > 0.01  # visible static error off the ray
    s, r = fig3[(ControllerKind.PID, 0.1)]
    assert r.termination is TerminationReason.COMPLETED  # stays in the workspace...
    small = fig3[(ControllerKind.PID, 0.01)][1]
    # ...but oscillates much more (relative overshoot/undershoot of x after the first second).
    dev = lambda res, xs: np.max(np.abs(res.states[res.t > 20, 0] - xs)) / xs  # noqa: E731
    assert dev(r, 0.1) > 10 * dev(small, 0.01)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_fig3_large_step_is_attracted_by_a_winder(fig3, kind):
    s, r = fig3[(kind, 0.3)]
    assert r.termination in (TerminationReason.WINDER_REACHED, TerminationReason.LEFT_WORKSPACE)
    assert r.t[-1] < s.t_end
    assert any(e.kind in (EventKind.WINDER_REACHED, EventKind.LEFT_WORKSPACE) for e in r.events)
    assert np.all(np.isfinite(r.states))


def test_slack_event_is_reported():
    cl = ClosedLoop(P, "pd", 0.8)
    # At 4 m/s the damping term commands a slightly negative torque on cable 0, which recovers as the
    # platform slows down: a non-terminal "taut again" crossing, before the platform leaves the triangle.
    x0 = np.array([0.0, 0.0, 4.0, 0.0])
    assert cl.winding_torques(x0, (0.0, 0.0))[0] < 0
    r = simulate(cl, x0, (0.0, 0.0), 5.0)
    taut = r.events_of(EventKind.CABLE_TAUT)
    assert [e.index for e in taut] == [0]
    assert taut[0].time < r.t[-1]
    slack = r.events_of(EventKind.CABLE_SLACK) + taut
    for e in slack:
        assert abs(cl.winding_torques(e.state, (0.0, 0.0))[e.index]) < 1e-9


@pytest.mark.parametrize("kind,omega0", [("pd", 0.8), ("pid", 0.5)])
def test_rk4_agrees_with_solve_ivp(kind, omega0):
    cl = ClosedLoop(P, kind, omega0)
    qr = (0.05, -0.02)
    x0 = np.zeros(cl.n_states)
    integ = FixedStepIntegrator(cl, x0, qr)
    for _ in range(500):
        assert integ.step(0.01) is IntegratorStatus.OK
    assert integ.time == pytest.approx(5.0)
    ref = simulate(cl, x0, qr, 5.0, t_eval=np.array([5.0]))
    np.testing.assert_allclose(integ.state, ref.final_state, atol=1e-8)


def test_integrator_reference_reset_and_readonly_state():
    cl = ClosedLoop(P, "pid", 0.5)
    integ = FixedStepIntegrator(cl)
    integ.step(0.01)
    np.testing.assert_allclose(integ.state, 0.0, atol=1e-15)  # at rest at the centre with q_r = 0
    integ.set_reference((0.02, 0.0))
    integ.advance(40.0, 0.02)
    np.testing.assert_allclose(integ.state[:2], (0.02, 0.0), atol=1e-5)
    with pytest.raises(ValueError):
        integ.state[0] = 1.0
    integ.reset()
    assert integ.time == 0.0 and np.all(integ.state == 0.0)


def test_integrator_stops_at_winder_and_freezes():
    cl = ClosedLoop(P, "pd", 0.8)
    integ = FixedStepIntegrator(cl, None, (0.3, 0.0))
    status = integ.advance(30.0, 0.01)
    assert status in (IntegratorStatus.WINDER_REACHED, IntegratorStatus.LEFT_WORKSPACE)
    frozen, t = integ.state.copy(), integ.time
    assert integ.step(0.01) is status
    np.testing.assert_array_equal(integ.state, frozen)
    assert integ.time == t and np.all(np.isfinite(frozen))


def test_integrator_non_finite_keeps_last_good_state():
    cl = ClosedLoop(P, "pd", 0.8)
    integ = FixedStepIntegrator(cl, np.array([0.05, 0.0, 0.0, 0.0]), (0.0, 0.0))
    before = integ.state.copy()
    assert integ.step(1e300) is IntegratorStatus.NON_FINITE
    np.testing.assert_array_equal(integ.state, before)
    assert integ.step(0.01) is IntegratorStatus.NON_FINITE


def test_integrator_unilateral_option():
    cl = ClosedLoop(P, "pd", 0.8)
    x0 = np.array([0.0, 0.0, 6.0, 0.0])
    bi = FixedStepIntegrator(cl, x0)
    uni = FixedStepIntegrator(cl, x0, unilateral_cables=True)
    assert np.any(bi.tensions() < 0)
    assert np.all(uni.tensions() >= 0) and np.any(uni.tensions() == 0)
    bi.step(1e-3)
    uni.step(1e-3)
    assert not np.allclose(bi.state, uni.state)
    # One tiny step follows the clipped-torque acceleration.
    np.testing.assert_allclose((uni.state[2:4] - x0[2:4]) / 1e-3, cl.rhs(x0, (0, 0), unilateral=True)[2:4],
                               rtol=0.05)
