"""The per-point fast paths of the equilibrium continuation against independent references (numpy
linear algebra, polynomial fitting, analytic curves): tangent + bordered determinant from one LU,
the corrector's tangent, the chord-started corrector, the extrapolation predictor, the one-pass
eigenvalue tests and the (n, n+1) Jacobian assembly."""

import itertools

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_equilibrium
from cdpr_stability.continuation.corrector import moore_penrose
from cdpr_stability.continuation.equilibrium import EquilibriumSystem
from cdpr_stability.continuation.events import n_unstable, pair_sum_test, stability_and_pair_sum
from cdpr_stability.continuation.predictor import Extrapolator, tangent_det

from models import brusselator, brusselator_jac_p, brusselator_jac_x, lorenz


def _circle():
    """Residual x^2 + y^2 - 1 of the unit circle in R^2 (a curved curve with known tangent)."""
    def res(z):
        return np.array([z[0] ** 2 + z[1] ** 2 - 1.0])

    def resjac(z):
        return res(z), np.array([[2 * z[0], 2 * z[1]]])
    return res, resjac


def _on_circle(phi: float):
    """The circle point at angle phi and its counter-clockwise unit tangent."""
    return np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tangent_det_is_the_null_vector_and_bordered_determinant(seed):
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((4, 5))
    ref = rng.standard_normal(5)
    t, d = tangent_det(J, ref)
    assert np.linalg.norm(J @ t) < 1e-12 and abs(np.linalg.norm(t) - 1) < 1e-14 and t @ ref > 0
    assert d == pytest.approx(np.linalg.det(np.vstack([J, t])), rel=1e-10)


def test_moore_penrose_returns_the_tangent_and_determinant_at_its_point():
    res, resjac = _circle()
    z0, t0 = _on_circle(0.3)
    pred = z0 + 0.1 * t0
    corr = moore_penrose(resjac, res, pred, t0, 1e-12, 1e-12, 10, 3)
    assert corr.ok and abs(np.linalg.norm(corr.z) - 1) < 1e-12
    exact_t = np.array([-corr.z[1], corr.z[0]])              # the circle's tangent, counter-clockwise
    assert np.allclose(corr.v, exact_t, atol=1e-12)
    assert corr.det == pytest.approx(np.linalg.det(np.vstack([corr.J, corr.v])), rel=1e-12)


def test_chord_started_corrector_converges_to_the_same_point():
    res, resjac = _circle()
    z0, t0 = _on_circle(1.1)
    pred = z0 + 0.05 * t0
    fresh = moore_penrose(resjac, res, pred, t0, 1e-12, 1e-12, 10, 3)
    chord = moore_penrose(resjac, res, pred, t0, 1e-12, 1e-12, 10, 3, J0=resjac(z0)[1])
    assert fresh.ok and chord.ok
    assert abs(np.linalg.norm(chord.z) - 1) < 1e-12
    # both end near the point nearest the prediction (exactly that only for a straight curve)
    near = pred / np.linalg.norm(pred)
    assert np.linalg.norm(chord.z - near) < 1e-4 and np.linalg.norm(fresh.z - near) < 1e-4
    assert np.linalg.norm(chord.z - fresh.z) < 1e-6
    # the returned Jacobian is the fresh one at the returned point, not the chord one
    assert np.allclose(chord.J, resjac(chord.z)[1], atol=0)


@pytest.mark.parametrize("order", [2, 3, 5])
def test_extrapolator_reproduces_polynomials_of_its_degree(order):
    rng = np.random.default_rng(order)
    coef = rng.standard_normal((order + 1, 3))              # z(s) = sum_k coef_k s^k, 3 components
    s_nodes = np.cumsum(rng.uniform(0.05, 0.2, order + 3))   # non-uniform, more nodes than needed
    ex = Extrapolator(order, 3)
    for s in s_nodes:
        ex.push(np.polynomial.polynomial.polyval(s, coef), s)
    assert ex.ready
    s_new = s_nodes[-1] + 0.15
    expect = np.polynomial.polynomial.polyval(s_new, coef)
    assert np.allclose(ex(s_new), expect, rtol=1e-9, atol=1e-9)
    # then one node at a time (incremental denominators) and two at a time (recomputed ones)
    s_last = s_nodes[-1]
    for n_new in (1, 1, 2, 1, 3, 1):
        for _ in range(n_new):
            s_last += rng.uniform(0.05, 0.2)
            ex.push(np.polynomial.polynomial.polyval(s_last, coef), s_last)
        s_new = s_last + 0.1
        assert np.allclose(ex(s_new), np.polynomial.polynomial.polyval(s_new, coef), rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("pushed", [2, 4, 9])
def test_extrapolator_transform_maps_every_stored_point(pushed):
    """A linear change of discretisation (CurveSystem.remap) applied to the history: the extrapolation
    afterwards is the map of the one before, whether the history is filling (pending points only),
    just full or has wrapped around -- and later pushes extrapolate in the new coordinates."""
    rng = np.random.default_rng(pushed)
    order, N = 3, 4
    coef = rng.standard_normal((order + 1, N))
    Mmap = rng.standard_normal((N, N))
    ex = Extrapolator(order, N)
    s_nodes = np.cumsum(rng.uniform(0.05, 0.2, pushed))
    for s in s_nodes:
        ex.push(np.polynomial.polynomial.polyval(s, coef), s)
    s_new = s_nodes[-1] + 0.1
    before = ex(s_new) if ex.ready else None
    ex.transform(lambda v: Mmap @ v)
    mapped = lambda s: Mmap @ np.polynomial.polynomial.polyval(s, coef)
    if before is not None:
        assert np.allclose(ex(s_new), Mmap @ before, rtol=1e-10, atol=1e-10)
    s_last = s_nodes[-1]
    for _ in range(max(order + 1 - pushed, 1)):     # the history then mixes mapped old and new points
        s_last += 0.1
        ex.push(mapped(s_last), s_last)
    assert ex.ready
    assert np.allclose(ex(s_last + 0.1), mapped(s_last + 0.1), rtol=1e-8, atol=1e-8)


def _pair_sum_reference(eig):
    return np.prod([(a + b) / (1 + abs(a) + abs(b)) for a, b in itertools.combinations(eig, 2)]).real


@pytest.mark.parametrize("n", [1, 2, 3, 6, 13])
def test_eigenvalue_tests_agree_with_the_definitions(n):
    rng = np.random.default_rng(n)
    eig = np.linalg.eigvals(rng.standard_normal((n, n)))
    ref = _pair_sum_reference(eig) if n > 1 else 1.0
    n_pos = int(np.sum(eig.real > 1e-11 * (1 + np.max(np.abs(eig)))))
    assert pair_sum_test(eig) == pytest.approx(ref, rel=1e-12)
    assert n_unstable(eig) == n_pos
    assert stability_and_pair_sum(eig) == (n_pos, pytest.approx(ref, rel=1e-12))


def _bru_jacs():
    def jp_free(u, p, free):
        return brusselator_jac_p(u, p)[:, free]
    return brusselator_jac_x, brusselator_jac_p, jp_free


@pytest.mark.parametrize("variant", ["analytic", "analytic_free", "jac_x_only", "complex_step", "fd"])
def test_extended_jacobian_matches_the_blocks(variant):
    jx, jp, jp_free = _bru_jacs()
    kw = {"analytic": dict(jac_x=jx, jac_p=jp), "analytic_free": dict(jac_x=jx, jac_p=jp_free),
          "jac_x_only": dict(jac_x=jx), "complex_step": {}, "fd": dict(diff="fd")}[variant]
    pb = ContinuationProblem(brusselator, [1.0, 2.0], [1.0, 3.0], ["a", "b"], **kw)
    x, p = np.array([0.7, 1.9]), np.array([1.2, 2.5])
    for i in (0, 1):
        f, J = pb.f_and_extended_jacobian(x, p, i)
        f_ref = brusselator(x, p)
        J_ref = np.hstack([jx(x, p), jp(x, p)[:, [i]]])
        tol = 1e-7 if variant == "fd" else 1e-12
        assert np.allclose(f, f_ref, atol=1e-15) and J.shape == (2, 3)
        assert np.allclose(J, J_ref, atol=tol)


@pytest.mark.parametrize("case", ["brusselator", "lorenz"])
def test_stored_points_are_corrected_and_analysed_where_they_are(case):
    """Every regular point is on the curve to the requested tolerance, and its eigenvalues are those of
    f_x at that very point (not at a corrector iterate)."""
    if case == "brusselator":
        pb = ContinuationProblem(brusselator, [1.0, 2.0], [1.0, 2.0], ["a", "b"], free="b")
        st = ContinuationSettings(max_points=150, max_step=0.05, fun_tol=1e-10, var_tol=1e-10)
    else:
        pb = ContinuationProblem(lorenz, [np.sqrt(8 / 3 * 1.5)] * 2 + [1.5], [10.0, 2.5, 8 / 3],
                                 ["s", "r", "b"], free="r")
        st = ContinuationSettings(max_points=150, max_step=0.2, fun_tol=1e-10, var_tol=1e-10)
    br = continue_equilibrium(pb, settings=st)
    i = pb.index(br.free[0])
    sys_ = EquilibriumSystem(pb, i, br.points[0].p, st)
    for pt in br.points:
        if pt.label is not None:
            continue
        z = np.append(pt.x, pt.p[i])
        F, J = sys_.residual_jacobian(z)
        assert np.linalg.norm(F) < 1e-10
        np.testing.assert_allclose(np.sort_complex(pt.eigenvalues), np.sort_complex(np.linalg.eigvals(J[:, :-1])),
                                   rtol=1e-10, atol=1e-12)
        assert pt.n_unstable == int(np.sum(np.linalg.eigvals(J[:, :-1]).real > 1e-9))


def test_extrapolation_and_chord_start_keep_the_special_points():
    """Brusselator H at b = 1 + a^2 and Lorenz H at r = s (s + b + 3)/(s - b - 1): analytic positions,
    with the fast predictor/corrector settings of EquilibriumSystem (the defaults)."""
    assert EquilibriumSystem.predictor_order > 1 and EquilibriumSystem.chord_start
    pb = ContinuationProblem(brusselator, [2.0, 0.5], [2.0, 1.0], ["a", "b"], free="b")
    st = ContinuationSettings(max_points=300, max_step=0.05, fun_tol=1e-10, var_tol=1e-10, locate_tol=1e-12)
    h = continue_equilibrium(pb, settings=st).special("H")
    assert len(h) == 1 and h[0].p[1] == pytest.approx(5.0, abs=1e-9)
    s, b = 10.0, 8 / 3
    r_h = s * (s + b + 3) / (s - b - 1)
    x0 = np.sqrt(b * (20.0 - 1))
    pb = ContinuationProblem(lorenz, [x0, x0, 19.0], [s, 20.0, b], ["s", "r", "b"], free="r")
    st = ContinuationSettings(max_points=300, max_step=0.5, fun_tol=1e-10, var_tol=1e-10, locate_tol=1e-12,
                              bounds={"r": (15.0, 30.0)})
    h = continue_equilibrium(pb, settings=st).special("H")
    assert len(h) == 1 and h[0].p[1] == pytest.approx(r_h, abs=1e-8)


def test_chord_point_tangent_runs_along_the_chord():
    """Locating along a chord: each corrected point's tangent is oriented along the chord, whatever the
    orientation of the neighbour it was warm-started from (next to a branch point the neighbour's
    tangent can be any vector of the 2-d null space, and a flipped orientation flips det([J; t]))."""
    from cdpr_stability.continuation.engine import CurveTracer
    from models import pitchfork
    pb = ContinuationProblem(pitchfork, [0.0, 0.0], [-0.5], ["mu"], free="mu")
    st = ContinuationSettings()
    sys_ = EquilibriumSystem(pb, 0, pb.p0, st)
    zA, zB = np.array([0.0, 0.0, -0.05]), np.array([0.0, 0.0, 0.05])   # the trivial branch across the BP
    d = (zB - zA) / np.linalg.norm(zB - zA)
    tr = CurveTracer(sys_, zA, d, st)
    JA = sys_.residual_jacobian(zA)[1]
    for s, t_near in ((0.03, -d), (0.07, d)):
        z, J, t, full = tr._chord_point(zA, d, s, near=(0.0, zA, JA, t_near))
        assert t @ d > 0 and np.allclose(z, zA + s * d, atol=1e-12)
        assert np.sign(sys_.test_value("BP", z, J, t)) == np.sign(np.linalg.det(np.vstack([J, d])))
