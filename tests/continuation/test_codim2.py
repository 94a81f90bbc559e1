"""Fold and Hopf curves in two parameters: CP, BT, ZH, HH, GH and closed curves (analytic answers)."""

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, TerminationReason,
                                         continue_equilibrium, continue_fold_curve, continue_hopf_curve)

from models import brusselator, bt_nf, cusp


def _eq(pb, free, lo, hi, **kw):
    return continue_equilibrium(pb, free, ContinuationSettings(bounds={free: (lo, hi)}, **kw))


def test_cusp_fold_curve_and_cp():
    pb = ContinuationProblem(cusp, [1.0], [0.0, 1.0], ["b1", "b2"], free="b1")
    br = _eq(pb, "b1", -1, 1, backward=True)
    lp = br.special("LP")[0]
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), ContinuationSettings(max_points=200, bounds={"b2": (-0.5, 1.5)}),
                             both_directions=True)
    b1, b2 = fc.param("b1"), fc.param("b2")
    assert np.allclose(4 * b2 ** 3, 27 * b1 ** 2, atol=1e-9)
    cps = fc.special("CP")
    assert len(cps) == 1
    assert np.all(np.abs(cps[0].p) < 1e-8) and abs(cps[0].x[0]) < 1e-8
    assert cps[0].data["c"] == pytest.approx(-1.0, abs=1e-6)       # x' = b1 + b2 x - x^3: c = -1
    assert b1.min() < -0.7 and b1.max() > 0.7      # both fold branches, merged through the cusp
    assert not fc.special("BT") and not fc.special("ZH")


@pytest.mark.parametrize("s", [-1.0, 1.0])
def test_bogdanov_takens_fold_and_hopf_curves(s):
    pb = ContinuationProblem(bt_nf(s), [-0.5, 0.0], [-0.75, -1.0], ["b1", "b2"], free="b1")
    br = _eq(pb, "b1", -1, 1)
    lp, h = br.special("LP")[0], br.special("H")[0]
    assert lp.p[0] == pytest.approx(0.25, abs=1e-10) and abs(h.p[0]) < 1e-10
    st = ContinuationSettings(max_points=200, bounds={"b2": (-1.5, 1.5)})
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), st, both_directions=True)
    assert np.allclose(fc.param("b1"), fc.param("b2") ** 2 / 4, atol=1e-9)
    bts = fc.special("BT")
    assert len(bts) == 1 and np.all(np.abs(bts[0].p) < 1e-8)
    # x' = y, y' = b1 + b2 x + x^2 + s x y is the normal form itself: (a, b) = (1, s)
    assert bts[0].data["a"] == pytest.approx(1.0, abs=1e-6) and bts[0].data["b"] == pytest.approx(s, abs=1e-6)
    hc = continue_hopf_curve(pb, h, ("b1", "b2"), st.copy(bounds={"b2": (-1.5, 0.5)}), both_directions=True)
    bt_h = hc.special("BT")
    assert len(bt_h) == 1 and np.all(np.abs(bt_h[0].p) < 1e-8)
    assert bt_h[0].data["a"] == pytest.approx(1.0, abs=1e-6) and bt_h[0].data["b"] == pytest.approx(s, abs=1e-6)
    on_hopf = [pt for pt in hc if pt.data["kappa"] > 0]
    # omega = sqrt(-b2); abs tolerance for the BT point itself (kappa ~ 1e-29: b2 and kappa are 0 to rounding)
    assert all(abs(pt.p[0]) < 1e-9 and pt.data["omega"] == pytest.approx(np.sqrt(max(-pt.p[1], 0.0)), rel=1e-7, abs=1e-12)
               for pt in on_hopf)
    assert not hc.special("ZH") and not hc.special("HH")


def hopf_plus_fold(u, p):
    """Hopf oscillator (mu1, omega = 1) and a fold variable x3' = mu2 - x3^2: ZH at mu = (0, 0)."""
    x, y, w = u
    m1, m2 = p
    r2 = x * x + y * y
    return np.array([m1 * x - y - x * r2, x + m1 * y - y * r2, m2 - w * w])


def test_zero_hopf_on_hopf_and_fold_curves():
    pb = ContinuationProblem(hopf_plus_fold, [0, 0, 1.0], [-0.5, 1.0], ["m1", "m2"])
    h = _eq(pb, "m1", -1, 1).special("H")[0]
    hc = continue_hopf_curve(pb, h, ("m1", "m2"), ContinuationSettings(max_points=200, bounds={"m2": (-1, 1.5)}),
                             both_directions=True)
    zh = hc.special("ZH")
    assert len(zh) == 1 and np.all(np.abs(zh[0].p) < 1e-8) and zh[0].data["omega"] == pytest.approx(1.0)
    lp = _eq(pb, "m2", -1, 2, backward=True).special("LP")[0]
    fc = continue_fold_curve(pb, lp, ("m1", "m2"), ContinuationSettings(max_points=200, bounds={"m1": (-1, 1)}),
                             both_directions=True)
    zh = fc.special("ZH")
    assert len(zh) == 1 and np.all(np.abs(zh[0].p) < 1e-8) and zh[0].data["omega"] == pytest.approx(1.0)
    assert np.allclose(fc.param("m2"), 0, atol=1e-10)


def test_switching_at_a_zero_hopf_point():
    """ZH of hopf_plus_fold at m = 0: from the ZH located on the Hopf curve onto the fold curve
    m2 = 0 (both ways, to the bounds), and from the ZH located on the fold curve onto the Hopf curve
    m1 = 0 (it exists for m2 >= 0 only: w^2 = m2, so it ends at the ZH on the other side)."""
    pb = ContinuationProblem(hopf_plus_fold, [0, 0, 1.0], [-0.5, 1.0], ["m1", "m2"])
    h = _eq(pb, "m1", -1, 1).special("H")[0]
    zh_h = continue_hopf_curve(pb, h, ("m1", "m2"), ContinuationSettings(max_points=200, bounds={"m2": (-1, 1.5)}),
                               both_directions=True
                               ).special("ZH")[0]
    fc = continue_fold_curve(pb, zh_h, ("m1", "m2"), ContinuationSettings(max_points=200, bounds={"m1": (-1, 1)}),
                             both_directions=True)
    assert fc.param("m1").min() == pytest.approx(-1.0) and fc.param("m1").max() == pytest.approx(1.0)
    assert np.allclose(fc.param("m2"), 0, atol=1e-10)
    lp = _eq(pb, "m2", -1, 2, backward=True).special("LP")[0]
    zh_f = continue_fold_curve(pb, lp, ("m1", "m2"), ContinuationSettings(max_points=200, bounds={"m1": (-1, 1)}),
                               both_directions=True
                               ).special("ZH")[0]
    hc = continue_hopf_curve(pb, zh_f, ("m1", "m2"), ContinuationSettings(max_points=200, bounds={"m2": (-1, 1.5)}),
                             both_directions=True)
    assert hc.param("m2").max() == pytest.approx(1.5) and hc.param("m2").min() > -1e-8
    assert np.allclose(hc.param("m1"), 0, atol=1e-10)
    assert all(pt.data["omega"] == pytest.approx(1.0) for pt in hc if pt.data["kappa"] > 0)


def two_oscillators(u, p):
    """Hopf oscillators with (mu1, omega 1) and (mu2, omega 2): HH at mu = (0, 0)."""
    x1, y1, x2, y2 = u
    m1, m2 = p
    r1, r2 = x1 * x1 + y1 * y1, x2 * x2 + y2 * y2
    return np.array([m1 * x1 - y1 - x1 * r1, x1 + m1 * y1 - y1 * r1,
                     m2 * x2 - 2 * y2 - x2 * r2 + x1 * x2, 2 * x2 + m2 * y2 - y2 * r2])


def test_double_hopf():
    pb = ContinuationProblem(two_oscillators, [0, 0, 0, 0], [-0.5, -1.0], ["m1", "m2"])
    h = _eq(pb, "m1", -1, 1).special("H")[0]
    hc = continue_hopf_curve(pb, h, ("m1", "m2"), ContinuationSettings(max_points=100, bounds={"m2": (-1.5, 1)}),
                             both_directions=True)
    hh = hc.special("HH")
    assert len(hh) == 1 and np.all(np.abs(hh[0].p) < 1e-8)
    assert {round(hh[0].data["omega1"], 8), round(hh[0].data["omega2"], 8)} == {1.0, 2.0}


def bautin(u, p):
    """r' = b1 r + b2 r^3 - r^5, theta' = 1 in Cartesian form: Hopf curve b1 = 0, GH at b2 = 0."""
    x, y = u
    b1, b2 = p
    r2 = x * x + y * y
    g = b1 + b2 * r2 - r2 * r2
    return np.array([g * x - y, x + g * y])


def test_generalised_hopf():
    pb = ContinuationProblem(bautin, [0, 0], [-0.5, -1.0], ["b1", "b2"])
    h = _eq(pb, "b1", -1, 1).special("H")[0]
    assert h.data["l1"] == pytest.approx(-2.0, rel=1e-5)     # l1 = 2 b2 (normalisation <q,q> = 1)
    hc = continue_hopf_curve(pb, h, ("b1", "b2"), ContinuationSettings(max_points=100, bounds={"b2": (-1.5, 1)}),
                             both_directions=True)
    gh = hc.special("GH")
    assert len(gh) == 1 and np.all(np.abs(gh[0].p) < 1e-8)
    l1 = np.array([pt.data["l1"] for pt in hc])
    assert np.allclose(l1, 2 * hc.param("b2"), atol=1e-5)


def test_closed_fold_curve():
    # x' = x^2 + b1^2 + b2^2 - 1: folds on the unit circle in (b1, b2)
    f = lambda u, p: np.array([u[0] ** 2 + p[0] ** 2 + p[1] ** 2 - 1])  # noqa: E731
    pb = ContinuationProblem(f, [1.0], [0.0, 0.0], ["b1", "b2"])
    lp = _eq(pb, "b1", -2, 2).special("LP")[0]
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), ContinuationSettings(max_points=2000), both_directions=True)
    assert fc.closed and fc.termination == TerminationReason.CLOSED
    assert np.allclose(fc.param("b1") ** 2 + fc.param("b2") ** 2, 1, atol=1e-8)
    assert np.allclose(fc.points[0].p, fc.points[-1].p)
    ang = np.unwrap(np.arctan2(fc.param("b2"), fc.param("b1")))
    assert abs(ang[-1] - ang[0]) == pytest.approx(2 * np.pi, rel=1e-6)
    assert len(fc) < 300


def test_closed_hopf_curve():
    def f(u, p):
        x, y = u
        mu = 1 - p[0] ** 2 - 4 * p[1] ** 2          # Hopf on the ellipse b1^2 + 4 b2^2 = 1
        r2 = x * x + y * y
        return np.array([mu * x - y - x * r2, x + mu * y - y * r2])
    pb = ContinuationProblem(f, [0, 0], [0.0, 0.0], ["b1", "b2"])
    h = _eq(pb, "b1", -2, 2).special("H")[0]
    hc = continue_hopf_curve(pb, h, ("b1", "b2"), ContinuationSettings(max_points=2000), both_directions=True)
    assert hc.closed and hc.termination == TerminationReason.CLOSED
    assert np.allclose(hc.param("b1") ** 2 + 4 * hc.param("b2") ** 2, 1, atol=1e-8)
    assert not hc.special_points or all(sp.kind.value == "EP" for sp in hc.special_points)


def test_brusselator_hopf_curve():
    a = 2.0
    pb = ContinuationProblem(brusselator, [a, 1 / a], [a, 1.0], ["a", "b"])
    h = _eq(pb, "b", 0, 8).special("H")[0]
    hc = continue_hopf_curve(pb, h, ("a", "b"), ContinuationSettings(max_points=200, bounds={"a": (0.2, 3)}),
                             both_directions=True)
    assert np.allclose(hc.param("b"), 1 + hc.param("a") ** 2, atol=1e-9)
    assert np.allclose([pt.data["omega"] for pt in hc], hc.param("a"), atol=1e-8)
    assert hc.param("a").min() == pytest.approx(0.2) and hc.param("a").max() == pytest.approx(3.0)
    assert all(pt.data["l1"] < 0 for pt in hc)


def test_branch_point_of_fold_curve():
    # x' = x^2 - b1^2 + b2^2: folds on the two lines b1 = +-b2, crossing at the origin (BP of the curve)
    f = lambda u, p: np.array([u[0] ** 2 - p[0] ** 2 + p[1] ** 2])  # noqa: E731
    pb = ContinuationProblem(f, [1.0], [1.0, 0.5], ["b1", "b2"])
    lp = _eq(pb, "b1", -2, 2, backward=True).special("LP")[0]
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), ContinuationSettings(max_points=200, bounds={"b1": (-1, 1)}),
                             both_directions=True)
    bps = fc.special("BP")
    assert len(bps) == 1 and np.all(np.abs(bps[0].p) < 1e-8)
    assert np.allclose(fc.param("b1"), fc.param("b2"), atol=1e-9)    # went straight through the BP


@pytest.mark.parametrize("s", [-1.0, 1.0])
def test_hopf_curve_started_at_a_bogdanov_takens_point(s):
    """Branch switching at BT: from the BT point located on the fold curve of
    x' = y, y' = b1 + b2 x + x^2 + s x y onto the curve b1 = 0 through it -- the Hopf part
    (b2 < 0, equilibrium x = 0 with trace 0 and det -b2 = omega^2) and the neutral-saddle part (b2 > 0)."""
    pb = ContinuationProblem(bt_nf(s), [-0.5, 0.0], [-0.75, -1.0], ["b1", "b2"], free="b1")
    lp = _eq(pb, "b1", -1, 1).special("LP")[0]
    st = ContinuationSettings(max_points=200, bounds={"b2": (-1.0, 1.0)}, fun_tol=1e-10, var_tol=1e-10)
    bt = continue_fold_curve(pb, lp, ("b1", "b2"), st, both_directions=True).special("BT")[0]
    hc = continue_hopf_curve(pb, bt, ("b1", "b2"), st, both_directions=True)
    b1, b2 = hc.param("b1"), hc.param("b2")
    kappa = np.array([pt.data["kappa"] for pt in hc])
    assert b2.min() < -0.9 and b2.max() > 0.9                  # both parts, to the bounds
    assert np.allclose(b1, 0.0, atol=1e-10) and np.allclose(kappa, -b2, atol=1e-9)
    hopf = [pt for pt in hc if pt.data["kappa"] > 1e-6]
    assert hopf and all(pt.data["omega"] == pytest.approx(np.sqrt(-pt.p[1]), rel=1e-8) for pt in hopf)
    assert all(np.allclose(pt.x, 0.0, atol=1e-9) for pt in hc)


@pytest.mark.parametrize("s", [-1.0, 1.0])
def test_fold_curve_started_at_the_bogdanov_takens_point_of_a_hopf_curve(s):
    """The other switch at BT (Hopf -> fold): from the BT located on the Hopf curve b1 = 0 onto the
    fold curve b1 = b2^2 / 4 through it, both ways (both of its halves, b2 < 0 and b2 > 0)."""
    pb = ContinuationProblem(bt_nf(s), [-0.5, 0.0], [-0.75, -1.0], ["b1", "b2"], free="b1")
    h = _eq(pb, "b1", -1, 1).special("H")[0]
    st = ContinuationSettings(max_points=200, bounds={"b2": (-1.5, 1.5)}, fun_tol=1e-10, var_tol=1e-10)
    bt = continue_hopf_curve(pb, h, ("b1", "b2"), st.copy(bounds={"b2": (-1.5, 0.5)}),
                             both_directions=True).special("BT")[0]
    fc = continue_fold_curve(pb, bt, ("b1", "b2"), st, both_directions=True)
    b1, b2 = fc.param("b1"), fc.param("b2")
    assert b2.min() == pytest.approx(-1.5) and b2.max() == pytest.approx(1.5)
    assert np.allclose(b1, b2 ** 2 / 4, atol=1e-10)
    assert len(fc.special("BT")) == 1 and np.all(np.abs(fc.special("BT")[0].p) < 1e-8)
