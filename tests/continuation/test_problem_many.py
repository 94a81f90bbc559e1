"""ContinuationProblem.f_and_jacobians_many (the limit cycles' collocation-point loop) gives, row by row,
what f_and_jacobians gives, for each way the derivatives are supplied."""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem
from models import brusselator
from models import brusselator_jac_p as bru_jp
from models import brusselator_jac_x as bru_jx


def fjac(u, p):
    return brusselator(u, p), bru_jx(u, p), bru_jp(u, p)


def fjac_free(u, p, free):
    return brusselator(u, p), bru_jx(u, p), bru_jp(u, p)[:, free]


def fjac_lists(u, p):               # plain lists: the general conversion path
    return list(brusselator(u, p)), bru_jx(u, p).tolist(), bru_jp(u, p).tolist()


@pytest.mark.parametrize("kw", [dict(f_and_jacobians=fjac), dict(f_and_jacobians=fjac_free),
                                dict(f_and_jacobians=fjac_lists), dict(jac_x=bru_jx, jac_p=bru_jp), {}])
@pytest.mark.parametrize("idx", [[1], [0, 1], []])
def test_rows_equal_f_and_jacobians(kw, idx):
    pb = ContinuationProblem(brusselator, [1.0, 0.5], [1.0, 0.5], ["a", "b"], **kw)
    X = np.random.default_rng(4).normal(size=(7, 2)) + 1.0
    p = np.array([1.0, 2.3])
    F, A, P = pb.f_and_jacobians_many(X, p, idx)
    assert F.shape == (7, 2) and A.shape == (7, 2, 2) and P.shape == (7, 2, len(idx))
    for k in range(7):
        f, a, pk = pb.f_and_jacobians(X[k], p, idx)
        np.testing.assert_array_equal(F[k], f)
        np.testing.assert_array_equal(A[k], a)
        np.testing.assert_array_equal(P[k], pk)
    np.testing.assert_allclose(A[3], bru_jx(X[3], p), rtol=1e-9)        # and they are the derivatives
    np.testing.assert_allclose(P[3], bru_jp(X[3], p)[:, idx], rtol=1e-9, atol=1e-12)
