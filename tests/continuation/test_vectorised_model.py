"""The vectorised model protocol (ContinuationProblem's f_many / f_and_jacobians_many): one call for all
collocation points of a limit cycle, checked at construction, with the scalar loop as the fallback."""

import math

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, ProblemDefinitionError,
                                         continue_equilibrium, continue_limit_cycles)
from models import brusselator, brusselator_fjac_many, brusselator_jac_p, brusselator_jac_x, hopf_nf, rows


class Counted:
    """A scalar f that counts its calls (the vectorised path must not need it)."""

    def __init__(self, f):
        self.f, self.calls = f, 0

    def __call__(self, u, p):
        self.calls += 1
        return self.f(u, p)


def _bru(**kw):
    f = Counted(brusselator)
    return ContinuationProblem(f, [1.0, 1.5], [1.0, 1.5], ["a", "b"], free="b", jac_x=brusselator_jac_x,
                               jac_p=brusselator_jac_p, **kw), f


def test_vectorised_calls_give_the_rows_of_the_scalar_forms_in_one_call():
    pb, f = _bru(f_many=rows(brusselator), f_and_jacobians_many=brusselator_fjac_many)
    X = np.random.default_rng(3).normal(size=(9, 2)) + 1.0
    p = np.array([1.0, 2.7])
    f.calls = 0
    F = pb.f_many(X, p)
    Fj, A, P = pb.f_and_jacobians_many(X, p, [1])
    assert f.calls == 0                     # no scalar f call: one vectorised call each
    assert F.shape == (9, 2) and A.shape == (9, 2, 2) and P.shape == (9, 2, 1)
    for k, (x, y) in enumerate(X):          # the Brusselator written out by hand, a = 1, b = 2.7
        fk = [1.0 - 3.7 * x + x * x * y, 2.7 * x - x * x * y]
        np.testing.assert_allclose(F[k], fk, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(Fj[k], fk, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(A[k], [[-3.7 + 2 * x * y, x * x], [2.7 - 2 * x * y, -x * x]], rtol=1e-13)
        np.testing.assert_allclose(P[k, :, 0], [-x, x], rtol=1e-13)


def test_without_vectorised_forms_the_scalar_loop_gives_the_same_rows():
    pb, f = _bru()
    X = np.random.default_rng(5).normal(size=(6, 2)) + 1.0
    p = np.array([1.0, 2.7])
    f.calls = 0
    F = pb.f_many(X, p)
    assert f.calls == 6
    np.testing.assert_array_equal(F, np.array([brusselator(x, p) for x in X]))
    _, A, P = pb.f_and_jacobians_many(X, p, [0, 1])
    np.testing.assert_array_equal(A[4], brusselator_jac_x(X[4], p))
    np.testing.assert_array_equal(P[4], brusselator_jac_p(X[4], p))


def _off_by(fn, where, delta):
    def wrong(X, p):
        out = fn(X, p)
        out[where] += delta
        return out
    return wrong


def _jac_off(X, p):
    F, A, P = brusselator_fjac_many(X, p)
    A[:, 1, 0] += 0.3                       # one entry of f_x off by 0.3 on every row
    return F, A, P


@pytest.mark.parametrize("kw, words", [
    (dict(f_many=lambda X, p: rows(brusselator)(X, p)[::-1]), "f_many: F[0]"),           # rows swapped
    (dict(f_many=_off_by(rows(brusselator), (2, 1), 1e-5)), "f_many: F[2][1]"),
    (dict(f_and_jacobians_many=_jac_off), "][1, 0] = "),        # (every row is off: the one named varies)
    (dict(f_many=lambda X, p: rows(brusselator)(X, p).T), "returned shape (2, 3)"),
])
def test_a_wrong_vectorised_form_is_refused_at_construction_naming_the_entry(kw, words):
    with pytest.raises(ProblemDefinitionError) as err:
        _bru(**kw)
    msg = str(err.value)
    assert words in msg and "\n" not in msg
    if "f_x" in words or "][1, 0]" in words:
        assert msg.startswith("f_and_jacobians_many: A[")


def test_limit_cycles_with_the_vectorised_model_call_no_scalar_f_and_agree_with_the_scalar_run():
    """Brusselator (a = 1) cycles from the Hopf point b = 2 to b = 2.6: with f_many /
    f_and_jacobians_many the collocation never calls the scalar f, and every point equals the scalar
    run's (the same equations; Newton to 1e-10)."""
    h = continue_equilibrium(_bru()[0], settings=ContinuationSettings(bounds={"b": (0.5, 3.0)})).special("H")[0]
    st = ContinuationSettings(max_points=60, max_step=0.3, fun_tol=1e-10, var_tol=1e-10, bounds={"b": (1.5, 2.6)})
    scalar, _ = _bru()
    lc_s = continue_limit_cycles(scalar, h, settings=st, ntst=20)
    vec, f = _bru(f_many=rows(brusselator), f_and_jacobians_many=brusselator_fjac_many)
    f.calls = 0
    lc_v = continue_limit_cycles(vec, h, settings=st, ntst=20)
    assert f.calls < 10                     # (the user functions' scalar checks), not ~160 per residual
    assert len(lc_v) == len(lc_s) and lc_v.param("b")[-1] == pytest.approx(2.6, abs=1e-12)
    period = lambda lc: np.array([pt.data["period"] for pt in lc])
    assert period(lc_v) == pytest.approx(period(lc_s), abs=1e-8)
    assert lc_v.param("b") == pytest.approx(lc_s.param("b"), abs=1e-8)
    for pv, ps in zip(lc_v.points, lc_s.points):
        assert np.sort_complex(pv.eigenvalues) == pytest.approx(np.sort_complex(ps.eigenvalues), abs=1e-7)


def test_hopf_normal_form_cycles_with_the_vectorised_model_are_exact():
    """r' = mu r - r^3, theta' = 1 through rows(f): cycles r = sqrt(mu), T = 2 pi, nontrivial multiplier
    exp(-2 mu T), as test_limit_cycles' scalar case."""
    f = hopf_nf(-1.0)
    pb = ContinuationProblem(f, [0.0, 0.0], [-0.5], ["mu"], free="mu", f_many=rows(f))
    h = continue_equilibrium(pb, settings=ContinuationSettings(bounds={"mu": (-1, 1)})).special("H")[0]
    lc = continue_limit_cycles(pb, h, settings=ContinuationSettings(max_points=30, bounds={"mu": (-0.5, 0.5)}))
    mu = lc.param("mu")
    assert np.all(mu > 0) and mu[-1] > 0.05
    assert np.array([pt.data["amplitude"] for pt in lc]) == pytest.approx(np.sqrt(mu), abs=1e-8)
    assert np.array([pt.data["period"] for pt in lc]) == pytest.approx(2 * math.pi, abs=1e-9)
    for pt in lc.points[1:]:
        nontrivial = max(pt.eigenvalues, key=lambda m: abs(abs(m) - 1.0))
        assert abs(nontrivial) == pytest.approx(math.exp(-2 * pt.p[0] * pt.data["period"]), rel=1e-8)


def test_the_cdpr_ray_problem_vectorised_forms_equal_its_scalar_ones():
    """domain's RayProblem (PID, Table I, φ = 30°): f_many / f_and_jacobians_many at random states,
    columns r, φ (chain rule on the array path) and ω0 (the scalar design column), row by row equal to
    f / f_and_jacobians, and the problem built with them passes the construction check."""
    from cdpr_stability.domain.problems import RayProblem
    from cdpr_stability.model import CDPRParams, ClosedLoop

    cl = ClosedLoop(CDPRParams(), "pid", 0.5)
    rp = RayProblem(cl, math.radians(30.0))
    X = 0.05 * np.random.default_rng(11).standard_normal((7, cl.n_states))
    p = np.array([0.1, math.radians(30.0), cl.omega0, *cl.params.physical_tuple()])
    F = rp.f_many(X, p)
    Fj, A, P = rp.f_and_jacobians_many(X, p, [0, 1, 2])
    for k in range(7):
        f, a, pk = rp.f_and_jacobians(X[k], p, [0, 1, 2])
        np.testing.assert_allclose(F[k], rp.f(X[k], p), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(Fj[k], f, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(A[k], a, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(P[k], pk, rtol=1e-10, atol=1e-12)
    pb = rp.problem(vectorised=True)
    assert pb.f_many(X, pb.p0).shape == X.shape
