"""Newton-chord fold / Hopf curves: the analysed Jacobian rows, the Hopf vectors from the bordered
solutions and the cheap l1 against independent references (finite differences of g, the SVD null
vectors, the analytic normal-form value); chord and exact-row runs trace the same curve."""

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, continue_fold_curve,
                                         continue_hopf_curve)
from cdpr_stability.continuation.codim2 import FoldCurveSystem, HopfCurveSystem
from cdpr_stability.continuation.normal_forms import hopf_vectors, lyapunov_from_derivatives
from cdpr_stability.continuation.predictor import tangent
from models import bautin3, bautin3_jac


def _hopf_point(pb):
    """A point of the Hopf curve of a problem (x, p, kappa) taken from a short curve run."""
    st = ContinuationSettings(max_points=12)
    hc = continue_hopf_curve(pb, (np.zeros(pb.n), pb.p0), ("b1", "b2"), st, both_directions=False)
    pt = hc.points[-2]
    return pt.x, pt.p, pt.data["kappa"]


@pytest.mark.parametrize("analytic", [True, False])
def test_hopf_analysis_rows_match_finite_differences_of_g(analytic):
    pb = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac if analytic else None)
    x, p, kappa = _hopf_point(pb)
    sys_ = HopfCurveSystem(pb, [0, 1], p, ContinuationSettings(), x, kappa)
    z = np.concatenate([x, p, [kappa]])
    _, J = sys_.residual_jacobian(z)
    t = tangent(J, np.ones(z.size))
    J2 = J.copy()
    sys_.analyse(z, J2, t)                          # writes its rows of G into J2
    ref = sys_._g_grad_fd(z)
    assert np.allclose(J2[3:], ref, rtol=0, atol=1e-6 * max(1.0, np.abs(ref).max()))
    assert np.allclose(J2[:3], J[:3])
    assert np.linalg.norm(J2 @ t) < 1e-7            # the tangent was recomputed from the rows


def test_fold_analysis_row_matches_finite_differences_of_g():
    def f(u, p):                                  # folds where 3 x^2 = b2 + x-coupling, CP at 0
        x, y = u
        return np.array([p[0] + p[1] * x - x ** 3 + 0.2 * y * x, -y + x * x])
    pb = ContinuationProblem(f, [1.0, 1.0], [0.0, 1.0], ["b1", "b2"])
    x = np.array([0.8, 0.64])                     # on the fold: 3x^2 - b2 - 0.2 y - 0.4 x^2 = 0
    b2 = 3 * 0.64 - 0.2 * 0.64 - 0.4 * 0.64
    b1 = -(b2 * 0.8 - 0.8 ** 3 + 0.2 * 0.64 * 0.8)
    p = np.array([b1, b2])
    assert np.allclose(f(x, p), 0, atol=1e-14)
    sys_ = FoldCurveSystem(pb, [0, 1], p, ContinuationSettings(), x)
    z = np.concatenate([x, p])
    F, J = sys_.residual_jacobian(z)
    assert abs(F[-1]) < 1e-12
    t = tangent(J, np.ones(z.size))
    J2 = J.copy()
    an = sys_.analyse(z, J2, t)
    ref = sys_._g_grad_fd(z)
    assert np.allclose(J2[2:], ref, rtol=0, atol=1e-7 * max(1.0, np.abs(ref).max()))
    # CP test w^T B(v, v) with unit null vectors against the Richardson-extrapolated B
    A = pb.jac_x(x, p)
    U, _, Vt = np.linalg.svd(A)
    v, w = Vt[-1] * np.sign(Vt[-1] @ sys_.c), U[:, -1] * np.sign(U[:, -1] @ sys_.b)
    assert an.tests["CP"] == pytest.approx(float(w @ pb.B(x, p, v, v)), rel=1e-7)
    assert an.tests["BT"] == pytest.approx(float(w @ v), rel=1e-10)


def test_hopf_vectors_from_the_bordered_solutions():
    pb = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac)
    x, p, kappa = _hopf_point(pb)
    sys_ = HopfCurveSystem(pb, [0, 1], p, ContinuationSettings(), x, kappa)
    A = pb.jac_x(x, p)
    M = sys_._bordered(A, kappa)
    V = np.linalg.solve(M, sys_._E)[:3]
    W = np.linalg.solve(M.T, sys_._E)[:3]
    q, pv = sys_._hopf_vectors(V, W, A @ V, W.T @ A)
    om = np.sqrt(kappa)
    assert np.linalg.norm(A @ q - 1j * om * q) < 1e-8
    assert np.linalg.norm(A.T @ pv + 1j * om * pv) < 1e-8
    assert np.vdot(q, q).real == pytest.approx(1.0) and np.vdot(pv, q) == pytest.approx(1.0)
    assert abs(q.real @ q.imag) < 1e-12             # phase: Re q orthogonal to Im q
    # the same (q, p) as the SVD construction up to the phase of q
    _, q2, p2 = hopf_vectors(A, om)
    ph = np.vdot(q2, q)
    assert abs(abs(ph) - 1) < 1e-8 and np.allclose(q, ph * q2, atol=1e-8) and np.allclose(pv, ph * p2, atol=1e-8)


@pytest.mark.parametrize("s, omega", [(-1.0, 1.0), (0.5, 2.0)])
def test_lyapunov_from_derivatives_on_the_hopf_normal_form(s, omega):
    # x' = mu x - omega y + s x r^2, y' = omega x + mu y + s y r^2 at mu = 0: l1 = 2 s on MatCont's
    # scale (<q, q> = 1, no division by omega: module docstring of normal_forms).  Exact derivatives of the Jacobian at x = 0:
    # f_x(u) = [[s (3x^2 + y^2), -omega + 2 s x y], [omega + 2 s x y, s (x^2 + 3 y^2)]] is quadratic,
    # so D_u f_x = 0 at 0 and D_uu f_x = 2 s [[3 u1^2 + u2^2, 2 u1 u2], [2 u1 u2, u1^2 + 3 u2^2]].
    A = np.array([[0.0, -omega], [omega, 0.0]])
    _, q, pv = hopf_vectors(A, omega)
    r, i = q.real, q.imag

    def d2(u):
        return 2 * s * np.array([[3 * u[0] ** 2 + u[1] ** 2, 2 * u[0] * u[1]], [2 * u[0] * u[1], u[0] ** 2 + 3 * u[1] ** 2]])
    Z = np.zeros((2, 2))
    l1 = lyapunov_from_derivatives(A, omega, q, pv, Z, Z, d2(r) + d2(i))
    assert l1 == pytest.approx(2 * s, rel=1e-12)


def test_chord_and_exact_rows_trace_the_same_hopf_curve():
    pb = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac)
    st = ContinuationSettings(max_points=60, bounds={"b2": (-0.5, 0.5)}, fun_tol=1e-10, var_tol=1e-10)
    hc = continue_hopf_curve(pb, (np.zeros(3), np.array([0.0, 0.3])), ("b1", "b2"), st, both_directions=True)
    assert np.allclose(hc.param("b1"), 0.0, atol=1e-10)       # the Hopf curve is b1 = 0 (omega = 1)
    assert np.allclose([pt.data["omega"] for pt in hc], 1.0, atol=1e-9)
    gh = hc.special("GH")
    assert len(gh) == 1 and gh[0].p[1] == pytest.approx(-3 / 64, abs=1e-9)
    # l1 = 2 b2 + 3/32 along the curve (the cheap l1 at regular points, the accurate one at GH)
    l1 = np.array([pt.data["l1"] for pt in hc])
    assert np.allclose(l1, 2 * hc.param("b2") + 3 / 32, atol=1e-6)


def test_fold_curve_chord_matches_the_analytic_cusp_curve():
    def cusp(u, p):
        return np.array([p[0] + p[1] * u[0] - u[0] ** 3])
    pb = ContinuationProblem(cusp, [1.0], [0.0, 1.0], ["b1", "b2"])
    x0 = np.array([np.sqrt(1 / 3)])
    p0 = np.array([-(x0[0] - x0[0] ** 3), 1.0])
    st = ContinuationSettings(max_points=400, max_step=0.02, bounds={"b2": (-0.5, 1.5)}, fun_tol=1e-10, var_tol=1e-10)
    fc = continue_fold_curve(pb, (x0, p0), ("b1", "b2"), st, both_directions=True)
    b1, b2 = fc.param("b1"), fc.param("b2")
    assert np.allclose(4 * b2 ** 3, 27 * b1 ** 2, atol=1e-10)
    cps = fc.special("CP")
    assert len(cps) == 1 and np.all(np.abs(cps[0].p) < 1e-9)


def test_accurate_l1_from_the_bordered_vectors_matches_the_svd_construction():
    # _l1(accurate) takes q, p from the bordered solutions and the Jacobian-derivative formula
    # (lyapunov_real); the reference is first_lyapunov without an analytic Jacobian: SVD
    # eigenvectors and the vector formula with B(u, v), C(u, v, w) of the complex-step f
    from cdpr_stability.continuation.normal_forms import first_lyapunov

    pb = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac)
    x, p, kappa = _hopf_point(pb)
    sys_ = HopfCurveSystem(pb, [0, 1], p, ContinuationSettings(), x, kappa)
    z = np.concatenate([x, p, [kappa]])
    pb_cs = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"])
    assert pb_cs._jac_x is None and pb_cs.complex_safe
    ref = first_lyapunov(pb_cs, x, p, float(np.sqrt(kappa)))["l1"]
    assert abs(ref) > 1e-3
    assert sys_._l1(z, pb.jac_x(x, p), True) == pytest.approx(ref, rel=1e-7)
    # the cheap l1 of the per-point analysis (central differences, ~1e-8)
    _, J = sys_.residual_jacobian(z)
    an = sys_.analyse(z, J.copy(), tangent(J, np.ones(z.size)))
    assert an.tests["GH"] == pytest.approx(ref, rel=1e-6)
