r"""The minimally augmented system shared by the fold and Hopf curves (Govaerts, *Numerical
Methods for Bifurcations of Dynamical Equilibria*, SIAM 2000): unknowns ``z = (x, a1, a2, e)``
(``e``: extra unknowns, ``kappa`` for the Hopf curve), residual

.. math::  F(z) = \begin{pmatrix} f(x, a) \\ g(z) \end{pmatrix}, \qquad
           F_z = \begin{pmatrix} f_x & f_a & 0 \\ g_x & g_a & g_e \end{pmatrix},

where ``g`` is the bordered-system test function of the curve (:mod:`.fold`, :mod:`.hopf`).
Jacobians: ``[f_x f_a]`` from the problem (analytic / complex step), the rows of ``g`` analytically
from the bordered solutions and directional derivatives of ``[f_x f_a]``
(:meth:`~.problem.ContinuationProblem.jac_dir`: central differences, or one-sided ones from the known
Jacobian with ``settings.one_sided_gradients``).  The Newton-chord iterations of the event location
refresh only the ``f`` rows (:meth:`MinimallyAugmentedSystem.partial_jacobian`).

**Cost per point.**  The analysis of an accepted point computes the directional derivatives once
and uses them twice: for the exact rows of ``g`` (written into the tracer's Jacobian, tangent
recomputed) and for the test functions.  The corrector then runs Newton-chord on those rows,
extrapolated along the secant of the last two points (:class:`MinimallyAugmentedSystem`); the f rows
and the residual are exact at every iterate, so the tolerances mean what they mean with exact rows.
With the engine's extrapolation predictor (``predictor_order``) a step typically costs two residual
evaluations (one Jacobian each) plus the analysis.  Located points use the exact rows.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .. import linalg as la
from ..engine import CurveSystem
from ..normal_forms_codim2 import bogdanov_takens_coefficients
from ..problem import ContinuationProblem
from ..settings import ContinuationSettings

_EPS = np.finfo(float).eps
BORDER_DRIFT = 1.02     # borders are renewed when a bordered null vector is this much longer than 1


def retangent(J: np.ndarray, t: np.ndarray, want_det: bool = True) -> float:
    """``t <- null vector of J`` oriented along ``t`` (the bordered solve of :func:`~.predictor.tangent`),
    in place; returns ``det([J; t_new^T]) = |t_raw| det([J; t_old^T])`` from the same LU factors
    (:func:`~.predictor.tangent_det`; NaN when the bordered matrix is singular, ``t`` then unchanged).
    Without ``want_det`` the determinant is not formed (the return value is then 1.0 or NaN)."""
    N = t.size
    M = np.empty((N, N))
    M[:-1] = J
    M[-1] = t
    try:
        tn, fac = la.solve_lu(M, la.unit_last(N))
    except np.linalg.LinAlgError:
        return float("nan")
    nt = la.norm(tn)
    if not (math.isfinite(nt) and nt > 0.0):
        return float("nan")
    np.divide(tn, nt, out=t)
    return float(la.lu_det(fac)) * nt if want_det else 1.0


class MinimallyAugmentedSystem(CurveSystem):
    """Common part of the fold and Hopf curves: residual, analytic Jacobian rows and **Newton-chord**.

    The rows of ``g`` need directional derivatives of ``[f_x f_a]`` (second derivatives of f),
    several Jacobian evaluations each time; the rows of ``f`` only need the Jacobian that ``g``
    needs anyway.  So, once the curve tracer has accepted a point (:meth:`accept`), the rows of ``g``
    computed exactly by the analysis of that point are reused by :meth:`residual_jacobian` for the
    next step's corrector (the ``f`` rows and the residual stay exact at every iterate: the
    converged point satisfies the same tolerances; only the convergence rate depends on the rows).
    Whenever ``|F|`` does not drop by 4x from one call to the next (slow contraction, or a retried
    step with a new prediction) and is above ``fun_tol``, the rows are recomputed at that iterate and
    the chord continues from there.  Systems that have not accepted a point (start-point
    correction, the domain code's Newton solves) always get exact rows."""

    n_extra = 0   # extra unknowns after (x, a1, a2)
    # the engine's chord start: the first corrector iteration with the last point's (analysed)
    # Jacobian; the residual there costs the same Jacobian of f (g needs f_x), but no rows are built
    chord_start = True
    # converged when the Newton correction at an iterate is below var_tol (engine): saves the
    # third residual + Jacobian of a step whose prediction was off by more than var_tol
    posterior_convergence = True

    def __init__(self, problem: ContinuationProblem, idx: Sequence[int], p: np.ndarray,
                 settings: ContinuationSettings) -> None:
        self.problem = problem
        self.idx = list(idx)
        self.p = np.asarray(p, dtype=float).copy()
        self.n = problem.n
        self.N = self.n + 2 + self.n_extra
        self.free = tuple(problem.param_names[i] for i in self.idx)
        self.param_names = problem.param_names
        self.settings = settings
        self._one_sided = bool(getattr(settings, "one_sided_gradients", False))
        # Jacobians exact to rounding (analytic or complex step): second derivatives by differences of them
        self._exact = bool(problem._exact_jacobians())
        self._hist: list = []                         # (z, rows of every g entry) at the last accepted points
        self._chord = False                           # Newton-chord rows in residual_jacobian
        self._prev_fn: float | None = None           # |F| at the previous residual_jacobian call
        self._pending = None                          # analysis data of the point about to be accepted
        self._last = None                             # (z bytes, f, A, f_a or None, g) of the last residual() call
        self._fresh_step = False                      # exact rows until the next accept
        self._post = False                            # the step's point is analysed (event location)
        self._z_acc = None                            # the last accepted point
        self._d_prev: float | None = None             # |z - z_acc| at the previous call
        self._skip = 0                                # steps left without chord rows
        self._backoff = 2

    def split(self, z):
        p = self.p.copy()
        i0, i1 = self.idx
        n = self.n
        if i1 == i0 + 1:
            p[i0: i0 + 2] = z[n: n + 2]         # a slice: cheaper than the fancy assignment
        else:
            p[i0], p[i1] = z[n], z[n + 1]
        return z[:n], p

    def free_values(self, z):
        return z[self.n: self.n + 2]

    def g(self, z, A=None) -> np.ndarray:
        raise NotImplementedError

    def residual(self, z):
        x, p = self.split(z)
        # f_a too when it is cheap (analytic): the corrector asks for the Jacobian here next
        idx = self.idx if self.problem._jac_p is not None else ()
        f, A, P = self.problem.f_and_jacobians(x, p, idx)
        gv = self.g(z, A)
        self._last = (z.tobytes(), f, A, P if idx else None, gv)
        return np.concatenate([f, gv])

    def _g_grad_fd(self, z) -> np.ndarray:
        """Rows of ``g`` by central differences (reference for the analytic gradients; not used)."""
        N = self.N
        cols = []
        for k in range(N):
            h = 1e-6 * max(1.0, abs(z[k]))
            e = np.zeros(N)
            e[k] = h
            cols.append((self.g(z + e) - self.g(z - e)) / (2 * h))
        return np.array(cols).T

    def residual_jacobian(self, z):
        """``(F(z), F_z(z))``; the rows of ``g`` exact, or the chord rows (class docstring)."""
        x, p = self.split(z)
        n = self.n
        last = self._last
        gv = None
        if last is not None and last[3] is not None and last[0] == z.tobytes():
            # the corrector's convergence check evaluated the residual here just before
            f, A, P, gv = last[1], last[2], last[3], last[4]
        else:
            f, A, P = self.problem.f_and_jacobians(x, p, self.idx)
        J = np.zeros((self.N - 1, self.N)) if self.n_extra else np.empty((self.N - 1, self.N))
        J[:n, :n] = A
        J[:n, n: n + 2] = P
        if not self._chord or self._fresh_step:
            gv, J[n:] = self._g_and_grad(x, p, A, P)
            return np.concatenate((f, gv)), J
        F = np.concatenate((f, self.g(z, A) if gv is None else gv))
        if self._post:
            # event location after the step converged: the analysis refreshes the located point
            J[n:] = self._chord_at(z)
            return F, J
        fn = la.norm(F)
        dz = z - self._z_acc
        d = la.norm(dz)
        prev, d_prev = self._prev_fn, self._d_prev
        self._prev_fn, self._d_prev = fn, d
        if prev is not None and (abs(d - d_prev) > 0.25 * d_prev or (fn > 0.25 * prev and fn > self.settings.fun_tol)):
            # a new corrector run since the accepted point (a retried step, or a located point), or
            # the stale rows do not contract: exact rows for the rest of this step, so that the
            # converged point's Jacobian and tangent are exact too
            self._fresh_step = True
            F[n:], J[n:] = self._g_and_grad(x, p, A, P)
            return F, J
        self._chord_at(z, out=J[n:], dz=dz)
        return F, J

    def _chord_at(self, z: np.ndarray, out: np.ndarray | None = None, dz: np.ndarray | None = None) -> np.ndarray:
        """Rows of the ``g`` entries in use at ``z`` by linear extrapolation along the secant through
        the last two accepted points (``r_1 + theta (r_1 - r_0)``,
        ``theta = (z - z_1).(z_1 - z_0)/|z_1 - z_0|^2``; error ``O(h^2)`` instead of the ``O(h)`` of
        the last point's rows).  ``out``: written there; ``dz = z - z_1`` if known."""
        z1, R1, dR, dl = self._chord_base
        if dR is None:
            if out is None:
                return R1
            out[...] = R1
            return out
        theta = float((z - z1 if dz is None else dz).dot(dl))
        if out is None:
            return R1 + theta * dR
        np.multiply(dR, theta, out=out)
        out += R1
        return out

    def _pick(self, rows_all: np.ndarray) -> np.ndarray:
        """The rows of the ``g`` entries in use among ``rows_all``."""
        return rows_all

    def _next_step(self, z: np.ndarray, rows: np.ndarray | None, same_basis: bool) -> None:
        """Chord state for the next step (from :meth:`accept`): ``rows`` (every ``g`` entry) at the
        accepted point ``z``, ``same_basis``: the borders did not change since the previous accepted
        point (else the history restarts).  After a step that needed exact rows, the next few
        steps start with exact ones (a curve whose rows vary fast, e.g. near a degenerate point),
        doubling that count each time it recurs."""
        self._last = None
        self._prev_fn = self._d_prev = None
        self._post = False
        zc = self._z_acc = z.copy()             # (read only from here on: shared with the history)
        if self._fresh_step:
            self._fresh_step = False
            self._skip = self._backoff
            self._backoff = min(2 * self._backoff, 64)
        elif self._skip == 0:
            self._backoff = max(self._backoff // 2, 2)
        if rows is None:
            self._hist = []
        else:
            if not same_basis:
                self._hist = []
            self._hist = self._hist[-1:] + [(zc, rows)]
        self._chord = bool(self._hist) and self._skip == 0
        if self._hist:
            z1, r1 = self._hist[-1]
            if len(self._hist) < 2:
                self._chord_base = (z1, self._pick(r1), None, None)
            else:
                z0, r0 = self._hist[0]
                dl = z1 - z0
                R1 = self._pick(r1)
                self._chord_base = (z1, R1, R1 - self._pick(r0), dl * (1.0 / float(dl.dot(dl))))
        if self._skip > 0:
            self._skip -= 1

    def _g_and_grad(self, x, p, A, P) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def partial_jacobian(self, z, J):
        """Residual and ``J`` with the rows of ``f`` refreshed at ``z`` (one Jacobian of the problem,
        no directional derivatives); the rows of ``g`` are those of ``J``."""
        x, p = self.split(z)
        f, A, P = self.problem.f_and_jacobians(x, p, self.idx)
        n = self.n
        F = np.empty(self.N - 1)
        F[:n] = f
        F[n:] = self.g(z, A)
        Jn = J.copy()
        Jn[:n, :n] = A
        Jn[:n, n: n + 2] = P
        return F, Jn

    def _set_rows(self, J: np.ndarray, t: np.ndarray, rows: np.ndarray, want_det: bool = True) -> float:
        """Exact rows of ``g`` into the tracer's Jacobian (its corrector may have used chord rows) and
        the tangent recomputed from it, in place: both serve the next prediction and the event
        location as the Jacobian / tangent at this point.  Returns ``det([J; t^T])`` (:func:`retangent`)."""
        J[self.n:] = rows
        return retangent(J, t, want_det)

    def _jac_dirs(self, x, p, U: np.ndarray, A0: np.ndarray, P0: np.ndarray, second: bool):
        """Directional derivatives ``D_u [f_x f_a]`` along the columns ``u`` of ``U``, stacked as
        ``D[k] = [D_u f_x, D_u f_a]`` (``k x n x (n+2)``), and with ``second`` also the second
        differences ``sum_u D_uu f_x = sum_u c_u S_u - 2 (sum_u c_u) A0`` as the list of
        ``(c_u, S_u)``, ``S_u = f_x(x + h_u u) + f_x(x - h_u u)``, ``c_u = 1/h_u^2`` (the caller
        projects ``S_u`` before the cancelling subtraction); else ``None``.

        ``second``: central first and second differences from ``f_x(x +- h u)`` with
        ``h = eps^(1/4) max(1, |x|^(1/2)) / |u|`` (relative error ~1e-8 for both, as
        :meth:`~.problem.ContinuationProblem.dA_fast`; 2 Jacobians per direction).  Otherwise
        :meth:`~.problem.ContinuationProblem.jac_dir` (one-sided from ``(A0, P0)`` with
        ``settings.one_sided_gradients``: 1 Jacobian per direction)."""
        pb, idx, n = self.problem, self.idx, self.n
        K = U.shape[1]
        D = np.empty((K, n, n + 2))
        if not second:
            base = (A0, P0) if self._one_sided else None
            for k in range(K):
                D[k, :, :n], D[k, :, n:] = pb.jac_dir(x, p, U[:, k], idx, base=base)
            return D, None
        sums = []
        hx = _EPS ** 0.25 * max(1.0, math.sqrt(la.norm(x)))
        hs = [hx / math.hypot(*u) for u in U.T.tolist()]
        HU = (U * hs).T                     # rows h_u u
        Xp, Xm = x + HU, x - HU
        for k, h in enumerate(hs):
            Ap, Pp = pb.jacobians(Xp[k], p, idx)
            Am, Pm = pb.jacobians(Xm[k], p, idx)
            Dk = D[k]
            np.subtract(Ap, Am, out=Dk[:, :n])
            np.subtract(Pp, Pm, out=Dk[:, n:])
            Dk *= 0.5 / h
            sums.append((1.0 / (h * h), Ap + Am))
        return D, sums

    def test_needs_full_jacobian(self, kind):
        # every test function uses f_x only; the BP test of the fold curve computes its exact rows itself
        return False

    def analyse(self, z, J, t):
        """Eigenvalues and test functions by the cheap forms (e.g. the sign-reliable ``l1`` of the GH
        test; located points: :meth:`analyse_special`); the analysis data are kept for :meth:`accept`."""
        an, data = self._analysis(z, J, t, False)
        self._pending = (z.tobytes(), data)
        self._post = True
        return an

    def analyse_special(self, z, J, t):
        return self._analysis(z, J, t, True)[0]

    def _bt_data(self, z: np.ndarray) -> dict:
        """Normal-form coefficients ``a, b`` at a located BT point (:func:`~.normal_forms_codim2.bogdanov_takens_coefficients`;
        NaN where the Jordan chain cannot be formed), when ``compute_normal_forms``."""
        if not self.settings.compute_normal_forms:
            return {}
        try:
            nf = bogdanov_takens_coefficients(self.problem, *self.split(z))
            return {"a": nf["a"], "b": nf["b"]}
        except (ValueError, np.linalg.LinAlgError):
            return {"a": float("nan"), "b": float("nan")}

    def _take_pending(self, z: np.ndarray):
        """The analysis data of ``z`` if it is the point analysed last, else ``None``; consumed either way."""
        pend, self._pending = self._pending, None
        return pend[1] if pend is not None and pend[0] == z.tobytes() else None
