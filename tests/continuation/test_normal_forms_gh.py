"""The second Lyapunov coefficient (normal_forms_gh.second_lyapunov, MatCont's nf_GH scale) against
closed forms: the Bautin normal form and the same form seen through a nonlinear change of
coordinates with a stable third direction.

In ``z = x + i y``, ``z' = (beta + i omega) z + c1 z|z|^2 + c2 z|z|^4``; with ``<q, q> = 1`` the
normal-form coordinate is ``w = z / sqrt2`` (normal_forms_gh docstring), so ``l1 = 2 Re c1`` and
``l2 = 4 Re c2``: at a GH point (``Re c1 = 0``) ``l2`` is the only number that decides.
"""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_hopf_curve
from cdpr_stability.continuation.normal_forms import first_lyapunov
from cdpr_stability.continuation.normal_forms_gh import hopf_jet, second_lyapunov


def bautin_field(omega, c1, c2):
    """``(f, f_x)`` of the Cartesian Bautin form, p = (beta,): ``f = (g x - k y, k x + g y)`` with
    ``g = beta + Re c1 r^2 + Re c2 r^4``, ``k = omega + Im c1 r^2 + Im c2 r^4`` (complex-step safe)."""
    def f(u, p):
        x, y = u[0], u[1]
        r2 = x * x + y * y
        g = p[0] + c1.real * r2 + c2.real * r2 * r2
        k = omega + c1.imag * r2 + c2.imag * r2 * r2
        return np.array([g * x - k * y, k * x + g * y])

    def jac(u, p):
        x, y = u[0], u[1]
        r2 = x * x + y * y
        g = p[0] + c1.real * r2 + c2.real * r2 * r2
        k = omega + c1.imag * r2 + c2.imag * r2 * r2
        gp = c1.real + 2 * c2.real * r2          # dg / d(r^2)
        kp = c1.imag + 2 * c2.imag * r2
        return np.array([[g + 2 * x * x * gp - 2 * x * y * kp, -k + 2 * x * y * gp - 2 * y * y * kp],
                         [k + 2 * x * x * kp + 2 * x * y * gp, g + 2 * x * y * kp + 2 * y * y * gp]])
    return f, jac


@pytest.mark.parametrize("omega, kappa, c2", [(1.0, 0.3, -0.8 + 0.5j), (1.7, -0.6, 0.45 - 0.2j), (0.3, 0.0, -2.0)])
def test_l2_on_the_bautin_normal_form(omega, kappa, c2):
    f, jac = bautin_field(omega, 1j * kappa, c2)
    pb = ContinuationProblem(f, [0.0, 0.0], [0.0], ["beta"], jac_x=jac)
    out = second_lyapunov(pb, np.zeros(2), np.zeros(1))
    assert out["omega"] == pytest.approx(omega, rel=1e-12)
    assert abs(out["l1"]) < 1e-9                              # a GH point: Re c1 = 0
    assert out["g21"].imag == pytest.approx(4 * kappa, abs=1e-8)     # G21 = 2 c1' = 4 c1
    assert out["l2"] == pytest.approx(4 * c2.real, rel=1e-8)
    assert out["g32"].imag == pytest.approx(12 * 4 * c2.imag, rel=1e-7)


def test_l2_with_finite_difference_derivatives_is_good_to_a_few_digits():
    f, _ = bautin_field(1.3, 0.25j, -0.7 + 0.1j)
    pb = ContinuationProblem(f, [0.0, 0.0], [0.0], ["beta"], diff="fd")
    assert not pb.complex_safe and pb._jac_x is None
    assert second_lyapunov(pb, np.zeros(2), np.zeros(1))["l2"] == pytest.approx(-2.8, rel=1e-5)


def test_the_jet_l1_is_first_lyapunov_away_from_gh():
    f, jac = bautin_field(2.0, 0.25 + 0.4j, 0.3)
    pb = ContinuationProblem(f, [0.0, 0.0], [0.0], ["beta"], jac_x=jac)
    out = second_lyapunov(pb, np.zeros(2), np.zeros(1))
    assert out["l1"] == pytest.approx(0.5, rel=1e-9)
    assert out["l1"] == pytest.approx(first_lyapunov(pb, np.zeros(2), np.zeros(1))["l1"], rel=1e-9)


def _shear(k, a, b, c, d):
    """``x_k += g(x_i, x_j)`` with ``g = a x_i^2 + b x_i x_j + c x_j^3 + d x_i^2 x_j^2`` (``i, j`` the
    other two coordinates): a map with identity linear part and the explicit inverse ``x_k -= g``.
    Returns ``(forward(z, w) -> (S z, DS(z) w), inverse(x) -> S^-1 x)``."""
    i, j = [m for m in range(3) if m != k]

    def g_and_grad(z):
        xi, xj = z[i], z[j]
        g = a * xi * xi + b * xi * xj + c * xj ** 3 + d * xi * xi * xj * xj
        return g, 2 * a * xi + b * xj + 2 * d * xi * xj * xj, b * xi + 3 * c * xj * xj + 2 * d * xi * xi * xj

    def forward(z, w):
        g, gi, gj = g_and_grad(z)
        z, w = z.copy(), w.copy()
        w[k] = w[k] + gi * w[i] + gj * w[j]
        z[k] = z[k] + g
        return z, w

    def inverse(x):
        x = x.copy()
        x[k] = x[k] - g_and_grad(x)[0]
        return x
    return forward, inverse


def transformed_bautin(omega, kappa, c2, mu=0.7):
    """The Bautin form times ``v' = -mu v`` in ``y = (y1, y2, v)``, seen in ``x = phi(y)``, ``phi`` =
    three shears (:func:`_shear`, one per coordinate, quadratic to quartic) alternating with two
    fixed rotations: ``x' = D phi(y) F(y)``, ``y = phi^-1(x)`` (each shear inverted explicitly).  The
    linear part at 0 is ``R diag(J, -mu) R^T`` (R orthogonal), so ``|q| = 1`` stays, and the Lyapunov
    coefficients are those of the Bautin form: invariants of a conjugacy with identity linear part
    (l2 where l1 = 0)."""
    fb, _ = bautin_field(omega, 1j * kappa, c2)
    R1, _ = np.linalg.qr(np.array([[1.0, 0.4, -0.3], [0.2, 1.0, 0.5], [-0.6, 0.1, 1.0]]))
    R2, _ = np.linalg.qr(np.array([[0.3, -1.0, 0.2], [1.0, 0.5, -0.4], [0.1, 0.7, 1.0]]))
    s1, s1i = _shear(2, 0.8, -0.6, 1.1, 0.5)
    s2, s2i = _shear(0, -0.9, 0.7, 0.4, -0.8)
    s3, s3i = _shear(1, 0.5, 1.2, -0.7, 0.9)

    def f(x, p):
        y = s1i(s2i(R1.T @ s3i(R2.T @ x)))
        w = np.concatenate([fb(y[:2], p), [-mu * y[2]]])
        z, w = s1(y, w)
        z, w = s2(z, w)
        z, w = s3(R1 @ z, R1 @ w)
        return R2 @ w
    return f


@pytest.mark.parametrize("kappa, c2", [(0.3, -0.8 + 0.5j), (-0.5, 0.6)])
def test_l2_is_invariant_under_a_nonlinear_change_of_coordinates(kappa, c2):
    f = transformed_bautin(1.2, kappa, c2)
    pb = ContinuationProblem(f, [0.0, 0.0, 0.0], [0.0], ["beta"])
    assert pb.complex_safe                                   # exact Jacobians by complex step
    assert np.allclose(f(np.zeros(3), np.zeros(1)), 0.0)
    out = second_lyapunov(pb, np.zeros(3), np.zeros(1))
    assert abs(out["l1"]) < 1e-8
    assert out["l2"] == pytest.approx(4 * c2.real, rel=1e-6)
    # the transformation is not trivial: the quadratic terms (h20, h11) are non-zero there
    T = hopf_jet(pb, np.zeros(3), np.zeros(1), out["q"])
    assert np.max(np.abs(T[1][1])) > 0.1


def test_l2_does_not_depend_on_the_phase_of_q():
    # second_lyapunov's own q against a rotated one: the jet at e^{i phi} q gives the same G32 when
    # p follows (checked through the jet's homogeneity: T_j[a] picks up e^{i (2a - j) phi})
    f, jac = bautin_field(1.1, 0.2j, -0.4)
    pb = ContinuationProblem(f, [0.0, 0.0], [0.0], ["beta"], jac_x=jac)
    q = second_lyapunov(pb, np.zeros(2), np.zeros(1))["q"]
    ph = 0.7
    T0 = hopf_jet(pb, np.zeros(2), np.zeros(1), q)
    T1 = hopf_jet(pb, np.zeros(2), np.zeros(1), np.exp(1j * ph) * q)
    for j in range(1, 5):
        for a in range(j + 1):
            assert np.allclose(T1[j][a], T0[j][a] * np.exp(1j * (2 * a - j) * ph), atol=1e-7)


def test_the_gh_points_of_a_hopf_curve_carry_l2():
    # c1 = b2 + 0.4 i, c2 = -0.6 + 0.2 i: the Hopf curve is beta = 0, GH at b2 = 0 with l2 = 4 Re c2
    omega, c2 = 1.4, -0.6 + 0.2j

    def f(u, p):
        return bautin_field(omega, p[1] + 0.4j, c2)[0](u, p)
    pb = ContinuationProblem(f, [0.0, 0.0], [0.0, -0.5], ["beta", "b2"])
    st = ContinuationSettings(max_points=80, bounds={"b2": (-1.0, 1.0)}, fun_tol=1e-10, var_tol=1e-10)
    hc = continue_hopf_curve(pb, (np.zeros(2), np.array([0.0, -0.5])), ("beta", "b2"), st)
    gh = hc.special("GH")
    assert len(gh) == 1 and gh[0].p[1] == pytest.approx(0.0, abs=1e-8)
    assert gh[0].data["l2"] == pytest.approx(4 * c2.real, rel=1e-7)


def test_l2_is_computed_only_when_normal_forms_are_asked_for():
    omega, c2 = 1.4, -0.6 + 0.2j

    def f(u, p):
        return bautin_field(omega, p[1] + 0.4j, c2)[0](u, p)
    pb = ContinuationProblem(f, [0.0, 0.0], [0.0, -0.5], ["beta", "b2"])
    st = ContinuationSettings(max_points=80, bounds={"b2": (-1.0, 1.0)}, fun_tol=1e-10, var_tol=1e-10,
                              compute_normal_forms=False)
    gh = continue_hopf_curve(pb, (np.zeros(2), np.array([0.0, -0.5])), ("beta", "b2"), st).special("GH")
    assert len(gh) == 1 and np.isnan(gh[0].data["l2"])
