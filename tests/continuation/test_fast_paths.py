"""The engine's cheaper derivative / correction paths agree with the reference ones."""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_hopf_curve
from cdpr_stability.continuation.codim2 import HopfCurveSystem
from cdpr_stability.continuation.corrector import hyperplane_newton
from cdpr_stability.continuation.normal_forms import first_lyapunov
from models import bautin3, bautin3_jac


def _pb():
    return ContinuationProblem(bautin3, [0.1, -0.2, 0.05], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac)


def test_dA_d2A_matches_dA_and_d2A():
    pb = _pb()
    rng = np.random.default_rng(1)
    x, p = rng.standard_normal(3) * 0.5, np.array([0.2, -0.4])
    u, v = rng.standard_normal(3), rng.standard_normal(3)
    Du, Dv, D2 = pb.dA_d2A(x, p, u, v)
    assert np.allclose(Du, pb.dA(x, p, u), rtol=0, atol=1e-9)
    assert np.allclose(Dv, pb.dA(x, p, v), rtol=0, atol=1e-9)
    assert np.allclose(D2, pb.d2A(x, p, u, u) + pb.d2A(x, p, v, v), rtol=0, atol=1e-8)
    Du2, Dv2, D22 = pb.dA_fast(x, p, u, v, A0=pb.jac_x(x, p))
    assert np.allclose(Du2, Du, atol=1e-6) and np.allclose(D22, D2, atol=1e-5)


def test_accurate_l1_on_the_bautin_normal_form():
    # at x = 0, omega = 1: l1 = 2 b2 + 3/32 (see the GH test below) = 0.6 + 0.09375
    pb = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac)
    out = first_lyapunov(pb, np.zeros(3), np.array([0.0, 0.3]), 1.0)
    # and the vector-wise path (no jac_x)
    ref = first_lyapunov(ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"]), np.zeros(3),
                         np.array([0.0, 0.3]), 1.0)
    assert out["l1"] == pytest.approx(0.69375, abs=1e-9)
    assert ref["l1"] == pytest.approx(0.69375, abs=1e-7)


def test_hyperplane_chord_newton_matches_full_newton():
    pb = _pb()
    st = ContinuationSettings()
    z_eq = np.array([0.0, 0.0, 0.0, 0.0, 0.3, 1.0])   # x, (b1, b2), kappa on the Hopf curve b1 = 0
    sys_ = HopfCurveSystem(pb, [0, 1], np.array([0.0, 0.3]), st, z_eq[:3], 1.0)
    F0, J0 = sys_.residual_jacobian(z_eq)
    d = np.zeros(6)
    d[4] = 1.0
    z_pred = z_eq + 0.05 * d
    full = hyperplane_newton(sys_.residual_jacobian, z_pred, d, tol=1e-13)
    chord = hyperplane_newton(sys_.residual_jacobian, z_pred, d, tol=1e-13, z_start=z_eq, J0=J0,
                              partial=sys_.partial_jacobian, final_full=False)
    assert full.ok and chord.ok and chord.reason == "partial"
    assert np.allclose(chord.z, full.z, atol=1e-12)
    assert np.allclose(chord.J[:3], full.J[:3], atol=1e-14)      # the cheap (f) rows are exact


def test_gh_points_located_with_the_warm_started_chord_locator():
    pb = _pb()
    # equilibrium x = 0 for all b; Hopf at b1 = 0: the Hopf curve is the line b1 = 0 (omega = 1).
    # l1 = 2 b2 + (2 <p, B(q, h11)> + <p, B(qbar, h20)>)/2 with the w-couplings: 2 (0.3/4) + 0.3/8 = 3/16,
    # so l1 = 2 b2 + 3/32 and GH is at b2 = -3/64
    st = ContinuationSettings(max_points=200, bounds={"b2": (-0.5, 0.5)})
    hc = continue_hopf_curve(pb, (np.zeros(3), np.array([0.0, 0.3])), ("b1", "b2"), st, both_directions=True)
    gh = hc.special("GH")
    assert len(gh) == 1
    assert gh[0].p[1] == pytest.approx(-3 / 64, abs=1e-9) and abs(gh[0].p[0]) < 1e-12


@pytest.mark.parametrize("one_sided", [False, True])
def test_hopf_jacobian_rows_match_finite_differences_of_g(one_sided):
    pb = _pb()
    st = ContinuationSettings(one_sided_gradients=one_sided)
    z = np.array([0.05, -0.02, 0.01, 0.01, 0.2, 0.9])
    sys_ = HopfCurveSystem(pb, [0, 1], np.array([0.01, 0.2]), st, z[:3], 0.9)
    F, J = sys_.residual_jacobian(z)
    ref = sys_._g_grad_fd(z)
    tol = 1e-6 if one_sided else 1e-8
    assert np.allclose(J[3:], ref, rtol=0, atol=tol * max(1.0, np.abs(ref).max()))


def test_jac_dir_one_sided_from_the_known_jacobian():
    pb = _pb()
    x, p, b = np.array([0.1, 0.2, -0.1]), np.array([0.1, 0.3]), np.array([0.3, -0.5, 1.0])
    A, P = pb.jacobians(x, p, [0, 1])
    DA, DP = pb.jac_dir(x, p, b, [0, 1])
    DA1, DP1 = pb.jac_dir(x, p, b, [0, 1], base=(A, P))
    assert np.allclose(DA1, DA, atol=1e-6) and np.allclose(DP1, DP, atol=1e-6)
