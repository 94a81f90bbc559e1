r"""Fold (LP) curve in two parameters by the minimally augmented system (MatCont's ``limitpoint``).

Unknowns ``z = (x, a1, a2)`` (``N = n + 2``):

.. math::  f(x, a) = 0, \quad g(x, a) = 0, \qquad
           \begin{pmatrix} f_x & b \\ c^T & 0 \end{pmatrix}\begin{pmatrix} v \\ g \end{pmatrix}
           = \begin{pmatrix} 0 \\ 1 \end{pmatrix},

``g = 0`` iff ``f_x`` is singular; ``g_z = -w^T (f_x)_z v`` with ``w`` from the transposed system.
The borders ``b, c`` are the left/right singular vectors of the smallest singular value of ``f_x``
at the last accepted point (sign-continuous).  Test functions (with unit null vectors ``v`` (right),
``w`` (left) oriented continuously along the curve):

* CP (cusp):   ``psi_CP = w^T B(v, v)`` (proportional to the fold coefficient ``a``);
* BT:          ``psi_BT = w^T v`` (vanishes when the zero eigenvalue becomes double);
* ZH:          ``prod_{i<j}(l_i + l_j)`` over the eigenvalues without the one nearest 0 (accepted only
  if the vanishing pair is ``+-i omega``, else it is a neutral saddle of the remaining spectrum);
* BP:          ``det [G_z; t^T]`` (branch point of the fold curve itself).

Cost per point: ``D_v [f_x f_a]`` (one-sided, 1 Jacobian) gives the row of ``g`` and
``B(v, v) = (D_v f_x) v`` for CP (:mod:`.base`).  Data of located points (with
``settings.compute_normal_forms``): CP ``a`` (the fold coefficient, ~0) and the cusp coefficient
``c``; BT the coefficients ``a, b`` (:mod:`~.normal_forms_codim2`); ZH ``omega``.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .. import linalg as la
from ..engine import Analysis
from ..events import imaginary_pair, remove_nearest
from ..normal_forms_codim2 import cusp_coefficient
from ..problem import ContinuationProblem
from ..results import Branch
from ..settings import ContinuationSettings
from .base import BORDER_DRIFT, MinimallyAugmentedSystem, retangent
from .drivers import run_directions, start_of, system_factory
from .spectrum import pair_sum_array, spectrum_tests

_EPS = np.finfo(float).eps


class FoldCurveSystem(MinimallyAugmentedSystem):
    """Minimally augmented fold curve (see module docstring)."""

    kind = "LP"
    predictor_order = 6        # extrapolation predictor (engine): the corrector converges in ~1 iteration
    test_kinds = ("CP", "BT", "ZH", "BP")

    def __init__(self, problem, idx, p, settings, x0):
        super().__init__(problem, idx, p, settings)
        A = problem.jac_x(x0, self.split(np.concatenate([x0, p[self.idx]]))[1])
        U, _, Vt = np.linalg.svd(A)
        self.c = Vt[-1].copy()
        self.b = U[:, -1].copy()
        self._e = np.zeros(self.n + 1)
        self._e[-1] = 1.0
        self._gsol = None               # (z bytes, b, M, [v; g]) of the last g(z, A) solve
        self._tpl = None                # bordered-matrix template (borders filled in)

    def _bordered(self, A):
        n = self.n
        tpl = self._tpl
        if tpl is None or tpl[0] is not self.b or tpl[1] is not self.c:
            M = np.zeros((n + 1, n + 1))
            M[:n, n] = self.b
            M[n, :n] = self.c
            tpl = self._tpl = (self.b, self.c, M)
        M = tpl[2].copy()
        M[:n, :n] = A
        return M

    def g(self, z, A=None):
        if A is None:
            x, p = self.split(z)
            A = self.problem.jac_x(x, p)
        M = self._bordered(A)
        sol = la.solve(M, self._e)
        # the analysis of this point (if it becomes one) reuses the matrix and the solution
        self._gsol = (z.tobytes(), self.b, M, sol)
        return sol[self.n:]

    def _vw(self, A):
        """``(v, g, w)``: ``[A b; c^T 0] [v; g] = e_{n+1}`` and the transposed system's ``w``
        (``A v = 0``, ``w^T A = 0`` on the curve)."""
        M = self._bordered(A)
        sol = la.solve(M, self._e)
        return sol[: self.n], sol[self.n:], la.solve(M.T, self._e)[: self.n]

    def _g_and_grad(self, x, p, A, P):
        """``g`` and its gradient ``dg/dz = -w^T (dA/dz) v`` (``v``, ``w`` from the bordered system and
        its transpose): one directional derivative of ``[f_x f_a]`` along ``v`` (2 Jacobian calls)."""
        v, gv, w = self._vw(A)
        DA, DP = self.problem.jac_dir(x, p, v, self.idx, base=(A, P) if self._one_sided else None)
        return gv, self._row(w, DA, DP)

    def _row(self, w, DA, DP):
        n = self.n
        row = np.empty((1, self.N))
        row[0, :n] = w @ DA
        row[0, n:] = w @ DP
        row *= -1.0
        return row

    def _analysis(self, z, J, t, accurate):
        """Row of ``g`` from the directional derivative ``D_v [f_x f_a]`` written into ``J``, and the
        test functions with unit ``v, w`` from the bordered solves: ``CP = w^T B(v, v)`` where
        ``B(v, v) = (D_v f_x) v`` reuses that derivative, ``BT = w^T v``, ZH, BP.  Regular points:
        the one-sided derivative from the known Jacobian (one Jacobian; relative error ~1e-8, a
        sign-reliable CP test, as the cheap l1 of the Hopf curve); ``accurate`` (located points):
        the central one for the row and :meth:`~.problem.ContinuationProblem.B`
        (Richardson-extrapolated) for CP."""
        n = self.n
        x, p = self.split(z)
        A = J[:n, :n].copy()     # contiguous: eigvals, the solves and the products are ~1 us cheaper in all
        gs = self._gsol
        if gs is not None and gs[1] is self.b and gs[0] == z.tobytes():
            # the residual at this point solved the same bordered system (same A, borders)
            M, sol = gs[2], gs[3]
            v, w = sol[:n], la.solve(M.T, self._e)[:n]
        else:
            v, _, w = self._vw(A)
        nv, nw = la.norm(v), la.norm(w)
        if accurate or not self._exact:
            DA, DP = self.problem.jac_dir(x, p, v, self.idx)
            row = self._row(w, DA, DP)
            vn = v / nv
            cp = float(w.dot(self.problem.B(x, p, vn, vn))) / nw
        else:
            # :meth:`~.problem.ContinuationProblem.jac_dir` with ``base``: the one-sided difference
            # ``([f_x f_a](x + h v) - [f_x f_a](x)) / h``, ``h = eps^(1/2) max(1, |x|) / |v|``, projected
            # on w first: ``row = -(w^T [f_x f_a](x + h v) - w^T [f_x f_a](x)) / h``; then
            # ``w^T B(v, v) = w^T (D_v f_x) v = -row_x . v``
            h = _EPS ** 0.5 * max(1.0, la.norm(x)) / nv
            Ap, Pp = self.problem.jacobians(x + h * v, p, self.idx)
            row = np.empty((1, self.N))
            row[0, :n] = w.dot(Ap)
            row[0, n:] = w.dot(Pp)
            row[0] -= w.dot(J[:n])
            row *= -1.0 / h
            cp = -float(row[0, :n].dot(v)) / (nv * nv * nw)
        bp = self._set_rows(J, t, row)          # det [G_z; t^T] with the exact rows and tangent
        wv = float(w.dot(v)) / (nv * nw)
        eig = la.eigvals(A)
        n_un, _, zh = spectrum_tests(eig, (0.0,))      # ZH: the spectrum without the eigenvalue nearest 0
        if not math.isfinite(bp):
            M = np.empty((self.N, self.N))
            M[:-1] = J
            M[-1] = t
            bp = float(la.det(M))
        tests = {"CP": cp, "BT": wv, "ZH": zh, "BP": bp}
        a = 0.5 * cp / wv if abs(wv) > 1e-12 else float("nan")
        return Analysis(eig, n_un, tests, {"a": a}), (v, w, row, nv, nw)

    def test_value(self, kind, z, J, t):
        n = self.n
        A = J[:n, :n].copy()
        if kind == "ZH":
            return pair_sum_array(remove_nearest(la.eigvals(A), [0.0]))
        v, _, w = self._vw(A)
        if kind == "BP":
            # det [G_z; t^T] needs every row exact at z (the locator's Jacobian has chord rows)
            x, p = self.split(z)
            DA, DP = self.problem.jac_dir(x, p, v, self.idx)
            M = np.empty((self.N, self.N))
            M[:-1] = J
            M[n] = self._row(w, DA, DP)[0]
            tt = t.copy()
            retangent(M[:-1], tt)
            M[-1] = tt
            return float(la.det(M))
        vn, wn = v / float(np.sqrt(v @ v)), w / float(np.sqrt(w @ w))
        if kind == "BT":
            return float(wn @ vn)
        x, p = self.split(z)
        return float(wn @ self.problem.B(x, p, vn, vn))

    def accept(self, z, J, t, an):
        """When ``|v|`` or ``|w|`` exceeds ``1.02`` (the borders are ~11 degrees off the null vectors;
        ``c^T v = 1``, ``|c| = 1``), new borders ``c = v/|v|``, ``b = w/|w|`` (sign-continuous); the
        chord row is the analysed row rescaled to them (``v' = v/|v|``, ``w' = w/|w|``, so
        ``dg' = dg / (|v| |w|)`` at the curve point)."""
        data = self._take_pending(z)
        if data is not None:
            v, w, row, nv, nw = data
        else:
            v, _, w = self._vw(J[: self.n, : self.n])
            row = None
            nv, nw = la.norm(v), la.norm(w)
        same = nv < BORDER_DRIFT and nw < BORDER_DRIFT
        if not same:
            self.c, self.b = v / nv, w / nw
            if row is not None:
                row = row / (nv * nw)
                J[self.n:] = row              # same null space: the tangent stays valid
        self._next_step(z, row, same)

    def confirm(self, kind, z, J, t, an):
        if kind == "ZH":
            omega = imaginary_pair(remove_nearest(an.eigenvalues, [0.0]), self.settings.test_tol)
            return (omega is not None), {"omega": omega}, None
        if kind == "BT":
            small = np.sort(np.abs(an.eigenvalues))[:2]
            ok = bool(small[-1] < 1e-4 * (1 + np.max(np.abs(an.eigenvalues))))
            return ok, (self._bt_data(z) if ok else {}), None
        if kind == "CP":
            data = {"a": an.data.get("a", float("nan"))}
            if self.settings.compute_normal_forms:
                try:
                    data["c"] = cusp_coefficient(self.problem, *self.split(z))["c"]
                except (ValueError, np.linalg.LinAlgError):
                    data["c"] = float("nan")     # a borderline point: no coefficient rather than no point
            return True, data, None
        return True, {}, None


def continue_fold_curve(problem: ContinuationProblem, point, free: Sequence[str],
                        settings: ContinuationSettings | None = None, both_directions: bool = False) -> Branch:
    """Fold (LP) curve in the two parameters ``free`` from ``point`` (an LP ``SpecialPoint``, a
    ``BranchPoint`` or an ``(x, p)`` pair near a fold).  Detects CP, BT, ZH (and BP of the curve).

    One direction by default, as MatCont (the first free parameter increasing at the start, or
    decreasing with ``settings.backward``); ``both_directions=True``: both, merged
    (:func:`~.drivers.run_directions`)."""
    settings = settings or ContinuationSettings()
    idx = problem.free_indices(free, 2)
    x0, p0, _ = start_of(problem, point, free)
    z0 = np.concatenate([x0, p0[idx]])
    make = system_factory(problem, idx, p0, z0, lambda p, z: FoldCurveSystem(problem, idx, p, settings, z[: problem.n]))
    return run_directions(make, z0, settings, "LP", both_directions, problem.n)
