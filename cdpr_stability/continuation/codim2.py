r"""Two-parameter continuation of fold (LP) and Hopf (H) curves by minimally augmented systems
(Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria*, SIAM 2000; MatCont's
``limitpoint`` and ``hopf`` curves).

**Fold curve**, unknowns ``z = (x, a1, a2)`` (``N = n + 2``):

.. math::  f(x, a) = 0, \quad g(x, a) = 0, \qquad
           \begin{pmatrix} f_x & b \\ c^T & 0 \end{pmatrix}\begin{pmatrix} v \\ g \end{pmatrix}
           = \begin{pmatrix} 0 \\ 1 \end{pmatrix},

``g = 0`` iff ``f_x`` is singular.  The borders ``b, c`` are the left/right singular vectors of the
smallest singular value of ``f_x`` at the last accepted point (sign-continuous).  Test functions
(with unit null vectors ``v`` (right), ``w`` (left) oriented continuously along the curve):

* CP (cusp):   ``psi_CP = w^T B(v, v)`` (proportional to the fold coefficient ``a``);
* BT:          ``psi_BT = w^T v`` (vanishes when the zero eigenvalue becomes double);
* ZH:          ``prod_{i<j}(l_i + l_j)`` over the eigenvalues without the one nearest 0 (accepted only
  if the vanishing pair is ``+-i omega``, else it is a neutral saddle of the remaining spectrum);
* BP:          ``det [G_z; t^T]`` (branch point of the fold curve itself).

**Hopf curve**, unknowns ``z = (x, a1, a2, kappa)`` with ``kappa = omega^2`` (``N = n + 3``):

.. math::  f(x, a) = 0, \quad g_{i_1 j_1} = g_{i_2 j_2} = 0, \qquad
           \begin{pmatrix} f_x^2 + \kappa I & B \\ C^T & 0 \end{pmatrix}
           \begin{pmatrix} V \\ G \end{pmatrix} = \begin{pmatrix} 0 \\ I_2 \end{pmatrix},

``f_x^2 + kappa I`` has rank ``n - 2`` iff ``f_x`` has eigenvalues ``+-i sqrt(kappa)`` (Hopf,
``kappa > 0``) or ``+-sqrt(-kappa)`` (neutral saddle, ``kappa < 0``), so the curve passes smoothly
through a BT point (``kappa = 0``) onto the neutral-saddle curve.  The borders ``B, C`` (``n x 2``)
span the left/right singular subspaces of the two smallest singular values (rotated continuously,
orthogonal Procrustes); the two entries of the 2x2 ``G`` giving the best-conditioned Jacobian are
re-chosen every 10 points (two entries of one column when their conditioning is within 2x of the best:
they cost half the directional derivatives).  Test functions:

* BT:  ``kappa``;
* ZH:  product of the eigenvalues other than the Hopf pair (a real eigenvalue crosses 0);
* HH:  ``prod_{i<j}(l_i + l_j)`` over the other eigenvalues (accepted only for a second pair ``+-i omega2``);
* GH:  ``l1`` (first Lyapunov coefficient, :func:`~.normal_forms.first_lyapunov`), for ``kappa > 0``.

Jacobians: ``[f_x f_a]`` from the problem (analytic / complex step), the rows of ``g`` analytically
from the bordered solutions and directional derivatives of ``[f_x f_a]``
(:meth:`~.problem.ContinuationProblem.jac_dir`: central differences, or one-sided ones from the known
Jacobian with ``settings.one_sided_gradients``).  The Newton-chord iterations of the event location
refresh only the ``f`` rows (:meth:`partial_jacobian`).

**Cost per point.**  The analysis of an accepted point computes the directional derivatives once
and uses them twice: for the exact rows of ``g`` (written into the tracer's Jacobian, tangent
recomputed) and for the test functions -- fold: ``D_v [f_x f_a]`` (one-sided, 1 Jacobian) gives
the row and ``B(v, v) = (D_v f_x) v`` for CP; Hopf: central differences along ``Re q, Im q`` (4
Jacobians; ``q, p`` from the bordered ``V, W``) give all four rows of ``G`` (``V`` and ``A V`` lie
in ``span(Re q, Im q)``) and the cheap ``l1``.  The corrector then runs Newton-chord on those rows,
extrapolated along the secant of the last two points (:class:`_Codim2`); the f rows and the
residual are exact at every iterate, so the tolerances mean what they mean with exact rows.  With
the engine's extrapolation predictor (``predictor_order``) a step typically costs two residual
evaluations (one Jacobian each) plus the analysis.  Located points use the exact rows and the
accurate ``l1`` / ``B``.
Both curves are continued in both directions from the start point and merged (the backward run is
skipped when the forward one closed the curve).  Closed curves are detected by the engine.

**Data of located points** (with ``settings.compute_normal_forms``): CP ``a`` (the fold coefficient,
~0) and the cusp coefficient ``c``; BT the coefficients ``a, b`` of
``w0' = w1, w1' = beta1 + beta2 w0 + a w0^2 + b w0 w1`` (:mod:`.normal_forms_codim2`, MatCont's
``nf_CP`` / ``nf_BT`` normalisations); ZH ``omega``; HH ``omega1, omega2``; GH ``omega, l1``.
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Sequence

import numpy as np

from . import linalg as la
from .corrector import gauss_newton
from .engine import Analysis, CurveSystem, CurveTracer, merge_directions
from .errors import NoConvergenceError, ProblemDefinitionError
from .events import closest_pair, imaginary_pair, n_unstable, remove_nearest
from .normal_forms import first_lyapunov, lyapunov_products, lyapunov_real
from .normal_forms_codim2 import bogdanov_takens_coefficients, cusp_coefficient
from .predictor import initial_tangent
from .problem import ContinuationProblem
from .results import Branch, BranchPoint, SpecialPoint
from .settings import ContinuationSettings

_EPS = np.finfo(float).eps
_BORDER_DRIFT = 1.02     # borders are renewed when a bordered null vector is this much longer than 1
_TRIU: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _spectrum_tests(eig: np.ndarray, targets: Sequence[complex]) -> tuple[int, float, float]:
    """``(n_unstable(eig), prod_l l/(1 + |l|), pair_sum_test)`` with the last two over ``eig``
    without the entries nearest to ``targets`` (each removed once; :func:`~.events.remove_nearest`),
    on Python complex numbers (a handful of eigenvalues: cheaper than a dozen tiny-array ops)."""
    ev = eig.tolist()
    if not ev:
        return 0, 1.0, 1.0
    mag = [abs(lam) for lam in ev]
    thr = 1e-11 * (1.0 + max(mag))
    n_un = 0
    for lam in ev:
        if lam.real > thr:
            n_un += 1
    rest = list(zip(ev, mag))
    for tg in targets:
        if rest:
            dist = [abs(lam - tg) for lam, _ in rest]
            del rest[dist.index(min(dist))]         # the first of the nearest, as min() would pick
    prod1 = 1.0
    prod2 = 1.0
    for a, (li, ai) in enumerate(rest):
        mi = 1.0 + ai
        prod1 *= li / mi
        for lj, aj in rest[a + 1:]:
            prod2 *= (li + lj) / (mi + aj)
    return n_un, float(complex(prod1).real), float(complex(prod2).real)


def _pair_sum(eig: np.ndarray) -> float:
    """``prod_{i<j} (l_i + l_j)/(1 + |l_i| + |l_j|)`` (:func:`~.events.pair_sum_test`, with the index
    pairs cached per size: ``np.triu_indices`` costs more than the product itself)."""
    n = eig.size
    if n < 2:
        return 1.0
    ij = _TRIU.get(n)
    if ij is None:
        ij = _TRIU[n] = np.triu_indices(n, 1)
    i, j = ij
    a = np.abs(eig)
    return float(np.prod((eig[i] + eig[j]) / (1.0 + a[i] + a[j])).real)


def _qr2(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thin QR of an ``n x 2`` matrix by Gram-Schmidt: ``V = Q R``, ``Q^T Q = I``, ``R`` upper triangular."""
    v0, v1 = V[:, 0], V[:, 1]
    r00 = float(np.sqrt(v0 @ v0))
    q0 = v0 / r00
    r01 = float(q0 @ v1)
    u = v1 - r01 * q0
    r11 = float(np.sqrt(u @ u))
    Q = np.empty_like(V)
    Q[:, 0] = q0
    Q[:, 1] = u / r11
    return Q, np.array([[r00, r01], [0.0, r11]])


def _inv2(R: np.ndarray) -> np.ndarray:
    """Inverse of a 2x2 matrix (adjugate / determinant)."""
    a, b, c, d = R[0, 0], R[0, 1], R[1, 0], R[1, 1]
    det = a * d - b * c
    return np.array([[d, -b], [-c, a]]) / det


def _hopf_transforms(K: list, Lt: list, gV: list, WtV: list) -> tuple[list, list] | None:
    r"""The real 2x2 ``(T_q, T_p)`` (nested lists) with ``q = V (T_q[:, 0] + i T_q[:, 1])`` and
    ``p = W (T_p[:, 0] + i T_p[:, 1])`` of :meth:`HopfCurveSystem._hopf_vectors`, from 2x2 Python
    floats only: ``K = C^T A V``, ``Lt = L^T = W^T A B``, the Gram matrices ``gV = V^T V`` and
    ``WtV = W^T V``.  ``K xi = lambda xi`` (``Im lambda > 0``), ``L eta = conj(lambda) eta``; the
    normalisations ``<q, q> = xi^H gV xi = 1``, ``q^T q = xi^T gV xi`` real positive (``Re q _|_ Im q``),
    ``<p, q> = eta^H WtV xi = 1``.  ``None`` if ``K`` or ``L`` has real eigenvalues (not a Hopf point)."""
    (k00, k01), (k10, k11) = K
    tr, det = k00 + k11, k00 * k11 - k01 * k10
    disc = 0.25 * tr * tr - det
    (l00, l10), (l01, l11) = Lt
    trL, detL = l00 + l11, l00 * l11 - l01 * l10
    discL = 0.25 * trL * trL - detL
    if not (disc < 0 and discL < 0):
        return None
    lam = complex(0.5 * tr, math.sqrt(-disc))
    a0, a1, b0, b1 = k01, lam - k00, lam - k11, k10     # eigenvector: a column of adj(K - lam I)
    x0, x1 = (a0, a1) if abs(a0) + abs(a1) >= abs(b0) + abs(b1) else (b0, b1)
    (g00, g01), (_, g11) = gV
    qq = g00 * x0 * x0 + 2.0 * g01 * x0 * x1 + g11 * x1 * x1            # q^T q (|r|^2 - |s|^2 + 2i r.s)
    nq2 = (g00 * abs(x0) ** 2 + g11 * abs(x1) ** 2
           + 2.0 * g01 * (x0.conjugate() * x1).real)                   # <q, q>
    rot = (abs(qq) / qq) ** 0.5 if qq != 0 else 1.0
    c = rot / math.sqrt(nq2)
    x0, x1 = x0 * c, x1 * c                     # q = V (x0, x1)
    mu = complex(0.5 * trL, -math.sqrt(-discL))
    a0, a1, b0, b1 = l01, mu - l00, mu - l11, l10
    e0, e1 = (a0, a1) if abs(a0) + abs(a1) >= abs(b0) + abs(b1) else (b0, b1)
    (m00, m01), (m10, m11) = WtV
    sc = (e0.conjugate() * (m00 * x0 + m01 * x1) + e1.conjugate() * (m10 * x0 + m11 * x1))  # <p, q>
    if sc == 0:
        return None
    sc = sc.conjugate()
    e0, e1 = e0 / sc, e1 / sc
    return [[x0.real, x0.imag], [x1.real, x1.imag]], [[e0.real, e0.imag], [e1.real, e1.imag]]


def _retangent(J: np.ndarray, t: np.ndarray, want_det: bool = True) -> float:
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


class _Codim2(CurveSystem):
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
        location as the Jacobian / tangent at this point.  Returns ``det([J; t^T])`` (:func:`_retangent`)."""
        J[self.n:] = rows
        return _retangent(J, t, want_det)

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


class FoldCurveSystem(_Codim2):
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
        n_un, _, zh = _spectrum_tests(eig, (0.0,))      # ZH: the spectrum without the eigenvalue nearest 0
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
            return _pair_sum(remove_nearest(la.eigvals(A), [0.0]))
        v, _, w = self._vw(A)
        if kind == "BP":
            # det [G_z; t^T] needs every row exact at z (the locator's Jacobian has chord rows)
            x, p = self.split(z)
            DA, DP = self.problem.jac_dir(x, p, v, self.idx)
            M = np.empty((self.N, self.N))
            M[:-1] = J
            M[n] = self._row(w, DA, DP)[0]
            tt = t.copy()
            _retangent(M[:-1], tt)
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
        same = nv < _BORDER_DRIFT and nw < _BORDER_DRIFT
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


class HopfCurveSystem(_Codim2):
    """Minimally augmented Hopf curve with ``kappa = omega^2`` (see module docstring)."""

    kind = "H"
    predictor_order = 5
    n_extra = 1
    test_kinds = ("BT", "ZH", "HH", "GH")

    def __init__(self, problem, idx, p, settings, x0, kappa0):
        super().__init__(problem, idx, p, settings)
        if self.n < 2:
            raise ProblemDefinitionError("a Hopf curve needs at least two state variables")
        z0 = np.concatenate([x0, p[self.idx], [kappa0]])
        A = problem.jac_x(*self.split(z0))
        self._tpl = None                      # bordered-matrix template (borders filled in)
        self._gsol = None                     # (z bytes, B, solution, matrix) of the last g() solve
        self.Bb, self.Cb = self._borders(A, kappa0)
        self._E = np.zeros((self.n + 2, 2))
        self._E[self.n, 0] = self._E[self.n + 1, 1] = 1.0
        self.pair = (0, 3)
        self._detect_gh = settings.detects("GH")
        self._since_choice = 0
        self.choose_pair(z0)

    def _borders(self, A, kappa):
        M = A @ A + kappa * np.eye(self.n)
        U, _, Vt = np.linalg.svd(M)
        return U[:, -2:].copy(), Vt[-2:].T.copy()

    def _bordered(self, A, kappa):
        n = self.n
        tpl = self._tpl
        if tpl is None or tpl[0] is not self.Bb or tpl[1] is not self.Cb:
            M = np.zeros((n + 2, n + 2))
            M[:n, n:] = self.Bb
            M[n:, :n] = self.Cb.T
            tpl = self._tpl = (self.Bb, self.Cb, M)
        M = tpl[2].copy()
        M[:n, :n] = A.dot(A)
        M.reshape(-1)[: n * (n + 3): n + 3] += kappa      # the diagonal of the A^2 block (a view)
        return M

    def g(self, z, A=None):
        if A is None:
            A = self.problem.jac_x(*self.split(z))
        M = self._bordered(A, z[-1])
        G = la.solve(M, self._E)
        # the analysis of this point (if it becomes one) reuses the matrix and the solution
        self._gsol = (z.tobytes(), self.Bb, G, M)
        return G.take(self._g_flat)

    @property
    def pair(self) -> tuple[int, int]:
        """The two entries (raveled 2x2 index ``2 r + c``) of ``G`` used as the equations."""
        return self._pair

    @pair.setter
    def pair(self, pr) -> None:
        self._pair = tuple(int(k) for k in pr)
        self._pair_idx = np.array(self._pair, dtype=np.intp)
        self._g_flat = self._pair_idx + 2 * self.n      # the entries in the raveled (n + 2) x 2 solution

    def _G_grads(self, x, p, A, P, kappa, entries):
        """Entries ``k`` of ``G`` (raveled 2x2) and their gradients in ``z = (x, a1, a2, kappa)``.

        With ``M [V; G] = [0; I]`` and ``M^T [W; .] = [0; I]``:
        ``dG_rc = -W_r^T d(A^2 + kappa I) V_c = -(W_r^T dA (A V_c) + (A^T W_r)^T dA V_c) - W_r^T V_c dkappa``;
        ``a^T (dA/dz) b`` for all z at once is ``a^T D_b [f_x f_a]`` (directional derivative along b),
        so each column c used costs two directional derivatives (4 Jacobian calls)."""
        n = self.n
        M = self._bordered(A, kappa)
        E = self._E
        X = la.solve(M, E)
        Y = la.solve(M.T, E)
        V, W = X[:n], Y[:n]
        AtW = A.T @ W
        dirs = {}
        base = (A, P) if self._one_sided else None
        pj = self.problem.jac_dir
        rows = np.empty((len(entries), self.N))
        Gv = X[n:, :].ravel()
        for i, k in enumerate(entries):
            r, c = divmod(k, 2)
            if c not in dirs:
                dirs[c] = (pj(x, p, A @ V[:, c], self.idx, base=base), pj(x, p, V[:, c], self.idx, base=base))
            (DA1, DP1), (DA2, DP2) = dirs[c]
            rows[i, :n] = W[:, r] @ DA1 + AtW[:, r] @ DA2
            rows[i, n: n + 2] = W[:, r] @ DP1 + AtW[:, r] @ DP2
            rows[i, n + 2] = W[:, r] @ V[:, c]
        rows *= -1.0
        return Gv[list(entries)], rows

    def _g_and_grad(self, x, p, A, P):
        return self._G_grads(x, p, A, P, self._kappa, self.pair)

    def residual_jacobian(self, z):
        self._kappa = float(z[-1])
        return super().residual_jacobian(z)

    def choose_pair(self, z):
        """Pick the two entries of G whose gradients give the best-conditioned Jacobian."""
        x, p = self.split(z)
        _, A, P = self.problem.f_and_jacobians(x, p, self.idx)
        grads = self._G_grads(x, p, A, P, float(z[-1]), (0, 1, 2, 3))[1]   # 4 x N
        self._choose_from(A, P, grads)

    def _choose_from(self, A, P, grads):
        """:meth:`choose_pair` with the ``f`` rows ``[A P 0]`` and the four gradients ``grads`` known."""
        n = self.n
        M = np.zeros((n + 2, self.N))
        M[:n, :n] = A
        M[:n, n: n + 2] = P
        svs = {}
        for pr in combinations(range(4), 2):
            M[n] = grads[pr[0]]
            M[n + 1] = grads[pr[1]]
            svs[pr] = float(la.svdvals(M)[-1])
        best = max(svs, key=svs.get)
        # a pair from one column of G needs half the directional derivatives: take the better of
        # (G00, G10) and (G01, G11) unless it is much worse conditioned than the best pair
        one_col = max(((0, 2), (1, 3)), key=svs.get)
        self.pair = one_col if svs[one_col] >= 0.5 * svs[best] else best

    def _hopf_pair(self, kappa):
        r = np.sqrt(abs(kappa))
        return [1j * r, -1j * r] if kappa >= 0 else [r, -r]

    def _l1(self, z, A, accurate):
        """``l1`` at the curve point ``z`` (``A = f_x`` there): :func:`~.normal_forms.first_lyapunov`'s
        formula with ``q, p`` from the bordered solutions (:meth:`_hopf_bases`; on the curve they are
        the eigenvectors to rounding, and cheaper than its two complex SVDs) and, with ``accurate``
        and an analytic ``f_x``, the Richardson-extrapolated derivatives
        (:meth:`~.problem.ContinuationProblem.dA_d2A`); otherwise ``first_lyapunov`` itself."""
        kappa = float(z[-1])
        if not (kappa > 0 and self.settings.detects("GH")):
            return float("nan")
        x, p = self.split(z)
        omega = math.sqrt(kappa)
        try:
            if accurate and self.problem._jac_x is not None:
                M = self._bordered(A, kappa)
                n = self.n
                V, W = la.solve(M, self._E)[:n], la.solve(M.T, self._E)[:n]
                b = self._hopf_bases(V, W, A @ V, W.T @ A, W.T @ V)
                if b is not None:
                    U, Pm = b
                    Dr, Di, D2 = self.problem.dA_d2A(x, p, U[:, 0], U[:, 1], A0=A)
                    return lyapunov_real(A, omega, U, Pm, Dr, Di, D2)
            return first_lyapunov(self.problem, x, p, omega, A=A, accurate=accurate)["l1"]
        except (np.linalg.LinAlgError, ValueError):
            return float("nan")

    def _hopf_vectors(self, V, W, AV, WA):
        """``(q, p)`` of :func:`~.normal_forms.hopf_vectors` from the bordered solutions: ``V`` and ``W``
        span the real right / left invariant subspaces of ``+-i omega`` on the curve
        (``(A^2 + kappa I) V = 0``), so ``A V = V K``, ``A^T W = W L`` with 2x2 ``K = C^T A V``,
        ``L = B^T A^T W`` (``C^T V = B^T W = I`` by construction); ``q = V xi`` (``K xi = lambda xi``,
        ``Im lambda > 0``), ``p = W eta`` (``L eta = conj(lambda) eta``), ``<q, q> = 1``, ``<p, q> = 1``,
        the phase of ``q`` such that ``Re q  _|_  Im q``.  ``None`` if ``K`` or ``L`` has real
        eigenvalues (not a Hopf point).  (:meth:`_hopf_bases` as complex vectors.)"""
        b = self._hopf_bases(V, W, AV, WA, W.T @ V)
        if b is None:
            return None
        U, Pm = b
        return U[:, 0] + 1j * U[:, 1], Pm[:, 0] + 1j * Pm[:, 1]

    def _hopf_bases(self, V, W, AV, WA, WtV):
        """``(U, Pm)`` with ``q = U[:, 0] + i U[:, 1]``, ``p = Pm[:, 0] + i Pm[:, 1]`` of
        :meth:`_hopf_vectors` (or ``None``), as ``U = V T_q``, ``Pm = W T_p`` (:func:`_hopf_transforms`)."""
        T = _hopf_transforms((self.Cb.T.dot(AV)).tolist(), WA.dot(self.Bb).tolist(), V.T.dot(V).tolist(),
                             WtV.tolist())
        if T is None:
            return None
        return V.dot(np.array(T[0])), W.dot(np.array(T[1]))

    def _analysis(self, z, J, t, accurate):
        r"""Eigenvalues, test functions and the exact rows of ``G`` (all four entries), written into ``J``.

        ``V, W`` from the bordered system and its transpose; the rows need ``D_u [f_x f_a]`` along
        ``u = V_c`` and ``A V_c``, all in the 2-D invariant subspace ``span(V)``, so two directional
        derivatives along a basis ``U = V T`` of it give every row by linearity
        (``V = U C_V``, ``A V = U C_{AV}`` by least squares, ``C = diag(U^T U)^{-1} T^T V^T [A V | V]``:
        ``U^T U`` is diagonal).  For ``kappa > 0`` the basis is ``(Re q, Im q)`` and the central
        differences also give ``D_rr + D_ss`` (4 Jacobians): the rows and the GH test ``l1``
        (:func:`~.normal_forms.lyapunov_products`, relative error ~1e-8) come from the same
        evaluations.  ``accurate``: ``l1`` from :func:`~.normal_forms.first_lyapunov` (Richardson, ~1e-11).

        Rows: ``dG_rc = -sum_k (CAV[k, c] W_r^T D_k + CV[k, c] (A^T W_r)^T D_k) - W_r^T V_c dkappa``;
        the projections ``[W^T; W^T A; Pm^T] D_k`` are one batched product, the 2x2 algebra
        (Gram matrices, ``T``, ``C``) is done on Python floats."""
        n = self.n
        x, p = self.split(z)
        A = J[:n, :n].copy()     # contiguous: eigvals, the solves and the products are ~1 us cheaper in all
        kappa = float(z[-1])
        gs = self._gsol
        if gs is not None and gs[1] is self.Bb and gs[0] == z.tobytes():
            # the residual at this point solved the same bordered system (same A, kappa, borders)
            X, M = gs[2], gs[3]
        else:
            M = self._bordered(A, kappa)
            X = la.solve(M, self._E)
        V = X[:n]
        # (not ?getrs on the LU of M: OpenBLAS runs it multi-threaded at any size, ~10x slower here)
        W = la.solve(M.T, self._E)[:n]
        AV = A.dot(V)
        WA = W.T.dot(A)
        eig = la.eigvals(A)
        # every 2x2 product needed, from one: [C  A^T W  V  W]^T [V  W  A V  B] (Python floats);
        # row blocks C, A^T W, V, W; column blocks V, W, A V, B
        big = np.concatenate((self.Cb, WA.T, V, W, AV, self.Bb), axis=1)
        G8 = big[:, :8].T.dot(big[:, 4:]).tolist()
        K = [G8[0][4:6], G8[1][4:6]]                  # C^T A V
        Lt = [G8[2][6:8], G8[3][6:8]]                 # W^T A B
        (g00, g01, _, _, va00, va01), (_, g11, _, _, va10, va11) = G8[4][:6], G8[5][:6]     # V^T [V W AV]
        (m00, m01, w00, w01, wa00, wa01), (m10, m11, _, w11, wa10, wa11) = G8[6][:6], G8[7][:6]
        gh = kappa > 0 and self._detect_gh
        T = _hopf_transforms(K, Lt, [[g00, g01], [g01, g11]], [[m00, m01], [m10, m11]]) if kappa > 0 else None
        if T is not None:
            (t00, t01), (t10, t11) = Tq = T[0]
            (p00, p01), (p10, p11) = T[1]
            UP = big[:, 4:8].dot(np.array([[t00, t01, 0.0, 0.0], [t10, t11, 0.0, 0.0],
                                           [0.0, 0.0, p00, p01], [0.0, 0.0, p10, p11]]))    # [U | Pm] = [V W] T
            U, Pm = UP[:, :2], UP[:, 2:]
        else:
            U, R = _qr2(V)                            # U = V R^{-1}
            (r00, r01), (_, r11) = R.tolist()
            t00, t01, t10, t11 = 1.0 / r00, -r01 / (r00 * r11), 0.0, 1.0 / r11
            Pm = None
        second = gh and T is not None and self._exact
        D, sums = self._jac_dirs(x, p, U, A, J[:n, n: n + 2], second)
        # C[k] = (U^T [A V | V])[k] / |u_k|^2 with U^T Y = T^T (V^T Y)
        uu0 = t00 * t00 * g00 + 2.0 * t00 * t10 * g01 + t10 * t10 * g11
        uu1 = t01 * t01 * g00 + 2.0 * t01 * t11 * g01 + t11 * t11 * g11
        C0 = [(t00 * a + t10 * b) / uu0 for a, b in ((va00, va10), (va01, va11), (g00, g01), (g01, g11))]
        C1 = [(t01 * a + t11 * b) / uu1 for a, b in ((va00, va10), (va01, va11), (g00, g01), (g01, g11))]
        # Y[k] = [W^T; W^T A; Pm^T] D_k; rows4[(r, c)] = -sum_k (C[k][c] Y[k, r] + C[k][2 + c] Y[k, 2 + r])
        LL = np.concatenate((W.T, WA) if Pm is None else (W.T, WA, Pm.T))
        m = LL.shape[0]
        Y = np.matmul(LL, D)
        Cf = []
        for r in range(2):
            for c in range(2):
                row = [0.0] * (2 * m)
                row[r], row[2 + r] = -C0[c], -C0[2 + c]
                row[m + r], row[m + 2 + r] = -C1[c], -C1[2 + c]
                Cf.append(row)
        rows4 = np.empty((4, self.N))
        rows4[:, : n + 2] = np.array(Cf).dot(Y.reshape(2 * m, n + 2))
        rows4[:, n + 2] = (-m00, -m01, -m10, -m11)
        rows4.take(self._pair_idx, axis=0, out=J[n:])     # (:meth:`_set_rows`, without the det)
        _retangent(J, t, False)
        # ZH and HH over the spectrum without the Hopf (or neutral-saddle) pair
        n_un, zh, hh = _spectrum_tests(eig, self._hopf_pair(kappa))
        omega = math.sqrt(kappa) if kappa > 0 else float("nan")
        if accurate or not second:
            l1 = self._l1(z, A, accurate)
        else:
            # s2 = <Pm, D2 U> with D2 = sum_u c_u S_u - 2 (sum_u c_u) A and
            # <Pm, A U> = tr(T_p^T (W^T A V) T_q)
            r00, r01 = wa00 * t00 + wa01 * t10, wa00 * t01 + wa01 * t11
            r10, r11 = wa10 * t00 + wa11 * t10, wa10 * t01 + wa11 * t11
            pau = p00 * r00 + p10 * r10 + p01 * r01 + p11 * r11
            s2 = 0.0
            for c_u, S_u in sums:
                s2 += c_u * (float(np.vdot(Pm, S_u.dot(U))) - 2.0 * pau)
            try:
                l1 = lyapunov_products(A, omega, np.matmul(D[:, :, :n], U), Y[:, 4:, :n], s2)
            except np.linalg.LinAlgError:
                l1 = float("nan")
        data = {"kappa": kappa, "omega": omega, "l1": l1}
        tests = {"BT": kappa, "ZH": zh, "HH": hh, "GH": l1}
        tol = _BORDER_DRIFT - 1.0     # (accept: the borders stay while V^T V and W^T W are within tol of I)
        ortho = (abs(g00 - 1.0) < tol and abs(g11 - 1.0) < tol and abs(g01) < tol
                 and abs(w00 - 1.0) < tol and abs(w11 - 1.0) < tol and abs(w01) < tol)
        return Analysis(eig, n_un, tests, data), (V, W, rows4, ortho)

    def test_value(self, kind, z, J, t):
        if kind == "GH":
            return self._l1(z, J[: self.n, : self.n], True)
        if kind == "BT":
            return float(z[-1])
        eig = la.eigvals(J[: self.n, : self.n].copy())
        rest = remove_nearest(eig, self._hopf_pair(float(z[-1])))
        if kind == "ZH":
            return float(np.prod(rest / (1.0 + np.abs(rest))).real) if rest.size else 1.0
        return _pair_sum(rest)

    def accept(self, z, J, t, an):
        """When ``V^T V`` or ``W^T W`` is off ``I`` by more than 0.02 (entrywise), new borders:
        orthonormal bases of the bordered solutions, ``C = Q_V``, ``B = Q_W`` (``V = Q_V R_V``,
        ``W = Q_W R_W``; continuous, since ``C_old^T V = I``).  The analysed rows follow the change
        of normalisation: ``V' = V R_V^{-1}``, ``W' = W R_W^{-1}``, so ``dG' = R_W^{-T} dG R_V^{-1}``
        at the curve point; the chord rows of the next steps are the entries ``pair`` of it."""
        data = self._take_pending(z)
        rows4 = None
        if data is not None:
            V, W, rows4, ortho = data
        else:
            n = self.n
            M = self._bordered(J[:n, :n], float(z[-1]))
            V, W = la.solve(M, self._E)[:n], la.solve(M.T, self._E)[:n]
        same = rows4 is not None and ortho
        if not same:
            (self.Cb, RV), (self.Bb, RW) = _qr2(V), _qr2(W)
        # the Hopf test functions do not depend on which G entries are used, so the pair can be
        # re-chosen now and then to keep the Jacobian well conditioned along long (closed) curves
        self._since_choice += 1
        if rows4 is None:
            self._next_step(z, None, False)
            if self._since_choice >= 10:
                self._since_choice = 0
                self.choose_pair(z)
            return
        if not same:
            rows4 = np.einsum("kr,klj,lc->rcj", _inv2(RW), rows4.reshape(2, 2, self.N), _inv2(RV)).reshape(4, self.N)
        pair = self.pair
        if self._since_choice >= 10:
            self._since_choice = 0
            self._choose_from(J[: self.n, : self.n], J[: self.n, self.n: self.n + 2], rows4)
        if not same or pair != self.pair:
            J[self.n:] = rows4[self._pair_idx]    # G = 0 along the curve: every entry's row annihilates t
        self._next_step(z, rows4, same)

    def _pick(self, rows_all):
        return rows_all.take(self._pair_idx, axis=0)

    def confirm(self, kind, z, J, t, an):
        kappa = float(z[-1])
        rest = remove_nearest(an.eigenvalues, self._hopf_pair(kappa))
        if kind == "BT":
            return True, self._bt_data(z), None
        if kappa <= 0:
            return False, {}, None          # on the neutral-saddle part of the curve
        omega = float(np.sqrt(kappa))
        if kind == "ZH":
            ok = rest.size > 0 and float(np.min(np.abs(rest))) < 1e-4 * (1 + float(np.max(np.abs(an.eigenvalues))))
            return ok, {"omega": omega}, None
        if kind == "HH":
            w2 = imaginary_pair(rest, self.settings.test_tol)
            return (w2 is not None), {"omega1": omega, "omega2": w2}, None
        if kind == "GH":
            return True, {"omega": omega, "l1": an.data.get("l1")}, None
        return True, {}, None


def _start_of(problem, point, free):
    if isinstance(point, (SpecialPoint, BranchPoint)):
        return np.asarray(point.x, float), np.asarray(point.p, float), point
    x, p = point
    return np.asarray(x, float), np.asarray(p, float), None


def _run_both(make_system, z0, settings, kind, both_directions, orient_index):
    st = settings
    runs = []
    for bwd in ((st.backward, not st.backward) if both_directions else (st.backward,)):
        sys = make_system()
        corr = gauss_newton(sys.residual_jacobian, z0, max(1e-10, 1e-2 * st.fun_tol), st.max_start_iters)
        if not corr.ok:
            x, p = sys.split(z0)
            F = sys.residual(z0)
            raise NoConvergenceError(f"initial point of the {kind} curve", x=x, p=p, residual=float(np.linalg.norm(F)),
                                     iterations=st.max_start_iters, detail=corr.reason)
        z = corr.z
        sys = make_system(z)
        J = sys.residual_jacobian(z)[1]
        t0 = initial_tangent(J, index=orient_index, sign=-1.0 if bwd else 1.0)
        br = CurveTracer(sys, z, t0, st, kind).run()
        runs.append(br)
        if br.closed:
            break
    return runs[0] if len(runs) == 1 else merge_directions(runs[0], runs[1])


def continue_fold_curve(problem: ContinuationProblem, point, free: Sequence[str],
                        settings: ContinuationSettings | None = None, both_directions: bool = True) -> Branch:
    """Fold (LP) curve in the two parameters ``free`` from ``point`` (an LP ``SpecialPoint``, a
    ``BranchPoint`` or an ``(x, p)`` pair near a fold).  Detects CP, BT, ZH (and BP of the curve)."""
    st = settings or ContinuationSettings()
    idx = problem.free_indices(free, 2)
    x0, p0, _ = _start_of(problem, point, free)
    z0 = np.concatenate([x0, p0[idx]])

    def make(z=None):
        zz = z0 if z is None else z
        pp = p0.copy()
        pp[idx] = zz[problem.n: problem.n + 2]
        return FoldCurveSystem(problem, idx, pp, st, zz[: problem.n])

    return _run_both(make, z0, st, "LP", both_directions, problem.n)


def continue_hopf_curve(problem: ContinuationProblem, point, free: Sequence[str],
                        settings: ContinuationSettings | None = None, both_directions: bool = True,
                        omega: float | None = None) -> Branch:
    """Hopf curve in the two parameters ``free`` from ``point`` (an H ``SpecialPoint``, a
    ``BranchPoint`` or an ``(x, p)`` pair near a Hopf point; ``omega`` defaults to the point's
    ``data['omega']`` or the eigenvalue pair nearest the imaginary axis).  Detects BT, ZH, HH, GH.
    Points carry ``data['omega']`` (NaN on the neutral-saddle part), ``data['kappa'] = omega^2`` and
    ``data['l1']``.

    Branch switching at a Bogdanov-Takens point (MatCont's BT -> Hopf): ``point`` may be a BT point
    (e.g. located on a fold curve) or a neutral saddle; ``kappa`` then starts from the eigenvalue
    pair with the smallest sum, ``kappa_0 = Re(l_i l_j)`` (``omega^2`` for ``+-i omega``, ``-l^2``
    for ``+-l``, 0 at BT), and the curve is continued through it both ways (Hopf part ``kappa > 0``,
    neutral-saddle part ``kappa < 0``)."""
    st = settings or ContinuationSettings()
    idx = problem.free_indices(free, 2)
    x0, p0, sp = _start_of(problem, point, free)
    if omega is None and sp is not None and "omega" in sp.data and np.isfinite(sp.data["omega"]):
        omega = float(sp.data["omega"])
    if omega is not None:
        kappa0 = float(omega) ** 2
    else:
        ev = np.linalg.eigvals(problem.jac_x(x0, p0))
        if ev.size < 2:
            raise ProblemDefinitionError("a Hopf curve needs at least two state variables")
        i, j = closest_pair(ev)
        kappa0 = float((ev[i] * ev[j]).real)
    z0 = np.concatenate([x0, p0[idx], [kappa0]])

    def make(z=None):
        zz = z0 if z is None else z
        pp = p0.copy()
        pp[idx] = zz[problem.n: problem.n + 2]
        return HopfCurveSystem(problem, idx, pp, st, zz[: problem.n], float(zz[-1]))

    return _run_both(make, z0, st, "H", both_directions, problem.n)
