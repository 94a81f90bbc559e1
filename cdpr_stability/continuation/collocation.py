r"""The Jacobian of the limit-cycle collocation system in block form, and its condensed bordered solve.

Unknowns ``z = (U_0, ..., U_{M-1}, T, alpha)`` (``M = ntst ncol + 1`` nodes of ``n`` values), equations
(:mod:`.limit_cycles`): ``ncol n`` collocation equations per mesh interval ``j``, which involve only
the ``ncol + 1`` nodes of that interval and ``(T, alpha)``; ``n`` periodicity equations
``U_0 - U_{M-1}``; one phase condition (a full row). A bordered matrix ``K = [F_z; c^T]`` adds one
more full row ``c``.

**Condensation** (the elimination AUTO-07p and MatCont do interval by interval): on interval ``j``
with block ``B_j = [B_L | S_j]`` (``B_L`` the columns of its left node, ``S_j`` the ``ncol n`` square
columns of its interior and right nodes) and columns ``c^T_j``, ``c^alpha_j``,

.. math::  S_j \begin{pmatrix} u^I_j \\ u_{j+1} \end{pmatrix} = r_j - B_L u_j - c^T_j \delta T
           - c^\alpha_j \delta\alpha
           \;\Rightarrow\; \begin{pmatrix} u^I_j \\ u_{j+1} \end{pmatrix} = y_j - W_j
           \begin{pmatrix} u_j \\ \delta T \\ \delta\alpha \end{pmatrix},\quad
           y_j = S_j^{-1} r_j,\; W_j = S_j^{-1} [B_L, c^T_j, c^\alpha_j]

(one batched solve over all intervals). The last ``n`` rows give ``u_{j+1} + W^R_j (u_j, \delta T,
\delta\alpha) = y^R_j`` -- the mesh-point equations; ``G_j = -W^R_j[:, :n]`` is the interval's
transfer matrix (the monodromy matrix is ``G_{ntst-1} ... G_0``). Substituting the interior values
``u^I_j`` into the full rows (phase, border: ``r.z = sum_E r_E z_E + sum_j r^I_j . u^I_j``) leaves
the **reduced system** on the mesh points, ``T`` and ``alpha``: ``(ntst + 1) n + 2`` equations, a
dense LU (84 x 84 for ``n = 2``, ``ntst = 40``, instead of the 324 x 324 of the whole matrix,
~0.05 ms instead of ~1.1 ms here);
the interior values follow by back-substitution. Exact elimination, no approximation: the solution
is that of ``K x = R``.

**Determinant**: ``det K = (-1)^s prod_j det S_j det K_red`` (``K`` left-multiplied block by block
by ``S_j^{-1}``, the interior columns eliminated from the full rows; ``s`` the parity of moving the
interior rows and columns to the front, a constant of the layout).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.linalg import LinAlgError
from scipy.linalg import lapack

_dgesv = lapack.dgesv


@functools.lru_cache(maxsize=32)
def _layout(n: int, ntst: int, ncol: int) -> tuple[np.ndarray, np.ndarray, int]:
    """``(nodes, interior, parity)``: the node indices of each interval ``(ntst, ncol + 1)``, its interior
    ones ``(ntst, ncol - 1)``, and the parity ``s`` of the determinant formula (module docstring)."""
    nodes = np.arange(ntst)[:, None] * ncol + np.arange(ncol + 1)[None, :]
    interior = nodes[:, 1:ncol]
    M = ntst * ncol + 1
    w = ncol * n
    # rows: interval j's first (ncol - 1) n rows are the interior ones
    row_is_I = np.zeros(ntst * w + n + 2, dtype=bool)
    row_is_I[: ntst * w] = (np.arange(ntst * w) % w) < (ncol - 1) * n
    col_is_I = np.zeros(M * n + 2, dtype=bool)
    node_is_I = np.ones(M, dtype=bool)
    node_is_I[::ncol] = False
    col_is_I[: M * n] = np.repeat(node_is_I, n)
    parity = 0
    for mask in (row_is_I, col_is_I):
        before = np.cumsum(~mask) - (~mask)         # non-interior entries before each position
        parity += int(before[mask].sum())
    for a in (nodes, interior):
        a.flags.writeable = False
    return nodes, interior, parity % 2


@functools.lru_cache(maxsize=32)
def _reduced_layout(n: int, ntst: int) -> tuple[np.ndarray, np.ndarray]:
    """``(template, where)`` of the reduced matrix (size ``Nr = (ntst + 1) n + 2``): its constant
    entries (the identity of ``u_{j+1}`` in the mesh-point rows, the periodicity rows) and the flat
    positions ``(ntst, n, n + 2)`` of the entries ``W^R_j`` (columns ``u_j``, ``T``, ``alpha``)."""
    Nr = (ntst + 1) * n + 2
    K = np.zeros((Nr, Nr))
    rows = np.arange(ntst * n)
    K[rows, rows + n] = 1.0
    m = ntst * n
    K[m + np.arange(n), np.arange(n)] = 1.0
    K[m + np.arange(n), ntst * n + np.arange(n)] = -1.0
    r = (np.arange(ntst)[:, None] * n + np.arange(n)[None, :])[:, :, None]        # (ntst, n, 1)
    cols = np.empty((ntst, 1, n + 2), dtype=np.intp)
    cols[:, 0, :n] = np.arange(ntst)[:, None] * n + np.arange(n)[None, :]
    cols[:, 0, n], cols[:, 0, n + 1] = Nr - 2, Nr - 1
    where = r * Nr + cols
    K.flags.writeable = False
    where.flags.writeable = False
    return K, where


class CollocationJacobian:
    """``F_z`` (shape ``(N - 1, N)``) of the collocation system in block form: ``blocks[j]`` the
    ``ncol n x (ncol + 1) n`` collocation block of interval ``j``, ``col_T`` / ``col_alpha`` (shape
    ``(ntst, ncol n)``) its ``T`` and ``alpha`` columns, ``phase`` ``(M, n)`` the phase row (zero in
    ``T``, ``alpha``), the periodicity rows ``[I, 0, ..., 0, -I, 0, 0]``.

    Behaves as the dense matrix where generic code needs one (``np.asarray(J)``, :meth:`dot`,
    :meth:`sum`), and factorises bordered matrices ``[J; c^T]`` by condensation (:meth:`bordered`,
    module docstring). The condensation is computed once per Jacobian and kept (Newton-chord steps
    and several borders reuse it)."""

    __array_priority__ = 1000

    def __init__(self, blocks: np.ndarray, col_T: np.ndarray, col_alpha: np.ndarray, phase: np.ndarray,
                 n: int, ntst: int, ncol: int) -> None:
        self.blocks, self.col_T, self.col_alpha, self.phase = blocks, col_T, col_alpha, phase
        self.n, self.ntst, self.ncol = n, ntst, ncol
        self.M = ntst * ncol + 1
        self.N = self.M * n + 2
        self.shape = (self.N - 1, self.N)
        self._cond = None
        self._red = None

    # ------------------------------------------------------------ as a matrix
    def toarray(self) -> np.ndarray:
        """The dense ``(N - 1) x N`` matrix."""
        n, ntst, ncol, M = self.n, self.ntst, self.ncol, self.M
        w = ncol * n
        J = np.zeros(self.shape)
        rows = np.arange(ntst)[:, None, None] * w + np.arange(w)[None, :, None]
        cols = np.arange(ntst)[:, None, None] * w + np.arange(w + n)[None, None, :]
        J[rows, cols] = self.blocks
        m = ntst * w
        J[:m, -2] = self.col_T.reshape(-1)
        J[:m, -1] = self.col_alpha.reshape(-1)
        J[m: m + n, :n] = np.eye(n)
        J[m: m + n, (M - 1) * n: M * n] = -np.eye(n)
        J[-1, : M * n] = self.phase.reshape(-1)
        return J

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        J = self.toarray()
        return J if dtype is None else J.astype(dtype)

    def dot(self, v: np.ndarray) -> np.ndarray:
        """``F_z v`` for a vector ``v`` (length ``N``), by blocks."""
        v = np.asarray(v, dtype=float)
        if v.ndim != 1:
            return self.toarray() @ v
        n, ntst = self.n, self.ntst
        nodes = _layout(n, ntst, self.ncol)[0]
        U = v[:-2].reshape(self.M, n)
        local = U[nodes].reshape(ntst, -1)
        out = np.empty(self.N - 1)
        m = self.blocks.shape[0] * self.blocks.shape[1]
        out[:m] = (np.matmul(self.blocks, local[:, :, None])[:, :, 0] + self.col_T * v[-2]
                   + self.col_alpha * v[-1]).reshape(-1)
        out[m: m + n] = U[0] - U[-1]
        out[-1] = float(np.sum(self.phase * U))
        return out

    __matmul__ = dot

    def sum(self) -> float:
        """Sum of the entries (a finiteness check: the periodicity rows add up to zero)."""
        return float(self.blocks.sum() + self.col_T.sum() + self.col_alpha.sum() + self.phase.sum())

    # ------------------------------------------------------------ condensation
    def condensation(self) -> tuple[np.ndarray, np.ndarray]:
        """``(W, S_inv)`` of the module docstring, shapes ``(ntst, ncol n, n + 2)`` and ``(ntst, ncol n,
        ncol n)``; :class:`numpy.linalg.LinAlgError` if an interval's ``S_j`` is singular."""
        if self._cond is None:
            n = self.n
            # S_j^{-1} is kept: the right-hand sides of every later solve are transformed by it
            S_inv = np.linalg.inv(self.blocks[:, :, n:])
            ext = np.concatenate([self.blocks[:, :, :n], self.col_T[:, :, None], self.col_alpha[:, :, None]], axis=2)
            self._cond = (np.matmul(S_inv, ext), S_inv)
        return self._cond

    def transfer_matrices(self) -> np.ndarray:
        """``G_j`` (shape ``(ntst, n, n)``): ``u_{j+1} = G_j u_j`` for the linearised collocation
        equations at fixed ``T``, ``alpha`` (the interval's monodromy factor)."""
        W = self.condensation()[0]
        return -W[:, -self.n:, : self.n]

    def _interior_part(self, r: np.ndarray) -> np.ndarray:
        """The entries of a full row ``r`` (length ``N``) on each interval's interior unknowns,
        ``(ntst, (ncol - 1) n)``."""
        # node j ncol + k of interval j is row (j, k) of the first M - 1 nodes seen as (ntst, ncol, n)
        return r[: -2 - self.n].reshape(self.ntst, self.ncol, self.n)[:, 1:].reshape(self.ntst, -1)

    def _condensed_row(self, r: np.ndarray, rI: np.ndarray) -> np.ndarray:
        """A full row ``r`` (length ``N``, interior part ``rI``) with the interior unknowns substituted:
        its reduced row on ``(mesh points, T, alpha)`` (its constant part goes with the right-hand side)."""
        n, ntst, ncol = self.n, self.ntst, self.ncol
        W = self.condensation()[0]
        C = np.matmul(rI[:, None, :], W[:, : (ncol - 1) * n, :])[:, 0, :]     # (ntst, n + 2)
        out = np.empty((ntst + 1) * n + 2)
        nodes_part = out[:-2].reshape(ntst + 1, n)
        nodes_part[:] = r[:-2].reshape(self.M, n)[::ncol]
        nodes_part[:-1] -= C[:, :n]
        out[-2] = r[-2] - C[:, n].sum()
        out[-1] = r[-1] - C[:, n + 1].sum()
        return out

    def _reduced_base(self) -> np.ndarray:
        """The reduced matrix without its border row (module docstring), cached."""
        if self._red is not None:
            return self._red
        n, ntst = self.n, self.ntst
        template, where = _reduced_layout(n, ntst)
        K = template.copy()
        W = self.condensation()[0]
        # u_{j+1} + W^R_j (u_j, dT, dalpha) = y^R_j
        K.flat[where] = W[:, -n:, :]
        phase_full = np.zeros(self.N)
        phase_full[:-2] = self.phase.reshape(-1)
        self._phase_I = self._interior_part(phase_full)
        K[ntst * n + n] = self._condensed_row(phase_full, self._phase_I)
        self._red = K
        return K

    def bordered(self, c: np.ndarray) -> "CondensedBordered":
        """The factorisation of ``[J; c^T]`` (``N x N``) for :meth:`CondensedBordered.solve`;
        :class:`numpy.linalg.LinAlgError` if it is singular."""
        c = np.asarray(c, dtype=float)
        K = self._reduced_base().copy()
        cI = self._interior_part(c)
        K[-1] = self._condensed_row(c, cI)
        return CondensedBordered(self, np.vstack([self._phase_I.reshape(-1), cI.reshape(-1)]), K)


class CondensedBordered:
    """``[J; c^T]`` for a :class:`CollocationJacobian` ``J``, solved by condensation (module docstring):
    ``full_I`` the interior parts of its two full rows (phase, border), ``K`` the reduced matrix."""

    def __init__(self, J: CollocationJacobian, full_I: np.ndarray, K: np.ndarray) -> None:
        self.J, self.full_I, self.K = J, full_I, K
        self._lu = None

    def solve(self, R: np.ndarray) -> np.ndarray:
        """``X`` with ``[J; c^T] X = R`` (``R`` of shape ``(N,)`` or ``(N, k)``)."""
        R = np.asarray(R, dtype=float)
        vec = R.ndim == 1
        R2 = R[:, None] if vec else R
        J = self.J
        n, ntst, ncol = J.n, J.ntst, J.ncol
        W, S_inv = J.condensation()
        k = R2.shape[1]
        w = ncol * n
        m = ntst * w
        r = (ncol - 1) * n
        Y = np.matmul(S_inv, R2[:m].reshape(ntst, w, k))               # y_j = S_j^{-1} r_j
        rr = np.empty(((ntst + 1) * n + 2, k))
        rr[: ntst * n] = Y[:, -n:, :].reshape(-1, k)
        rr[ntst * n: (ntst + 1) * n] = R2[m: m + n]
        YI = Y[:, :r, :]
        rr[-2:] = R2[-2:] - self.full_I @ YI.reshape(-1, k)
        # ?gesv on every solve, not ?getrf once and ?getrs: OpenBLAS threads ?getrs at any size, which
        # costs milliseconds on a loaded machine instead of microseconds
        lu, piv, xE, info = _dgesv(self.K, rr)
        if info > 0:
            raise LinAlgError("Singular matrix")
        self._lu = (lu, piv)
        X = np.empty((J.N, k))
        mesh = xE[:-2].reshape(ntst + 1, n, k)
        # interior values: y_j - W_j (u_j, dT, dalpha)
        ext = np.empty((ntst, n + 2, k))
        ext[:, :n] = mesh[:-1]
        ext[:, n] = xE[-2]
        ext[:, n + 1] = xE[-1]
        inner = YI - np.matmul(W[:, :r, :], ext)
        XU = X[: -2 - n].reshape(ntst, ncol, n, k)      # the nodes of each interval but its last
        XU[:, 0] = mesh[:-1]
        XU[:, 1:] = inner.reshape(ntst, ncol - 1, n, k)
        X[-2 - n: -2] = mesh[-1]
        X[-2:] = xE[-2:]
        return X[:, 0] if vec else X

    def det(self) -> float:
        """``det [J; c^T]`` (module docstring); +-inf where it overflows (fine meshes)."""
        J = self.J
        if self._lu is None:
            self.solve(np.zeros(J.N))
        lu, piv = self._lu
        d = np.diagonal(lu)
        swaps = int(np.count_nonzero(piv != np.arange(piv.size)))
        s, ld = np.linalg.slogdet(J.blocks[:, :, J.n:])
        sign = (-1.0) ** (swaps + _layout(J.n, J.ntst, J.ncol)[2]) * float(np.prod(np.sign(d))) * float(np.prod(s))
        with np.errstate(divide="ignore"):
            total = float(np.sum(np.log(np.abs(d)))) + float(ld.sum())
        return sign * math.exp(total) if total < 709.0 else sign * math.inf


__all__ = ("CollocationJacobian", "CondensedBordered")
