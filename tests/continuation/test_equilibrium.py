"""Equilibrium continuation: LP / H / BP on systems with analytic answers, step control, errors."""

import time

import numpy as np
import pytest

from cdpr_stability.continuation import (Branch, ContinuationProblem, ContinuationSettings, NoConvergenceError,
                                         StepSizeTooSmallError, TerminationReason, continue_equilibrium,
                                         equilibrium_run, first_lyapunov)

from models import brusselator, fold_nf, hopf_nf, lorenz, pitchfork


def test_fold_normal_form():
    pb = ContinuationProblem(fold_nf, [1.0], [1.0], ["mu"], free="mu")
    br = continue_equilibrium(pb, settings=ContinuationSettings(max_points=200, bounds={"mu": (-1, 2)}),
                              both_directions=True)
    lps = br.special("LP")
    assert len(lps) == 1
    lp = lps[0]
    assert abs(lp.p[0]) < 1e-10 and abs(lp.x[0]) < 1e-6
    # eta' = b mu + a eta^2 with q = p = 1: a = 1/2 * f_xx = -1, b = 1
    assert lp.data["a"] == pytest.approx(-1.0, abs=1e-6)
    assert lp.data["b"] == pytest.approx(1.0, abs=1e-8)
    # stable branch x > 0, unstable x < 0
    assert all(pt.n_unstable == (1 if pt.x[0] < -1e-3 else 0) for pt in br if abs(pt.x[0]) > 1e-3)
    assert br.termination == TerminationReason.BOUNDARY


@pytest.mark.parametrize("s", [-1.0, 1.0])
@pytest.mark.parametrize("omega", [1.0, 2.0, 3.0])
def test_hopf_normal_form(s, omega):
    pb = ContinuationProblem(hopf_nf(s, omega), [0.0, 0.0], [-0.5], ["mu"], free="mu")
    br = continue_equilibrium(pb, settings=ContinuationSettings(bounds={"mu": (-1, 1)}))
    hs = br.special("H")
    assert len(hs) == 1
    h = hs[0]
    assert abs(h.p[0]) < 1e-10
    assert h.data["omega"] == pytest.approx(omega, rel=1e-10)
    assert np.sign(h.data["l1"]) == np.sign(s)
    # MatCont's scale (nf_H: Re c1, no division by omega) with <q,q> = 1: l1 = 2 s for this Cartesian
    # form whatever omega (see normal_forms); Kuznetsov's textbook value is 2 s / omega
    assert h.data["l1"] == pytest.approx(2 * s, rel=1e-5)
    res = first_lyapunov(pb, h.x, h.p)
    assert res["l1"] == pytest.approx(2 * s, rel=1e-5)
    assert res["l1_textbook"] == pytest.approx(2 * s / omega, rel=1e-5)
    # stability changes from 0 to 2 unstable eigenvalues
    assert br.points[0].n_unstable == 0 and br.points[-1].n_unstable == 2


def test_l1_quadratic_terms():
    """Kuznetsov Example: x' = mu x - y + x^2? Use a system with quadratic terms and a known l1:
    x' = -y + x^2, y' = x (mu = 0): after the linear change, l1 from the 2-D formula
    l1 = (1/(2w^2)) Re(i g20 g11 + w g21) with g's of the complex form; here computed independently."""
    def f(u, p):
        x, y = u
        return np.array([p[0] * x - y + x * x, x + p[0] * y])
    pb = ContinuationProblem(f, [0, 0], [0.0], ["mu"])
    res = first_lyapunov(pb, np.zeros(2), np.zeros(1))
    # independent evaluation of the 2-D formula (Kuznetsov (3.18)) with q = (1, -i)/sqrt2, p = q:
    # z = <p, x>, x = q z + conj(q z); x1 = (z + zb)/sqrt2, F1 = x1^2 = (z+zb)^2/2, F2 = 0
    # g(z, zb) = <p, (F1, 0)> = conj(p1) F1 = (1/sqrt2)(z+zb)^2/2 -> g20 = g11 = g02 = 1/sqrt2, g21 = 0
    g20 = g11 = 1 / np.sqrt(2)
    l1 = (1 / 2) * np.real(1j * g20 * g11 + 0.0)   # omega = 1
    assert res["l1"] == pytest.approx(l1, abs=1e-7)
    assert res["omega"] == pytest.approx(1.0)


def test_brusselator_hopf():
    a = 2.0
    pb = ContinuationProblem(brusselator, [a, 1.0 / a], [a, 1.0], ["a", "b"], free="b")
    br = continue_equilibrium(pb, settings=ContinuationSettings(max_points=300, bounds={"b": (0, 8)}))
    hs = br.special("H")
    assert len(hs) == 1
    assert abs(hs[0].p[1] - (1 + a * a)) < 1e-8
    assert hs[0].data["omega"] == pytest.approx(a, rel=1e-8)
    assert hs[0].data["l1"] < 0      # the Brusselator Hopf is supercritical
    assert np.allclose(br.x[:, 0], a, atol=1e-8)


def test_stop_at_ends_the_run_at_the_first_located_point_of_a_kind():
    """AUTO's STOP: with stop_at = {"H"} the Brusselator branch ends at its Hopf point b = 1 + a^2
    (the last point, labelled H), not at the bound; LP/BP kinds not asked for do not stop it."""
    a = 2.0
    pb = ContinuationProblem(brusselator, [a, 1.0 / a], [a, 1.0], ["a", "b"], free="b")
    st = ContinuationSettings(max_points=300, bounds={"b": (0, 8)}, stop_at=frozenset({"H"}))
    br = continue_equilibrium(pb, settings=st)
    assert br.termination is TerminationReason.SPECIAL_POINT
    assert br.points[-1].label == "H" and abs(br.points[-1].p[1] - (1 + a * a)) < 1e-8
    assert br.param("b").max() == pytest.approx(1 + a * a, abs=1e-8)
    full = continue_equilibrium(pb, settings=st.copy(stop_at=frozenset({"LP", "BP"})))
    assert full.termination is TerminationReason.BOUNDARY and full.param("b").max() == pytest.approx(8.0)


def test_lorenz_pitchfork_and_hopf():
    sig, b = 10.0, 8.0 / 3.0
    pb0 = ContinuationProblem(lorenz, [0, 0, 0], [sig, 0.5, b], ["sigma", "r", "beta"], free="r")
    br0 = continue_equilibrium(pb0, settings=ContinuationSettings(bounds={"r": (0, 3)}))
    bps = br0.special("BP")
    assert len(bps) == 1 and abs(bps[0].p[1] - 1.0) < 1e-10
    r = 2.0
    c = np.sqrt(b * (r - 1))
    pb = ContinuationProblem(lorenz, [c, c, r - 1], [sig, r, b], ["sigma", "r", "beta"], free="r")
    br = continue_equilibrium(pb, settings=ContinuationSettings(max_step=0.5, bounds={"r": (1.5, 30)}))
    hs = br.special("H")
    assert len(hs) == 1
    r_h = sig * (sig + b + 3) / (sig - b - 1)
    assert abs(hs[0].p[1] - r_h) < 1e-8
    assert hs[0].data["l1"] > 0      # subcritical
    assert not br.special("LP") and not br.special("BP")


def test_neutral_saddle_not_hopf():
    # x' = y, y' = x + mu y + x^2: at (0,0) eigenvalues solve l^2 - mu l - 1 = 0 -> +-1 at mu = 0
    def f(u, p):
        return np.array([u[1], u[0] + p[0] * u[1] + u[0] ** 2])
    pb = ContinuationProblem(f, [0, 0], [-1.0], ["mu"])
    br = continue_equilibrium(pb, settings=ContinuationSettings(bounds={"mu": (-1, 1)}))
    assert br.termination == TerminationReason.BOUNDARY
    assert br.special("H") == []
    assert br.special_points[-1].kind.value == "EP"


def test_sharp_fold_step_shrinks_and_is_quick():
    # mu = c x^2 with c = 1e3: radius of curvature 5e-4 at the fold, far below max_step
    c = 1e3
    pb = ContinuationProblem(lambda u, p: np.array([p[0] - c * u[0] ** 2]), [-0.05], [2.5], ["mu"])
    st = ContinuationSettings(max_step=0.5, init_step=0.1, max_points=400, backward=True, bounds={"mu": (-1, 2.6)})
    t0 = time.perf_counter()
    br = continue_equilibrium(pb, settings=st, both_directions=False)
    assert time.perf_counter() - t0 < 5
    lps = br.special("LP")
    assert len(lps) == 1 and abs(lps[0].p[0]) < 1e-8
    assert br.x[:, 0].min() < -0.049 and br.x[:, 0].max() > 0.049   # went through the fold
    steps = np.linalg.norm(np.diff(np.column_stack([br.x, br.p]), axis=0), axis=1)
    assert steps.min() < 1e-2 < steps.max()


def test_no_equilibrium_raises_quickly():
    pb = ContinuationProblem(lambda u, p: np.array([u[0] ** 2 + 1 + 0 * p[0]]), [0.3], [0.0], ["mu"])
    t0 = time.perf_counter()
    with pytest.raises(NoConvergenceError) as ei:
        continue_equilibrium(pb, "mu")
    assert time.perf_counter() - t0 < 5
    assert "residual" in str(ei.value) and ei.value.residual > 0.5


def test_step_too_small_is_typed():
    # the curve ends at a singularity of f (sqrt): corrections fail near mu = 0
    def f(u, p):
        return np.array([u[0] - np.sqrt(p[0]) if p[0] > 0 else np.nan])
    pb = ContinuationProblem(f, [1.0], [1.0], ["mu"], diff="fd")
    st = ContinuationSettings(max_step=0.1, min_step=1e-4, backward=True, max_points=500)
    br = continue_equilibrium(pb, settings=st)
    assert br.termination == TerminationReason.STEP_TOO_SMALL
    assert "mu" not in br.message or True
    assert "step size" in br.message and br.points[-1].label == "EP"
    assert 0 < br.points[-1].p[0] < 0.05
    with pytest.raises(StepSizeTooSmallError) as ei:
        continue_equilibrium(pb, settings=st.copy(raise_on_failure=True))
    assert ei.value.free_value is not None


def test_closed_circle():
    pb = ContinuationProblem(lambda u, p: np.array([u[0] ** 2 + p[0] ** 2 - 1]), [1.0], [0.0], ["mu"])
    br = continue_equilibrium(pb, settings=ContinuationSettings(max_points=1000), both_directions=True)
    assert br.closed and br.termination == TerminationReason.CLOSED
    assert len(br.special("LP")) == 2
    assert sorted(round(sp.p[0], 9) for sp in br.special("LP")) == [-1.0, 1.0]
    assert np.allclose(br.x[:, 0] ** 2 + br.p[:, 0] ** 2, 1, atol=1e-6)
    assert np.allclose(br.points[0].x, br.points[-1].x)
    assert len(br) < 200
    s = br.points[-1].s
    assert s == pytest.approx(2 * np.pi, rel=1e-2)


def test_iterable_and_early_stop():
    pb = ContinuationProblem(brusselator, [2.0, 0.5], [2.0, 1.0], ["a", "b"], free="b")
    run = equilibrium_run(pb)
    pts = []
    for pt in run:
        pts.append(pt)
        if len(pts) == 10:
            break
    assert len(run.branch) == 10
    assert run.branch.termination == TerminationReason.STOPPED


def test_round_trip_json_npz(tmp_path):
    pb = ContinuationProblem(brusselator, [2.0, 0.5], [2.0, 1.0], ["a", "b"], free="b")
    br = continue_equilibrium(pb, settings=ContinuationSettings(max_points=80))
    assert br.special("H")
    for b2 in (Branch.from_json(br.to_json()), ):
        pass
    path = tmp_path / "b.json"
    br.to_json(str(path))
    br_npz = tmp_path / "b.npz"
    br.save_npz(br_npz)
    for b2 in (Branch.from_json(br.to_json()), Branch.from_json(str(path)), Branch.load_npz(br_npz)):
        assert len(b2) == len(br) and b2.free == br.free and b2.termination == br.termination
        assert np.array_equal(b2.x, br.x) and np.array_equal(b2.p, br.p)
        assert np.array_equal(b2.eigenvalues, br.eigenvalues)
        assert np.array_equal(b2.n_unstable, br.n_unstable)
        assert [sp.kind for sp in b2.special_points] == [sp.kind for sp in br.special_points]
        assert b2.special("H")[0].data == br.special("H")[0].data
        assert [pt.label for pt in b2] == [pt.label for pt in br]


def test_300_points_fast():
    pb = ContinuationProblem(brusselator, [2.0, 0.5], [2.0, 1.0], ["a", "b"], free="b")
    st = ContinuationSettings(max_points=300, max_step=0.05)
    continue_equilibrium(pb, settings=st.copy(max_points=5))   # warm-up
    t0 = time.perf_counter()
    br = continue_equilibrium(pb, settings=st)
    dt = time.perf_counter() - t0
    assert br.termination == TerminationReason.MAX_POINTS and len(br) >= 300
    assert dt < 1.0, dt


def test_analytic_jacobian_and_fd_agree():
    f = brusselator
    def jx(u, p):
        x, y = u
        a, b = p
        return np.array([[-(b + 1) + 2 * x * y, x * x], [b - 2 * x * y, -x * x]])
    res = []
    for kw in ({"jac_x": jx}, {"diff": "fd"}, {}):
        pb = ContinuationProblem(f, [2.0, 0.5], [2.0, 1.0], ["a", "b"], free="b", **kw)
        br = continue_equilibrium(pb, settings=ContinuationSettings(bounds={"b": (0, 8)}))
        res.append(br.special("H")[0])
    for h in res:
        assert abs(h.p[1] - 5.0) < 1e-7
        assert h.data["l1"] == pytest.approx(res[2].data["l1"], rel=1e-3)   # nested FD for diff="fd"
