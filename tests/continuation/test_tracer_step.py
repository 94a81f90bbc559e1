"""One step of the curve tracer on its own (CurveTracer.start / step, the StepState), on the
equilibria of ``x' = mu - x^2``: the curve ``mu = x^2``, a fold (LP) at ``x = mu = 0`` where the
tangent's ``mu`` component (the LP test function) changes sign.  The run starts at ``x = 1/16`` toward
decreasing ``mu``, so one step of length ``1/8`` crosses the fold."""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, TerminationReason
from cdpr_stability.continuation.engine import CurveTracer, StepState
from cdpr_stability.continuation.equilibrium import EquilibriumSystem
from cdpr_stability.continuation.events import ParameterBoundEvent, BifurcationTestEvent, UserFunctionEvent

from models import fold_nf

X0 = 1.0 / 16.0          # mu0 = X0^2 = 1/256 is exact in binary: z0 lies on the curve exactly
H = 1.0 / 8.0


def _tracer(**settings) -> CurveTracer:
    # (the fold's corrections take 4 iterations to 1e-12: easy_iters = 4 lets the step grow)
    st = ContinuationSettings(init_step=H, max_step=0.5, fun_tol=1e-12, var_tol=1e-12, easy_iters=4, **settings)
    pb = ContinuationProblem(fold_nf, [X0], [X0 * X0], ["mu"], free="mu")
    system = EquilibriumSystem(pb, 0, pb.p0, st)
    t0 = -np.array([1.0, 2.0 * X0])          # the curve's tangent (1, 2x), toward decreasing mu
    return CurveTracer(system, np.array([X0, X0 * X0]), t0, st)


def test_start_state_is_the_start_point_with_its_tangent_and_tests():
    tracer = _tracer()
    state = tracer.start()
    assert isinstance(state, StepState)
    t_exact = -np.array([1.0, 2.0 * X0]) / np.hypot(1.0, 2.0 * X0)
    np.testing.assert_allclose(state.tangent, t_exact, atol=1e-14)
    assert state.step_size == H and state.arclength == 0.0 and state.n_regular == 1
    assert [type(e) for e in tracer.events] == [BifurcationTestEvent] * 3      # LP, BP, H
    lp = state.event_values[[e.kind for e in tracer.events].index("LP")]
    assert lp == pytest.approx(t_exact[1], abs=1e-14) and lp < 0
    assert state.first.label == "EP" and state.first.p[0] == X0 * X0


def test_one_step_crosses_the_fold_locates_it_and_accepts_the_new_point():
    tracer = _tracer()
    state = tracer.start()
    z0 = state.z.copy()
    outcome = tracer.step(state)
    assert outcome.termination is None and outcome.error is None
    # the sign change of the LP test between the two points, located at the fold
    assert [(pt.label, kind) for pt, kind, _, _ in outcome.points] == [("LP", "LP")]
    lp = outcome.points[0][0]
    assert abs(lp.x[0]) < 1e-9 and abs(lp.p[0]) < 1e-12
    # the accepted point: on the curve, one chord of about h from the start, past the fold
    new = outcome.accepted
    assert new is not None and new.label is None
    x, mu = state.z
    assert abs(mu - x * x) < 1e-12 and x < 0 and mu > 0
    chord = np.linalg.norm(state.z - z0)
    assert chord == pytest.approx(H, rel=0.05)
    assert state.arclength == pytest.approx(chord, rel=1e-14) and new.s == state.arclength
    assert 0.0 < lp.s < new.s
    # the state describes the new point: its tangent (now toward increasing mu), the LP test there
    np.testing.assert_allclose(state.tangent, -np.array([1.0, 2.0 * x]) / np.hypot(1.0, 2.0 * x), atol=1e-10)
    assert state.event_values[[e.kind for e in tracer.events].index("LP")] > 0
    assert state.n_regular == 2
    # an easy correction: the next step is longer by step_increase
    assert state.step_size == pytest.approx(H * tracer.settings.step_increase)


def test_a_second_step_continues_from_the_state_without_a_crossing():
    tracer = _tracer()
    state = tracer.start()
    tracer.step(state)
    z1, s1 = state.z.copy(), state.arclength
    outcome = tracer.step(state)
    assert outcome.points == () and outcome.termination is None
    x, mu = state.z
    assert abs(mu - x * x) < 1e-12 and x < z1[0]
    assert state.arclength == pytest.approx(s1 + np.linalg.norm(state.z - z1), rel=1e-14)
    assert state.n_regular == 3


def test_user_function_and_bound_events_of_the_same_step():
    # g = x vanishes at the fold too; the bounds of mu are not reached
    tracer = _tracer(user_functions={"x": lambda x, p: x[0]}, bounds={"mu": (-1.0, 1.0)})
    assert [type(e) for e in tracer.events][-3:] == [UserFunctionEvent, ParameterBoundEvent, ParameterBoundEvent]
    state = tracer.start()
    outcome = tracer.step(state)
    found = {kind: (pt, data) for pt, kind, data, _ in outcome.points}
    assert sorted(found) == ["LP", "UZ"] and outcome.accepted is not None
    uz, data = found["UZ"]
    assert data == {"function": "x"} and abs(uz.x[0]) < 1e-9
    assert [pt.s for pt, _, _, _ in outcome.points] == sorted(pt.s for pt, _, _, _ in outcome.points)


def test_a_bound_crossed_in_the_step_ends_the_run_on_the_bound():
    # mu <= 0.004: past the fold the step ends at mu ~ 0.00403, x ~ -0.0635; the bound is crossed at
    # x = -sqrt(0.004) ~ -0.06325, before the zero of g = x + 0.0634 (cut: the run ends at the bound)
    tracer = _tracer(bounds={"mu": (-1.0, 0.004)}, user_functions={"g": lambda x, p: x[0] + 0.0634})
    state = tracer.start()
    z0 = state.z.copy()
    outcome = tracer.step(state)
    assert outcome.termination == TerminationReason.BOUNDARY and outcome.accepted is None
    assert [kind for _, kind, _, _ in outcome.points] == ["LP", "EP"]
    ep, _, data, _ = outcome.points[1]
    assert data == {"bound": "mu", "value": 0.004} and ep.p[0] == pytest.approx(0.004, abs=1e-12)
    assert ep.x[0] == pytest.approx(-np.sqrt(0.004), abs=1e-9)
    # the run ended: the state still describes the last accepted point
    assert state.n_regular == 1 and np.array_equal(state.z, z0)
    # without the bound the same step has the zero of g too
    free = _tracer(user_functions={"g": lambda x, p: x[0] + 0.0634})
    assert [kind for _, kind, _, _ in free.step(free.start()).points] == ["LP", "UZ"]


def test_the_run_is_start_then_steps():
    tracer = _tracer(max_points=4)
    branch = tracer.run()
    ref = _tracer(max_points=4)
    state = ref.start()
    points = [state.first]
    while state.n_regular < 4:
        outcome = ref.step(state)
        points += [pt for pt, _, _, _ in outcome.points] + [outcome.accepted]
    assert [pt.label for pt in branch.points] == ["EP", "LP", None, None, "EP"]
    for a, b in zip(branch.points, points):
        assert np.array_equal(a.x, b.x) and np.array_equal(a.p, b.p) and a.s == b.s
    assert branch.termination == TerminationReason.MAX_POINTS
