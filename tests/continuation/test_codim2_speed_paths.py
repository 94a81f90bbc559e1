"""The float-arithmetic fast paths of the codim-2 curve analyses against their array references:
the spectrum tests (events.remove_nearest / pair_sum_test / n_unstable), the l1 from projections
(normal_forms.lyapunov_products vs the matrix form of lyapunov_from_derivatives), the 2x2 Hopf
transforms (the vectors of _hopf_vectors) and the Hopf analysis' l1 / rows on a system whose
bordered vectors are not orthonormal (skewed borders)."""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_hopf_curve
from cdpr_stability.continuation.codim2 import HopfCurveSystem
from cdpr_stability.continuation.codim2.hopf_vectors import hopf_transforms
from cdpr_stability.continuation.codim2.spectrum import spectrum_tests
from cdpr_stability.continuation.events import n_unstable, pair_sum_test, remove_nearest
from cdpr_stability.continuation.normal_forms import lyapunov_products, lyapunov_real
from cdpr_stability.continuation.predictor import tangent
from models import bautin3, bautin3_jac


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("targets", [(0.0,), (0.7j, -0.7j), (0.7, -0.7)])
def test_spectrum_tests_match_the_array_forms(seed, targets):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    eig = np.linalg.eigvals(A)
    n_un, zh, hh = spectrum_tests(eig, targets)
    rest = remove_nearest(eig, targets)
    assert n_un == n_unstable(eig)
    assert zh == pytest.approx(float(np.prod(rest / (1.0 + np.abs(rest))).real), rel=1e-13, abs=1e-300)
    assert hh == pytest.approx(pair_sum_test(rest), rel=1e-13, abs=1e-300)


def test_lyapunov_products_equal_the_matrix_form():
    rng = np.random.default_rng(3)
    n = 5
    A = rng.normal(size=(n, n))
    U, Pm = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    Dr, Di, D2 = rng.normal(size=(n, n)), rng.normal(size=(n, n)), rng.normal(size=(n, n))
    omega = 0.8
    # the same formula written with the complex vectors (lyapunov_from_derivatives' derivation)
    q, p = U[:, 0] + 1j * U[:, 1], Pm[:, 0] + 1j * Pm[:, 1]
    Dq, Dqb = Dr + 1j * Di, Dr - 1j * Di
    h11 = -np.linalg.solve(A, (Dqb @ q).real)
    h20 = np.linalg.solve(2j * omega * np.eye(n) - A, Dq @ q)
    ref = (np.vdot(p, D2 @ q) + 2 * np.vdot(p, Dq @ h11) + np.vdot(p, Dqb @ h20)).real / 2   # MatCont's scale
    assert lyapunov_real(A, omega, U, Pm, Dr, Di, D2) == pytest.approx(ref, rel=1e-12)
    DU = np.stack([Dr @ U, Di @ U])
    PD = np.stack([Pm.T @ Dr, Pm.T @ Di])
    s2 = float(np.vdot(Pm, D2 @ U))
    assert lyapunov_products(A, omega, DU, PD, s2) == pytest.approx(ref, rel=1e-12)


def test_hopf_transforms_give_the_normalised_eigenvectors():
    rng = np.random.default_rng(5)
    n, omega = 4, 1.3
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    blk = np.zeros((n, n))
    blk[:2, :2] = [[0.1, -omega], [omega, 0.1]]      # eigenvalues 0.1 +- i omega (K, L below)
    blk[2:, 2:] = [[-1.0, 0.3], [0.0, -2.0]]
    A = Q @ blk @ Q.T
    V = Q[:, :2] @ np.array([[1.1, 0.2], [-0.1, 0.9]])        # a non-orthonormal basis of the pair's space
    W = Q[:, :2] @ np.array([[0.8, 0.1], [0.3, 1.2]])
    C, B = V @ np.linalg.inv(V.T @ V), W @ np.linalg.inv(W.T @ W)   # C^T V = B^T W = I
    T = hopf_transforms((C.T @ A @ V).tolist(), (W.T @ A @ B).tolist(), (V.T @ V).tolist(), (W.T @ V).tolist())
    Tq, Tp = np.array(T[0]), np.array(T[1])
    q = V @ (Tq[:, 0] + 1j * Tq[:, 1])
    p = W @ (Tp[:, 0] + 1j * Tp[:, 1])
    lam = 0.1 + 1j * omega
    assert np.linalg.norm(A @ q - lam * q) < 1e-12
    assert np.linalg.norm(A.T @ p - np.conj(lam) * p) < 1e-12
    assert np.vdot(q, q).real == pytest.approx(1.0, rel=1e-14) and np.vdot(p, q) == pytest.approx(1.0, rel=1e-14)
    assert abs(q.real @ q.imag) < 1e-14


def test_hopf_analysis_with_skewed_borders_matches_orthonormal_ones():
    # borders B R, C S with non-orthogonal R, S: V^T V, W^T W are off I, and T_q / T_p and the
    # least-squares coefficients carry that; the rows (the system's exact G gradients) and l1 do not
    pb = ContinuationProblem(bautin3, [0, 0, 0], [0.0, 0.3], ["b1", "b2"], jac_x=bautin3_jac)
    st = ContinuationSettings(max_points=12)
    hc = continue_hopf_curve(pb, (np.zeros(3), pb.p0), ("b1", "b2"), st, both_directions=False)
    pt = hc.points[-2]
    x, p, kappa = pt.x, pt.p, pt.data["kappa"]
    z = np.concatenate([x, p, [kappa]])
    out = []
    for R, S in ((np.eye(2), np.eye(2)), (np.array([[1.3, 0.4], [-0.2, 0.8]]), np.array([[0.7, -0.3], [0.5, 1.2]]))):
        sys_ = HopfCurveSystem(pb, [0, 1], p, ContinuationSettings(), x, kappa)
        sys_.Bb, sys_.Cb = sys_.Bb @ R, sys_.Cb @ S
        _, J = sys_.residual_jacobian(z)
        t = tangent(J, np.ones(z.size))
        an, (V, W, rows4, ortho) = sys_._analysis(z, J.copy(), t, False)
        ref = sys_._g_grad_fd(z)
        assert np.allclose(rows4[list(sys_.pair)], ref, rtol=0, atol=1e-6 * max(1.0, np.abs(ref).max()))
        out.append((an.tests["GH"], ortho))
    assert out[0][1] and not out[1][1]
    assert out[0][0] == pytest.approx(out[1][0], rel=1e-6)
