"""The block form of the limit-cycle Jacobian and its condensed bordered solve, against the dense matrix
(finite differences of the residual, numpy's dense solve / determinant / least squares)."""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem
from cdpr_stability.continuation.collocation import CollocationJacobian
from cdpr_stability.continuation.corrector import gauss_newton, moore_penrose, tangent_det
from cdpr_stability.continuation.limit_cycles import LimitCycleSystem

from models import brusselator


def _system(ntst, ncol, seed=0):
    pb = ContinuationProblem(lambda u, p: brusselator(u, [p[1], p[0]]), [1.0, 1.5], [2.3, 1.0], ["b", "a"], free="b")
    rng = np.random.default_rng(seed)
    U = 1.0 + 0.3 * rng.standard_normal((ntst * ncol + 1, 2))
    sys_ = LimitCycleSystem(pb, 0, np.array([2.3, 1.0]), ntst, ncol, U)
    # a non-uniform mesh, so that the widths h_j enter the blocks
    sys_.set_mesh(np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.05, 0.95, ntst - 1)])))
    sys_.set_reference(U)
    return sys_, np.concatenate([U.reshape(-1), [6.0, 2.3]]), rng


@pytest.mark.parametrize("ntst, ncol", [(12, 4), (5, 3), (4, 1), (3, 2)])
def test_block_jacobian_is_the_derivative_and_its_bordered_solve_the_dense_one(ntst, ncol):
    sys_, z, rng = _system(ntst, ncol)
    F, J = sys_.residual_jacobian(z)
    assert isinstance(J, CollocationJacobian) and J.shape == (z.size - 1, z.size)
    D = np.asarray(J)
    eps = 1e-7
    fd = np.column_stack([(sys_.residual(z + eps * e) - sys_.residual(z - eps * e)) / (2 * eps)
                          for e in np.eye(z.size)])
    assert np.abs(fd - D).max() < 1e-6 * max(1.0, np.abs(D).max())
    v = rng.standard_normal(z.size)
    assert J.dot(v) == pytest.approx(D @ v, abs=1e-12 * np.abs(D).max() * np.abs(v).sum())
    assert J.sum() == pytest.approx(D.sum(), rel=1e-12, abs=1e-9)
    c = rng.standard_normal(z.size)
    K = np.vstack([D, c])
    R = rng.standard_normal((z.size, 3))
    factors = J.bordered(c)
    X = factors.solve(R)
    assert np.abs(X - np.linalg.solve(K, R)).max() < 1e-10 * np.abs(X).max()
    assert factors.solve(R[:, 1]) == pytest.approx(X[:, 1], rel=1e-12, abs=1e-12)
    assert factors.det() == pytest.approx(np.linalg.det(K), rel=1e-9)
    t, d = tangent_det(J, c)
    assert np.linalg.norm(D @ t) < 1e-10 and t @ c > 0 and d == pytest.approx(np.linalg.det(np.vstack([D, t])),
                                                                              rel=1e-9)


def test_monodromy_from_the_condensation_is_the_product_of_the_interval_transfers():
    """Y(1) of the variational equation, from the condensed blocks, equals the product of the
    intervals' transfer matrices computed from the dense blocks one by one."""
    sys_, z, _ = _system(9, 4, seed=3)
    _, J = sys_.residual_jacobian(z)
    D = np.asarray(J)
    n = 2
    Y = np.eye(n)
    for j in range(sys_.ntst):
        B = D[sys_._block(j)]
        Y = np.linalg.solve(B[:, n:], -B[:, :n])[-n:] @ Y
    assert sys_.monodromy(J) == pytest.approx(Y, rel=1e-12, abs=1e-12)
    assert sys_.monodromy(D) == pytest.approx(Y, rel=1e-12, abs=1e-12)


def test_minimum_norm_newton_step_is_the_least_squares_one():
    """gauss_newton on a block Jacobian takes the bordered minimum-norm step: the same first iterate
    as numpy's lstsq on the dense matrix."""
    sys_, z, _ = _system(6, 3, seed=5)
    F, J = sys_.residual_jacobian(z)
    expected = z - np.linalg.lstsq(np.asarray(J), F, rcond=None)[0]
    calls = []

    def resjac(zz):
        calls.append(zz.copy())
        return sys_.residual_jacobian(zz)

    gauss_newton(resjac, z, 1e-300, 1)
    assert calls[-1] == pytest.approx(expected, rel=1e-10, abs=1e-12)


def _cycle_point(ntst: int, points: int):
    """``(system, z, J, t)``: the last of ``points`` Brusselator cycles from its Hopf point (ntst
    intervals, uniform mesh), its block Jacobian and unit tangent."""
    from cdpr_stability.continuation import ContinuationSettings, continue_equilibrium, continue_limit_cycles

    pb = ContinuationProblem(lambda u, p: brusselator(u, [p[1], p[0]]), [1.0, 1.5], [1.5, 1.0], ["b", "a"], free="b")
    h = continue_equilibrium(pb, settings=ContinuationSettings(bounds={"b": (0.5, 3.0)})).special("H")[0]
    lc = continue_limit_cycles(pb, h, settings=ContinuationSettings(max_points=points, max_step=0.3), ntst=ntst,
                               adapt=0)
    pt = lc.points[-1]
    U = np.asarray(pt.data["profile"])
    sys_ = LimitCycleSystem(pb, 0, np.asarray(pt.p), ntst, 4, U, adapt=0)
    z = np.concatenate([U.reshape(-1), [pt.data["period"], pt.p[0]]])
    _, J = sys_.residual_jacobian(z)
    return sys_, z, J, tangent_det(J, np.eye(z.size)[-1])[0]


def test_structured_corrector_matches_the_dense_one_with_fewer_jacobians():
    """Moore-Penrose from the same prediction off a Brusselator cycle: the block-Jacobian corrector
    (condensed solves, chord iterations) ends at the dense corrector's point, with fewer Jacobians."""
    sys_, z, J, t = _cycle_point(20, 8)
    z_pred = z + 0.2 * t + 1e-3 * np.random.default_rng(2).standard_normal(z.size)
    counts = {"block": 0, "dense": 0}

    def resjac(kind):
        def f(zz):
            counts[kind] += 1
            F, JJ = sys_.residual_jacobian(zz)
            return F, (JJ if kind == "block" else np.asarray(JJ))
        return f

    runs = {kind: moore_penrose(resjac(kind), sys_.residual, z_pred, t, 1e-10, 1e-10, 10, 3, posterior=True)
            for kind in counts}
    assert runs["block"].ok and runs["dense"].ok
    assert np.linalg.norm(runs["block"].z - runs["dense"].z) < 1e-9
    assert np.linalg.norm(sys_.residual(runs["block"].z)) < 1e-10
    assert abs(runs["block"].v @ runs["dense"].v) == pytest.approx(1.0, abs=1e-10)
    assert counts["block"] < counts["dense"]


@pytest.mark.parametrize("posterior", [False, True])
def test_chord_start_from_a_nearby_jacobian_gives_the_same_point_tangent_and_det_for_both_kinds(posterior):
    """moore_penrose with J0 (a chord start from the point's own Jacobian, the prediction a small step
    along the tangent): the block Jacobian (J.bordered) and the dense one (LAPACK's LU of [J; v^T])
    end at the same curve point with the same unit tangent and det [J; t^T] (a numpy determinant of
    the dense bordered matrix at the converged iterate as the third opinion)."""
    sys_, z, J, t = _cycle_point(10, 6)
    z_pred = z + 1e-3 * t
    out = {}
    for kind, J0 in (("block", J), ("dense", np.asarray(J))):
        def resjac(zz, kind=kind):
            F, JJ = sys_.residual_jacobian(zz)
            return F, (JJ if kind == "block" else np.asarray(JJ))
        out[kind] = moore_penrose(resjac, sys_.residual, z_pred, t, 1e-10, 1e-10, 10, 3, J0=J0, posterior=posterior)
    b, d = out["block"], out["dense"]
    assert b.ok and d.ok
    assert np.linalg.norm(b.z - d.z) < 1e-10
    assert abs(b.v @ d.v) == pytest.approx(1.0, abs=1e-12)
    ze = d.z if d.z_eval is None else d.z_eval
    Jd = np.asarray(sys_.residual_jacobian(ze)[1])
    ref = np.linalg.det(np.vstack([Jd, d.v]))
    assert d.det == pytest.approx(ref, rel=1e-7)
    assert b.det == pytest.approx(ref, rel=1e-6)
