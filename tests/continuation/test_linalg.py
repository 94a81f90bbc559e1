"""The LAPACK wrappers agree with numpy.linalg (an independent implementation of the same maths)."""

import numpy as np
import pytest

from cdpr_stability.continuation import linalg as la


@pytest.mark.parametrize("n", [1, 2, 3, 7, 12])
@pytest.mark.parametrize("complex_matrix", [False, True])
def test_agrees_with_numpy(n, complex_matrix):
    rng = np.random.default_rng(n)
    A = rng.standard_normal((n, n))
    if complex_matrix:
        A = A + 1j * rng.standard_normal((n, n))
    B = rng.standard_normal((n, 2))
    b = rng.standard_normal(n)
    np.testing.assert_allclose(la.solve(A, B), np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(la.solve(A, b), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
    x, d = la.solve_det(A, B)
    np.testing.assert_allclose(x, np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)
    assert d == pytest.approx(np.linalg.det(A), rel=1e-10)
    assert la.det(A) == pytest.approx(np.linalg.det(A), rel=1e-10)
    x, factors = la.solve_lu(A, B)
    np.testing.assert_allclose(x, np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)
    assert la.lu_det(factors) == pytest.approx(np.linalg.det(A), rel=1e-10)
    np.testing.assert_allclose(np.sort_complex(la.eigvals(A)), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(la.eigvals(A, check_finite=False), la.eigvals(A))


def test_determinant_sign_follows_row_swaps():
    P = np.eye(4)[[1, 0, 3, 2]]          # two swaps: det +1
    assert la.det(P) == pytest.approx(1.0)
    assert la.det(np.eye(3)[[1, 0, 2]]) == pytest.approx(-1.0)


def test_inputs_not_modified():
    A = np.array([[2.0, 1.0], [1.0, 3.0]])
    B = np.array([1.0, 2.0])
    A0, B0 = A.copy(), B.copy()
    la.solve(A, B), la.solve_det(A, B), la.solve_lu(A, B), la.det(A), la.eigvals(A)
    np.testing.assert_array_equal(A, A0)
    np.testing.assert_array_equal(B, B0)


def test_singular_and_non_finite_are_errors():
    with pytest.raises(np.linalg.LinAlgError, match="Singular"):
        la.solve(np.zeros((3, 3)), np.ones(3))
    assert la.det(np.zeros((3, 3))) == 0.0
    with pytest.raises(np.linalg.LinAlgError, match="NaN"):
        la.eigvals(np.array([[np.nan, 1.0], [0.0, 1.0]]))


@pytest.mark.parametrize("A", [
    [[1.0, 2.0], [3.0, 4.0]], [[0.0, -1.0], [1.0, 0.0]], [[1.0, 1.0], [0.0, 1.0]], [[2.0, 0.0], [0.0, 2.0]],
    [[0.0, 0.0], [0.0, 0.0]], [[1e-8, 1e8], [-1e-8, 0.0]], [[1e6, 1.0], [1.0, -1e-6]], [[-3.0, 1e-12], [5.0, -3.0]],
    [[1.0, 1e150], [1e150, 1.0]], [[0.5, -2.0], [2.0, 0.5 + 1e-14]]])
def test_2x2_closed_form_agrees_with_numpy(A):
    A = np.array(A)
    scale = 1.0 + np.abs(A).max()
    np.testing.assert_allclose(np.sort_complex(la.eigvals(A)), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-12, atol=1e-12 * scale)


def test_2x2_closed_form_random():
    rng = np.random.default_rng(7)
    for _ in range(200):
        A = rng.standard_normal((2, 2)) * 10.0 ** rng.uniform(-3, 3, (2, 2))
        ref = np.sort_complex(np.linalg.eigvals(A))
        np.testing.assert_allclose(np.sort_complex(la.eigvals(A)), ref, rtol=1e-11, atol=1e-13 * np.abs(A).max())


def test_norm_agrees_with_numpy():
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 40):
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-5, 5)
        assert la.norm(x) == pytest.approx(np.linalg.norm(x), rel=1e-14)
    assert la.norm(np.array([1e200, 1e200])) == pytest.approx(np.sqrt(2) * 1e200, rel=1e-14)   # no overflow
    assert np.isnan(la.norm(np.array([1.0, np.nan]))) and la.norm(np.array([np.inf, 1.0])) == np.inf


@pytest.mark.parametrize("shape", [(3, 3), (8, 9), (9, 8), (1, 4)])
def test_svdvals_matches_numpy(shape):
    A = np.random.default_rng(7).standard_normal(shape)
    np.testing.assert_allclose(la.svdvals(A), np.linalg.svd(A, compute_uv=False), rtol=1e-12, atol=1e-14)


def test_retangent_returns_the_bordered_determinant():
    from cdpr_stability.continuation.codim2.base import retangent

    rng = np.random.default_rng(11)
    J = rng.standard_normal((5, 6))
    t = rng.standard_normal(6)
    t0 = t.copy()
    d = retangent(J, t)
    _, _, Vt = np.linalg.svd(J)
    ref = Vt[-1] * np.sign(Vt[-1] @ t0)
    np.testing.assert_allclose(t, ref, atol=1e-12)
    assert d == pytest.approx(np.linalg.det(np.vstack([J, t])), rel=1e-10)
