"""Normal-form coefficients at cusp (CP) and Bogdanov-Takens (BT) points against analytic values.

Expected numbers are derived by hand (comments give the one-line derivation):

* cusp ``x' = b1 + b2 x + s x^3``: ``q = p = 1``, ``B = 0``, ``C(q,q,q) = 6 s``, so ``c = s``;
* BT ``x' = y, y' = b1 + b2 x + a x^2 + b x y``: ``q0 = p0 = e1``, ``q1 = p1 = e2``,
  ``B(q0,q0) = (0, 2a)``, ``B(q0,q1) = (0, b)``, so the coefficients are ``(a, b)``;
* linear coordinates ``x = S xi``: ``q -> S q / |S q|`` (oriented), hence ``c -> c / |S q|^2`` and
  ``(a, b) -> lambda (a, b)``, ``lambda = sigma / |S q0|`` with ``sigma`` the sign that orients
  ``S q0`` (module docstring of ``normal_forms_codim2``);
* centre-manifold contributions: derived in the tests that use them.
"""

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, continue_equilibrium,
                                         continue_fold_curve, continue_hopf_curve)
from cdpr_stability.continuation.normal_forms_codim2 import bogdanov_takens_coefficients, cusp_coefficient

from models import bt_nf, cusp

ROT = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
S_POS = np.array([[2.0, 0.5], [-0.3, 0.8]])          # det > 0
S_NEG = np.array([[0.4, 1.5], [1.2, -0.6]])          # det < 0 (orientation-reversing)


def _rot3(t1, t2):
    c1, s1, c2, s2 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2)
    return np.array([[c1, -s1, 0], [s1, c1, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c2, -s2], [0, s2, c2]])


S3_POS = np.array([[1.5, 0.2, -0.4], [0.3, 0.9, 0.5], [-0.6, 0.1, 1.1]])
S3_NEG = S3_POS @ np.diag([1.0, -1.0, 1.0])


def _transformed(g, S):
    """``x' = S g(S^-1 x)``: the system ``xi' = g(xi)`` in the coordinates ``x = S xi``."""
    Si = np.linalg.inv(S)
    return lambda u, p: S @ g(Si @ u, p)


def _sigma_scale(S, q):
    """``lambda = sigma / |S q|``: ``S q`` normalised and oriented (largest-magnitude entry > 0)."""
    v = S @ q
    return np.sign(v[np.argmax(np.abs(v))]) / np.linalg.norm(v)


# ----------------------------------------------------------------------------------------- systems
def cusp_s(s):                          # x' = b1 + b2 x + s x^3
    return lambda u, p: np.array([p[0] + p[1] * u[0] + s * u[0] ** 3])


def cusp_2d(s):                         # the cusp and a decoupled stable direction y' = -y
    return lambda u, p: np.array([p[0] + p[1] * u[0] + s * u[0] ** 3, -u[1]])


def cusp_cm(s, g, m):
    """x' = b1 + b2 x + s x^3 + g x z, z' = -z + m x^2: on the centre manifold z = m x^2 + O(x^4)
    (x' = O(x^3) at b = 0, so z' = 0 to that order), hence x' = (s + g m) x^3: c = s + g m."""
    return lambda u, p: np.array([p[0] + p[1] * u[0] + s * u[0] ** 3 + g * u[0] * u[1], -u[1] + m * u[0] ** 2])


def bt_ab(a, b):                        # x' = y, y' = b1 + b2 x + a x^2 + b x y
    return lambda u, p: np.array([u[1], p[0] + p[1] * u[0] + a * u[0] ** 2 + b * u[0] * u[1]])


def bt_cm(a, b, k, m=0.0):
    """x' = y, y' = b1 + b2 x + a x^2 + b x y + x z, z' = -z + k x + m x^2.

    Centre manifold to first order: z = (1 + d/dt)^-1 (k x) = k (x - x') + O(2) = k (x - y) + O(2)
    (x'' = y' = O(2)), so y' = (a + k) x^2 + (b - k) x y + O(3): coefficients (a + k, b - k) for the
    coordinate w0 = x, i.e. for q0 = (1, 0, k).  With |q0| = 1 (w0 = sqrt(1 + k^2) x):
    (a + k, b - k) / sqrt(1 + k^2).  The z-equation's m x^2 enters only at third order (p0, p1 have
    no z component).  Same numbers from the formulas: q0 = (1, 0, k), q1 = (x1, 1, k x1 - k),
    p1 = (0, 1, 0), p0 = (1, -x1, 0); B(q0, q0)_y = 2a + 2k, B(q0, q1)_y = 2a x1 + b + 2k x1 - k."""
    return lambda u, p: np.array([u[1], p[0] + p[1] * u[0] + a * u[0] ** 2 + b * u[0] * u[1] + u[0] * u[2],
                                  -u[2] + k * u[0] + m * u[0] ** 2])


def _pb(f, n, **kw):
    return ContinuationProblem(f, np.zeros(n), np.zeros(2), ["b1", "b2"], **kw)


ORIGIN2 = np.zeros(2)


# ------------------------------------------------------------------------------- cusp, analytic
@pytest.mark.parametrize("s", [-2.0, -1.0, 0.5, 3.0])
def test_cusp_normal_form(s):
    r = cusp_coefficient(_pb(cusp_s(s), 1), np.zeros(1), ORIGIN2)
    assert r["c"] == pytest.approx(s, rel=1e-8)
    assert abs(r["a"]) < 1e-10
    assert np.allclose(r["q"], [1.0]) and np.allclose(r["p"], [1.0])


@pytest.mark.parametrize("s", [-1.5, 0.7])
@pytest.mark.parametrize("S", [ROT, ROT.T, S_POS, S_NEG], ids=["rot", "rot-", "det>0", "det<0"])
def test_cusp_linear_coordinates(s, S):
    # q_xi = e1: c = s / |S e1|^2 -- sign(c) is kept by every invertible S (orientation-reversing
    # too), the value by rotations only (|R e1| = 1)
    r = cusp_coefficient(_pb(_transformed(cusp_2d(s), S), 2), ORIGIN2, ORIGIN2)
    e1 = np.array([1.0, 0.0])
    assert r["c"] == pytest.approx(s / np.linalg.norm(S @ e1) ** 2, rel=1e-8)
    assert np.sign(r["c"]) == np.sign(s)
    if S is ROT or S is ROT.T:
        assert r["c"] == pytest.approx(s, rel=1e-8)
    assert abs(r["a"]) < 1e-9
    assert np.allclose(r["q"], _sigma_scale(S, e1) * (S @ e1), atol=1e-10)


@pytest.mark.parametrize("s, g, m", [(-2.0, 1.0, 1.0), (1.0, 1.0, -3.0), (0.5, -2.0, 0.75), (-1.0, 0.0, 2.0)])
def test_cusp_centre_manifold(s, g, m):
    r = cusp_coefficient(_pb(cusp_cm(s, g, m), 2), ORIGIN2, ORIGIN2)
    assert r["c"] == pytest.approx(s + g * m, rel=1e-8, abs=1e-10)
    assert abs(r["a"]) < 1e-10


def test_cusp_centre_manifold_example_of_the_brief():
    # x' = b1 + b2 x + s x^3 + x z, z' = -z + x^2: c = s + 1
    r = cusp_coefficient(_pb(cusp_cm(-0.25, 1.0, 1.0), 2), ORIGIN2, ORIGIN2)
    assert r["c"] == pytest.approx(0.75, rel=1e-8)


@pytest.mark.parametrize("S", [_rot3(0.4, -1.1), S3_POS, S3_NEG], ids=["rot", "det>0", "det<0"])
def test_cusp_centre_manifold_linear_coordinates(S):
    # embedded cusp (c = s + g m = -2 + 1.5 * 0.5) in x = S xi: q_xi = e1, c / |S e1|^2
    def g3(u, p):
        x, z, y = u
        return np.array([p[0] + p[1] * x - 2.0 * x ** 3 + 1.5 * x * z, -z + 0.5 * x * x, -2.0 * y + x * z])
    pb = _pb(_transformed(g3, S), 3)
    r = cusp_coefficient(pb, np.zeros(3), ORIGIN2)
    e1 = np.array([1.0, 0.0, 0.0])
    assert r["c"] == pytest.approx(-1.25 / np.linalg.norm(S @ e1) ** 2, rel=1e-8)
    # the returned vectors are the normalised null vectors
    A = pb.jac_x(np.zeros(3), ORIGIN2)
    assert np.allclose(A @ r["q"], 0, atol=1e-12) and np.allclose(A.T @ r["p"], 0, atol=1e-12)
    assert r["q"] @ r["q"] == pytest.approx(1.0) and r["p"] @ r["q"] == pytest.approx(1.0)


def test_cusp_analytic_jacobian_and_finite_differences():
    # the same c from the analytic-Jacobian path (B, C from differences of f_x) and pure FD
    s, g, m = -2.0, 1.0, 1.0
    f = cusp_cm(s, g, m)

    def jac(u, p):
        x, z = u
        return np.array([[p[1] + 3 * s * x * x + g * z, g * x], [2 * m * x, -1.0]])
    for kw, tol in (({"jac_x": jac}, 1e-8), ({"diff": "fd"}, 1e-5)):
        r = cusp_coefficient(_pb(f, 2, **kw), ORIGIN2, ORIGIN2)
        assert r["c"] == pytest.approx(s + g * m, rel=tol)


# --------------------------------------------------------------------------------- BT, analytic
AB = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0), (2.0, 0.5), (-0.5, 3.0)]


@pytest.mark.parametrize("a, b", AB)
def test_bt_normal_form(a, b):
    r = bogdanov_takens_coefficients(_pb(bt_ab(a, b), 2), ORIGIN2, ORIGIN2)
    assert r["a"] == pytest.approx(a, rel=1e-8) and r["b"] == pytest.approx(b, rel=1e-8)
    e1, e2 = np.eye(2)
    for key, ref in (("q0", e1), ("q1", e2), ("p0", e1), ("p1", e2)):
        assert np.allclose(r[key], ref, atol=1e-12), key


@pytest.mark.parametrize("a, b", AB)
@pytest.mark.parametrize("S", [ROT, ROT.T, S_POS, S_NEG], ids=["rot", "rot-", "det>0", "det<0"])
def test_bt_linear_coordinates(a, b, S):
    # (a, b) -> lambda (a, b), lambda = sigma / |S e1|; |lambda| = 1 for rotations.  Invariant for
    # every invertible S: a / b and sign(a b); a, b separately only up to the orientation sign
    r = bogdanov_takens_coefficients(_pb(_transformed(bt_ab(a, b), S), 2), ORIGIN2, ORIGIN2)
    lam = _sigma_scale(S, np.array([1.0, 0.0]))
    assert r["a"] == pytest.approx(lam * a, rel=1e-8) and r["b"] == pytest.approx(lam * b, rel=1e-8)
    assert np.sign(r["a"] * r["b"]) == np.sign(a * b)
    assert r["a"] / r["b"] == pytest.approx(a / b, rel=1e-8)
    if S is ROT or S is ROT.T:
        assert abs(r["a"]) == pytest.approx(abs(a), rel=1e-8) and abs(r["b"]) == pytest.approx(abs(b), rel=1e-8)


@pytest.mark.parametrize("a, b, k, m", [(1.0, 1.0, 0.5, 0.0), (1.0, -1.0, 0.5, 2.0), (-1.0, 2.0, -0.3, 1.0),
                                        (2.0, 0.5, 0.8, -1.0)])
def test_bt_centre_manifold(a, b, k, m):
    r = bogdanov_takens_coefficients(_pb(bt_cm(a, b, k, m), 3), np.zeros(3), ORIGIN2)
    d = np.sqrt(1.0 + k * k)
    assert r["a"] == pytest.approx((a + k) / d, rel=1e-8)
    assert r["b"] == pytest.approx((b - k) / d, rel=1e-8)


@pytest.mark.parametrize("S", [_rot3(0.4, -1.1), S3_POS, S3_NEG], ids=["rot", "det>0", "det<0"])
def test_bt_centre_manifold_linear_coordinates(S):
    a, b, k = 1.0, -1.0, 0.5
    pb = _pb(_transformed(bt_cm(a, b, k, 1.0), S), 3)
    r = bogdanov_takens_coefficients(pb, np.zeros(3), ORIGIN2)
    q0 = np.array([1.0, 0.0, k])                      # unnormalised q0 of bt_cm: coefficients (a + k, b - k)
    lam = _sigma_scale(S, q0)
    assert r["a"] == pytest.approx(lam * (a + k), rel=1e-8)
    assert r["b"] == pytest.approx(lam * (b - k), rel=1e-8)
    # the Jordan chains and their normalisation
    A = pb.jac_x(np.zeros(3), ORIGIN2)
    q0, q1, p0, p1 = r["q0"], r["q1"], r["p0"], r["p1"]
    assert np.allclose(A @ q0, 0, atol=1e-12) and np.allclose(A @ q1, q0, atol=1e-12)
    assert np.allclose(A.T @ p1, 0, atol=1e-12) and np.allclose(A.T @ p0, p1, atol=1e-12)
    assert np.allclose([p0 @ q0, p1 @ q1, p1 @ q0, p0 @ q1, q0 @ q0, q0 @ q1], [1, 1, 0, 0, 1, 0], atol=1e-12)


def test_bt_analytic_jacobian():
    a, b, k = -1.0, 2.0, -0.3

    def jac(u, p):
        x, y, z = u
        return np.array([[0.0, 1.0, 0.0], [p[1] + 2 * a * x + b * y + z, b * x, x], [k, 0.0, -1.0]])
    r = bogdanov_takens_coefficients(_pb(bt_cm(a, b, k), 3, jac_x=jac), np.zeros(3), ORIGIN2)
    d = np.sqrt(1.0 + k * k)
    assert r["a"] == pytest.approx((a + k) / d, rel=1e-8) and r["b"] == pytest.approx((b - k) / d, rel=1e-8)


# ----------------------------------------------------------------------------------- wrong points
def test_errors_away_from_the_points():
    pb = _pb(bt_ab(1.0, 1.0), 2)
    with pytest.raises(ValueError, match="no zero eigenvalue"):          # b2 = -1: eigenvalues +-1
        cusp_coefficient(pb, ORIGIN2, np.array([0.0, -1.0]))
    with pytest.raises(ValueError, match="no zero eigenvalue"):
        bogdanov_takens_coefficients(pb, ORIGIN2, np.array([0.0, -1.0]))
    with pytest.raises(ValueError, match="Bogdanov-Takens"):             # a BT point is not a cusp
        cusp_coefficient(pb, ORIGIN2, ORIGIN2)
    with pytest.raises(ValueError, match="simple"):                      # eigenvalues 0, -1: a fold, not BT
        bogdanov_takens_coefficients(_pb(cusp_2d(-1.0), 2), ORIGIN2, ORIGIN2)
    with pytest.raises(ValueError, match="n >= 2"):
        bogdanov_takens_coefficients(_pb(cusp_s(-1.0), 1), np.zeros(1), ORIGIN2)
    zero = _pb(lambda u, p: np.array([p[0] + u[0] ** 2, p[1] + u[1] ** 2]), 2)   # f_x = 0: kernel of dim 2
    for fn in (cusp_coefficient, bogdanov_takens_coefficients):
        with pytest.raises(ValueError, match="geometric multiplicity"):
            fn(zero, ORIGIN2, ORIGIN2)


def test_near_bt_tolerance():
    # b2 = -d: f_x = [[0, 1], [d, 0]], smallest singular value d: accepted when d <= tol (1 + |f_x|_2);
    # the borders e1, e2 still give the chain q0 = p0 = e1, q1 = p1 = e2, hence (a, b) = (1, 1) exactly
    pb = _pb(bt_ab(1.0, 1.0), 2)
    r = bogdanov_takens_coefficients(pb, ORIGIN2, np.array([0.0, -1e-9]))
    assert r["a"] == pytest.approx(1.0, rel=1e-8) and r["b"] == pytest.approx(1.0, rel=1e-8)
    with pytest.raises(ValueError, match="no zero eigenvalue"):
        bogdanov_takens_coefficients(pb, ORIGIN2, np.array([0.0, -1e-3]))
    r = bogdanov_takens_coefficients(pb, ORIGIN2, np.array([0.0, -1e-3]), tol=1e-2)
    assert r["a"] == pytest.approx(1.0, rel=1e-8) and r["b"] == pytest.approx(1.0, rel=1e-8)


# ------------------------------------------------------------------------------------ end to end
def _eq(pb, free, lo, hi, **kw):
    return continue_equilibrium(pb, free, ContinuationSettings(bounds={free: (lo, hi)}, **kw))


@pytest.mark.parametrize("model, x0, c_exact", [
    (cusp, [1.0], -1.0),                                       # x' = b1 + b2 x - x^3: c = s = -1
    (cusp_cm(-3.0, 1.0, 0.5), [1.0, 0.5], -2.5),               # c = s + g m = -3 + 0.5
])
def test_end_to_end_cp(model, x0, c_exact):
    # equilibrium at x = 1, z = m x^2 with b2 = 1: b1 = -(b2 + c) (the reduced equation b1 + b2 x + c x^3)
    pb = ContinuationProblem(model, x0, [-(1.0 + c_exact), 1.0], ["b1", "b2"], free="b1")
    br = _eq(pb, "b1", -1.0 - abs(c_exact), 2.0 + abs(c_exact), backward=True)
    lp = br.special("LP")[0]
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), ContinuationSettings(max_points=200, bounds={"b2": (-0.5, 1.5)}),
                             both_directions=True)
    cps = fc.special("CP")
    assert len(cps) == 1 and np.all(np.abs(cps[0].p) < 1e-8) and np.all(np.abs(cps[0].x) < 1e-8)
    r = cusp_coefficient(pb, cps[0].x, cps[0].p)
    assert r["c"] == pytest.approx(c_exact, abs=1e-6)
    assert abs(r["a"]) < 1e-6


@pytest.mark.parametrize("s", [-1.0, 1.0])
def test_end_to_end_bt_fold_and_hopf(s):
    # bt_nf(s): x' = y, y' = b1 + b2 x + x^2 + s x y: (a, b) = (1, s)
    pb = ContinuationProblem(bt_nf(s), [-0.5, 0.0], [-0.75, -1.0], ["b1", "b2"], free="b1")
    br = _eq(pb, "b1", -1, 1)
    lp, h = br.special("LP")[0], br.special("H")[0]
    st = ContinuationSettings(max_points=200, bounds={"b2": (-1.5, 1.5)})
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), st, both_directions=True)
    hc = continue_hopf_curve(pb, h, ("b1", "b2"), st.copy(bounds={"b2": (-1.5, 0.5)}), both_directions=True)
    bts = fc.special("BT") + hc.special("BT")
    assert len(bts) == 2
    for bt in bts:
        assert np.all(np.abs(bt.p) < 1e-8)
        r = bogdanov_takens_coefficients(pb, bt.x, bt.p)
        assert r["a"] == pytest.approx(1.0, abs=1e-6) and r["b"] == pytest.approx(s, abs=1e-6)


@pytest.mark.parametrize("b", [-1.0, 1.0])
def test_end_to_end_bt_embedded(b):
    # bt_cm(a=1, b, k=0.5, m=0): equilibria y = 0, z = k x, b1 + b2 x + (a + k) x^2 = 0; det f_x =
    # b2 + 2 (a + k) x (fold), and the 2x2 principal minors sum to (k - b) x there: BT only at x = 0, b = 0
    a, k = 1.0, 0.5
    x0 = -0.5
    b2 = -1.0
    pb = ContinuationProblem(bt_cm(a, b, k), [x0, 0.0, k * x0], [-(b2 * x0 + (a + k) * x0 ** 2), b2],
                             ["b1", "b2"], free="b1")
    br = _eq(pb, "b1", -1, 1)
    lp = br.special("LP")[0]
    assert lp.p[0] == pytest.approx(b2 ** 2 / (4 * (a + k)), abs=1e-8)     # fold at x = -b2 / (2 (a + k))
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), ContinuationSettings(max_points=300, bounds={"b2": (-1.5, 1.5)}),
                             both_directions=True)
    bts = fc.special("BT")
    assert len(bts) == 1 and np.all(np.abs(bts[0].p) < 1e-8) and np.all(np.abs(bts[0].x) < 1e-8)
    r = bogdanov_takens_coefficients(pb, bts[0].x, bts[0].p)
    d = np.sqrt(1.0 + k * k)
    assert r["a"] == pytest.approx((a + k) / d, abs=1e-6) and r["b"] == pytest.approx((b - k) / d, abs=1e-6)
