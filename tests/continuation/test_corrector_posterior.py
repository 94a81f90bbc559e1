"""moore_penrose(posterior=True): stops at an iterate whose own Newton correction is below var_tol
(checked on the unit circle, where the curve point nearest a prediction is known analytically)."""

import math

import numpy as np
import pytest

from cdpr_stability.continuation.corrector import moore_penrose


def _circle():
    calls = {"resjac": 0, "res": 0}

    def res(z):
        calls["res"] += 1
        return np.array([z @ z - 1.0])

    def resjac(z):
        calls["resjac"] += 1
        return np.array([z @ z - 1.0]), 2.0 * z[None, :]
    return res, resjac, calls


@pytest.mark.parametrize("offset", [1e-3, 1e-6, 1e-9])
def test_posterior_convergence_meets_the_tolerances_with_fewer_evaluations(offset):
    th = 0.3
    zp = (1.0 + offset) * np.array([math.cos(th), math.sin(th)])     # the nearest curve point is (cos, sin)
    v = np.array([-math.sin(th), math.cos(th)])
    out = {}
    for post in (False, True):
        res, resjac, calls = _circle()
        c = moore_penrose(resjac, res, zp, v, 1e-10, 1e-10, 10, 3, posterior=post)
        assert c.ok
        assert abs(c.z @ c.z - 1.0) < 1e-10                            # |F| < fun_tol at the returned point
        assert np.linalg.norm(c.z - [math.cos(th), math.sin(th)]) < 1e-10
        assert abs(c.v @ c.z) < 1e-10 and c.v @ v > 0                  # unit tangent at the returned point
        out[post] = (calls["resjac"] + calls["res"], c.iterations)
    assert out[True][0] < out[False][0]                                # the evaluation(s) at the corrected point saved
    assert out[True][1] == out[False][1]                               # same iteration count for step control


@pytest.mark.parametrize("offset", [1e-11, 3e-11])
def test_posterior_returns_the_newton_corrected_iterate_and_where_its_jacobian_is(offset):
    """A prediction within var_tol: accepted after one evaluation; the returned point is the
    corrected one (distance O(offset^2) instead of ~offset), while J and the tangent are those of
    the prediction (J = 2 z_pred^T), which z_eval names."""
    th = 1.2
    zp = (1.0 + offset) * np.array([math.cos(th), math.sin(th)])
    v = np.array([-math.sin(th), math.cos(th)])
    res, resjac, calls = _circle()
    c = moore_penrose(resjac, res, zp, v, 1e-10, 1e-10, 10, 3, posterior=True)
    assert c.ok and calls["resjac"] + calls["res"] == 1 and c.iterations == 1
    assert np.array_equal(c.z_eval, zp) and np.array_equal(c.J, 2.0 * zp[None, :])
    assert abs(c.v @ zp) < 1e-15                                      # the tangent at z_eval
    assert c.first_correction == pytest.approx(offset, rel=1e-3)     # the prediction's distance to the curve
    assert abs(np.linalg.norm(c.z) - 1.0) < 1e-15
    res, resjac, calls = _circle()
    plain = moore_penrose(resjac, res, zp, v, 1e-10, 1e-10, 10, 3)    # the usual test: one more evaluation
    assert plain.ok and calls["resjac"] + calls["res"] == 2
    assert np.array_equal(plain.J, 2.0 * plain.z_eval[None, :])       # F, J at the last iterate ...
    assert abs(np.linalg.norm(plain.z) - 1.0) < 1e-15                 # ... whose Newton step is applied


def test_a_straight_equilibrium_branch_costs_one_evaluation_per_point():
    """On a line of equilibria (x = (p, -2p)) every extrapolated / tangent prediction is exact: after
    the first steps the engine skips the chord start and accepts the prediction itself (one call of
    the user's f_and_jacobians per point, no residual-only call)."""
    from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_equilibrium

    def f(x, p):
        return np.array([x[0] - p[0], x[1] + 2.0 * p[0] + 0.1 * (x[0] - p[0]) ** 2])

    def fjac(x, p):
        return (f(x, p), np.array([[1.0, 0.0], [0.2 * (x[0] - p[0]), 1.0]]),
                np.array([[-1.0], [2.0 - 0.2 * (x[0] - p[0])]]))

    pb = ContinuationProblem(f, [0.0, 0.0], [0.0], ["a"], free="a", f_and_jacobians=fjac)
    br = continue_equilibrium(pb, "a", ContinuationSettings(max_points=200, max_step=0.05, fun_tol=1e-10,
                                                             var_tol=1e-10))
    assert len(br) == 200
    assert np.allclose(br.x[:, 0], br.param("a"), atol=1e-12) and np.allclose(br.x[:, 1], -2 * br.param("a"), atol=1e-12)
    pb.n_evals = 0
    continue_equilibrium(pb, "a", ContinuationSettings(max_points=200, max_step=0.05, fun_tol=1e-10, var_tol=1e-10))
    assert pb.n_evals <= 1.05 * 200 + 10           # (+ the start correction and the first, chord-started steps)
