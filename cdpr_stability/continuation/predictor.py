r"""Tangent predictor for an implicit curve ``F(z) = 0``, ``F: R^N -> R^(N-1)``.

The unit tangent ``t`` spans the null space of the Jacobian ``F_z``; it is computed from the bordered
system

.. math::  \begin{pmatrix} F_z(z) \\ t_{\rm ref}^T \end{pmatrix} t = e_N, \qquad t \leftarrow t/\|t\|,

which also fixes the orientation (``t . t_ref > 0``): ``t_ref`` is the previous tangent, so the
direction of travel is kept through folds.  The predictor is ``z_pred = z + h t`` (``h`` the
arclength step); a secant ``(z_k - z_{k-1})/|.|`` can be used as ``t_ref`` as well.

:class:`Extrapolator` is the higher-order alternative: the polynomial of degree ``q`` through the last
``q + 1`` accepted points, parametrised by their (chord) arclengths ``s_j``,

.. math::  z_{\rm pred} = \sum_j z_j \prod_{m \ne j} \frac{s - s_m}{s_j - s_m}, \qquad s = s_k + h,

whose error is ``O(h^{q+1})`` instead of the tangent's ``O(h^2)`` (so that the corrector often
converges in one iteration where the tangent predictor needs two).

:func:`tangent_det` also returns the branch-point test ``det([F_z; t^T]) = |t_raw| det([F_z; t_ref^T])``
from the same LU factors (``t_ref = (t_ref.t) t + w``, ``w`` in the row space of ``F_z``,
``t_ref.t = 1/|t_raw|``).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import SingularSystemError
from .linalg import det, lu_det, norm, solve_lu, unit_last


def tangent(J: np.ndarray, t_ref: np.ndarray) -> np.ndarray:
    """Unit null vector of ``J`` (shape (N-1, N)) oriented along ``t_ref``."""
    return tangent_det(J, t_ref)[0]


def tangent_det(J: np.ndarray, t_ref: np.ndarray) -> tuple[np.ndarray, float]:
    """``(t, det([J; t^T]))``: the unit null vector of ``J`` oriented along ``t_ref`` (bordered solve
    ``[J; t_ref^T] t_raw = e_N``, ``t = t_raw/|t_raw|``) and the bordered determinant from the same
    LU factors, ``det([J; t^T]) = |t_raw| det([J; t_ref^T])`` (module docstring).  An exactly singular
    bordered matrix falls back to the SVD null vector (and a separate determinant)."""
    N = J.shape[1]
    A = np.empty((N, N))
    A[:-1] = J
    A[-1] = t_ref
    try:
        t, factors = solve_lu(A, unit_last(N))
        nt = norm(t)
    except np.linalg.LinAlgError:
        nt = math.nan
    if not math.isfinite(nt) or nt == 0.0:
        t = initial_tangent(J, t_ref)
        A[-1] = t
        return t, float(det(A))
    return t / nt, float(lu_det(factors)) * nt


def initial_tangent(J: np.ndarray, ref: np.ndarray | None = None, index: int | None = None, sign: float = 1.0) -> np.ndarray:
    """Null vector of ``J`` from the SVD (smallest right singular vector).

    Orientation: along ``ref`` if given, else ``sign * t[index] > 0`` (``index`` defaults to the last
    unknown, i.e. the free parameter).
    """
    _, sv, Vt = np.linalg.svd(J)
    t = Vt[-1].copy()
    if sv.size and sv[-1] < 1e-13 * max(1.0, sv[0]):
        pass  # rank-deficient F_z: a branch point; the smallest vector is still a valid null vector
    if ref is not None:
        if t @ ref < 0:
            t = -t
        return t
    k = (J.shape[1] - 1) if index is None else index
    if abs(t[k]) < 1e-12:
        # the tangent has no component along the preferred unknown: orient by its largest entry
        k = int(np.argmax(np.abs(t)))
    if sign * t[k] < 0:
        t = -t
    return t


class Extrapolator:
    """The last ``order + 1`` accepted points with their arclengths, and their Lagrange extrapolation
    (module docstring); rows are overwritten cyclically (the sum does not depend on the order).

    The weights are evaluated as ``w_j = P / ((s - s_j) D_j)`` with ``P = prod_m (s - s_m)`` and the
    node denominators ``D_j = prod_{m != j} (s_j - s_m)``.  :meth:`push` only keeps a reference (a run
    that never extrapolates pays nothing more); the rows and the ``D_j`` are brought up to date when
    extrapolating: in ``O(order)`` if one node changed since (``D_j <- D_j (s_j - s_new)/(s_j - s_old)``),
    else afresh in ``O(order^2)``."""

    def __init__(self, order: int, N: int) -> None:
        self.k = order + 1
        self.Z = np.empty((self.k, N))
        self.S = [0.0] * self.k
        self.D = [1.0] * self.k
        self.count = 0
        self._pending: list[tuple[int, np.ndarray, float]] = []   # (row, z, s) not yet in Z / S
        self._valid = False                                         # D matches S

    def push(self, z: np.ndarray, s: float) -> None:
        """Append the accepted point ``z`` (not to be modified afterwards) at arclength ``s``; the
        oldest one is dropped."""
        self._pending.append((self.count % self.k, z, s))
        if len(self._pending) > self.k:
            del self._pending[0]
        self.count += 1

    def transform(self, fn) -> None:
        """Apply ``fn`` to every stored point (a change of the curve's discretisation, see
        :meth:`~.engine.CurveSystem.remap`); the arclengths stay."""
        pending_rows = {r for r, _, _ in self._pending}
        self._pending = [(r, fn(z), s) for r, z, s in self._pending]
        for r in range(min(self.count, self.k)):
            if r not in pending_rows:       # (a pending row's old content is overwritten on sync)
                self.Z[r] = fn(self.Z[r])

    @property
    def ready(self) -> bool:
        """Whether ``order + 1`` points are known."""
        return self.count >= self.k

    def _sync(self) -> None:
        """Pending points into ``Z`` / ``S`` and the denominators ``D`` up to date."""
        k, S, D = self.k, self.S, self.D
        pending = self._pending
        if len(pending) == 1 and self._valid:
            r, z, s = pending[0]
            old = S[r]
            self.Z[r] = z
            S[r] = s
            for j in range(k):
                if j != r:
                    D[j] *= (S[j] - s) / (S[j] - old)
            D[r] = math.prod(s - S[m] for m in range(k) if m != r)
        elif pending or not self._valid:
            for r, z, s in pending:
                self.Z[r] = z
                S[r] = s
            for j in range(k):
                D[j] = math.prod(S[j] - S[m] for m in range(k) if m != j)
        pending.clear()
        self._valid = True

    def __call__(self, s: float) -> np.ndarray:
        """The interpolating polynomial at arclength ``s``."""
        self._sync()
        d = [s - sj for sj in self.S]
        if 0.0 in d:                    # s is a node: that point itself
            return self.Z[d.index(0.0)].copy()
        P = math.prod(d)
        return np.array([P / (dj * Dj) for dj, Dj in zip(d, self.D)]).dot(self.Z)


def predict(z: np.ndarray, t: np.ndarray, h: float) -> np.ndarray:
    """Euler (tangent) predictor ``z + h t``."""
    return z + h * t


def secant(z_prev: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unit secant ``(z - z_prev)/|z - z_prev|``."""
    d = z - z_prev
    n = norm(d)
    if n == 0.0:
        raise SingularSystemError("secant of two identical points")
    return d / n
