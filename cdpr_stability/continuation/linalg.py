r"""Small dense linear algebra for the corrector loop, straight on LAPACK.

Continuation works with tiny matrices (``N`` = 3 .. 30), where ``numpy.linalg``'s generic
(gufunc, type-dispatch, error-state) overhead is 3-6x the LAPACK work itself.  These wrappers call
``scipy.linalg.lapack`` directly and keep numpy's contract:

* :func:`solve`   ``A X = B``  (``?gesv``), :class:`numpy.linalg.LinAlgError` if ``A`` is singular;
* :func:`solve_det` the same plus ``det A = prod(diag U) * (-1)^{#row swaps}`` from the LU factors;
* :func:`solve_lu` the solution and the LU factors, whose determinant :func:`lu_det` gives only when
  it is wanted (a corrector needs it at its last iteration only);
* :func:`det`     ``det A``    (``?getrf``);
* :func:`svdvals` the singular values of a real matrix, descending (``?gesdd``, no vectors);
* :func:`eigvals` eigenvalues of a real or complex square matrix (``?geev``, no eigenvectors),
  :class:`numpy.linalg.LinAlgError` for non-finite input or no convergence;
* :func:`norm`    the Euclidean norm of a real vector, ``math.hypot`` of its entries (a quarter of
  ``sqrt(x @ x)``'s cost on short vectors, and without its overflow);
* :func:`unit_last` ``e_N``, the right-hand side of every bordered tangent solve (cached, read-only).

Inputs are not modified.
"""

from __future__ import annotations

import math
import operator

import numpy as np
from numpy.linalg import LinAlgError
from scipy.linalg import lapack

_dgesv, _zgesv = lapack.dgesv, lapack.zgesv
_dgetrf, _zgetrf = lapack.dgetrf, lapack.zgetrf
_dgeev, _zgeev = lapack.dgeev, lapack.zgeev
_dgesdd = lapack.dgesdd     # (no ?getrs: OpenBLAS threads it at any size, ~10x slower on tiny systems)


_REAL = np.dtype(float)


def _is_complex(*arrays: np.ndarray) -> bool:
    for a in arrays:        # a loop, not any(<generator>): this runs once per solve
        if getattr(a, "dtype", _REAL).kind == "c":
            return True
    return False


def _lu_det(lu: np.ndarray, piv: np.ndarray) -> complex | float:
    """``det A`` from ``?getrf``/``?gesv`` factors: ``prod(diag U)`` with the sign of the row swaps
    (``piv`` is 0-based in scipy: row ``k`` was swapped with ``piv[k]``)."""
    # Python scalars: on N <= 30 two tolist() calls are cheaper than numpy reductions
    swaps = sum(map(operator.ne, piv.tolist(), range(piv.size)))
    d = math.prod(lu.diagonal().tolist())
    return -d if swaps % 2 else d


def _gesv(A: np.ndarray, B: np.ndarray):
    if type(A) is np.ndarray and type(B) is np.ndarray:     # the hot path: skip the generic check
        cplx = A.dtype.kind == "c" or B.dtype.kind == "c"
    else:
        cplx = _is_complex(A, B)
    if cplx:
        lu, piv, x, info = _zgesv(np.asarray(A, dtype=complex), np.asarray(B, dtype=complex))
    else:
        lu, piv, x, info = _dgesv(A, B)
    if info > 0:
        raise LinAlgError("Singular matrix")
    if info < 0:
        raise ValueError(f"illegal argument {-info} to ?gesv")
    return lu, piv, x


_E_LAST: dict[int, np.ndarray] = {}


def unit_last(N: int) -> np.ndarray:
    """``e_N = (0, ..., 0, 1)`` (read-only, one per size: LAPACK gets a copy)."""
    e = _E_LAST.get(N)
    if e is None:
        e = np.zeros(N)
        e[-1] = 1.0
        e.flags.writeable = False
        _E_LAST[N] = e
    return e


def norm(x: np.ndarray) -> float:
    """``|x|_2 = sqrt(sum_i x_i^2)`` of a real vector (NaN / inf propagate)."""
    return math.hypot(*x.tolist())


def solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``X`` with ``A X = B`` (``B`` a vector or a matrix of right-hand sides)."""
    return _gesv(A, B)[2]


def solve_det(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, float | complex]:
    """``(X, det A)`` with ``A X = B``; one LU factorisation serves both."""
    lu, piv, x = _gesv(A, B)
    return x, _lu_det(lu, piv)


def solve_lu(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """``(X, (lu, piv))`` with ``A X = B`` and ``P A = L U`` (``?gesv`` factors, ``piv`` 0-based)."""
    lu, piv, x = _gesv(A, B)
    return x, (lu, piv)


def lu_det(factors: tuple[np.ndarray, np.ndarray]) -> float | complex:
    """``det A = prod(diag U) (-1)^{#row swaps}`` from the factors returned by :func:`solve_lu`."""
    return _lu_det(*factors)


def svdvals(A: np.ndarray) -> np.ndarray:
    """Singular values of the real matrix ``A`` in descending order (``dgesdd`` without vectors),
    :class:`numpy.linalg.LinAlgError` if it does not converge."""
    _, s, _, info = _dgesdd(A, compute_uv=0)
    if info > 0:
        raise LinAlgError("SVD did not converge")
    if info < 0:
        raise ValueError(f"illegal argument {-info} to dgesdd")
    return s


def det(A: np.ndarray) -> float | complex:
    """``det A`` (0.0 for an exactly singular ``A``)."""
    if _is_complex(A):
        lu, piv, info = _zgetrf(np.asarray(A, dtype=complex))
    else:
        lu, piv, info = _dgetrf(A)
    if info < 0:
        raise ValueError(f"illegal argument {-info} to ?getrf")
    return _lu_det(lu, piv)     # info > 0: an exact zero pivot, so the product is 0


def _eigvals_2x2(A: np.ndarray) -> np.ndarray | None:
    r"""Eigenvalues of a real 2x2 ``[[a, b], [c, d]]`` by LAPACK's ``dlanv2`` formulas, without the
    call overhead (a third of the per-point cost of a 2-d equilibrium curve):
    ``p = (a - d)/2``, ``q = p^2 + bc``; for ``q >= 0``: ``z = p + sign(p) sqrt(q)``,
    ``l = d + z, d - bc/z`` (no cancellation); else ``l = (a + d)/2 +- i sqrt(-q)``.
    ``None`` when an intermediate overflows (the caller then asks LAPACK)."""
    (a, b), (c, d) = A.tolist()
    p = 0.5 * (a - d)
    bc = b * c
    q = p * p + bc
    if not math.isfinite(q):
        return None
    if q >= 0.0:
        z = p + math.copysign(math.sqrt(q), p)
        if z == 0.0:                # p = 0 and bc = 0: a double eigenvalue d
            return np.array([d, d], dtype=complex)
        return np.array([d + z, d - bc / z], dtype=complex)
    m, r = 0.5 * (a + d), math.sqrt(-q)
    return np.array([complex(m, r), complex(m, -r)])


def eigvals(A: np.ndarray, check_finite: bool = True) -> np.ndarray:
    """Eigenvalues of the square matrix ``A`` as a complex array (order as LAPACK returns them).

    ``check_finite=False`` skips the input check, for a caller that has already established that
    ``A`` is finite (LAPACK's behaviour on NaN input is undefined)."""
    if A.dtype.kind == "c" if type(A) is np.ndarray else _is_complex(A):
        if check_finite and not np.isfinite(A.sum()):     # one reduction instead of an elementwise mask
            raise LinAlgError("Array must not contain infs or NaNs")
        w, _, _, info = _zgeev(A, compute_vl=0, compute_vr=0)
    else:
        if check_finite and not math.isfinite(A.sum()):
            raise LinAlgError("Array must not contain infs or NaNs")
        if A.shape == (2, 2):
            w = _eigvals_2x2(A)
            if w is not None:
                return w
        wr, wi, _, _, info = _dgeev(A, compute_vl=0, compute_vr=0)
        w = wr.astype(complex)           # w = wr + i wi without two temporaries
        w.imag = wi
    if info > 0:
        raise LinAlgError("Eigenvalues did not converge")
    return w
