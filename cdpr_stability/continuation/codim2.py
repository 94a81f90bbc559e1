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
Both curves are continued in both directions from the start point and merged (the backward run is
skipped when the forward one closed the curve).  Closed curves are detected by the engine.
"""

from __future__ import annotations

from itertools import combinations
from typing import Sequence

import numpy as np

from .corrector import gauss_newton
from .engine import Analysis, CurveSystem, CurveTracer, merge_directions
from .errors import NoConvergenceError, ProblemDefinitionError
from .events import imaginary_pair, n_unstable, pair_sum_test, remove_nearest
from .normal_forms import first_lyapunov
from .predictor import initial_tangent
from .problem import ContinuationProblem
from .results import Branch, BranchPoint, SpecialPoint
from .settings import ContinuationSettings


def _align(Q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Basis of span(Q) closest to ``ref`` (orthogonal Procrustes; a sign flip for one vector)."""
    M = Q.T @ ref
    U, _, Vt = np.linalg.svd(M)
    return Q @ (U @ Vt)


class _Codim2(CurveSystem):
    n_extra = 0   # extra unknowns after (x, a1, a2)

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

    def split(self, z):
        p = self.p.copy()
        p[self.idx] = z[self.n: self.n + 2]
        return z[: self.n], p

    def free_values(self, z):
        return z[self.n: self.n + 2]

    def g(self, z, A=None) -> np.ndarray:
        raise NotImplementedError

    def residual(self, z):
        x, p = self.split(z)
        f, A, _ = self.problem.f_and_jacobians(x, p, ())
        return np.concatenate([f, self.g(z, A)])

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
        x, p = self.split(z)
        f, A, P = self.problem.f_and_jacobians(x, p, self.idx)
        n = self.n
        F = np.empty(self.N - 1)
        J = np.zeros((self.N - 1, self.N))
        F[:n] = f
        J[:n, :n] = A
        J[:n, n: n + 2] = P
        F[n:], J[n:] = self._g_and_grad(x, p, A, P)
        return F, J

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

    def test_needs_full_jacobian(self, kind):
        # every test function uses f_x only (the BP test of the fold curve uses all of J and t)
        return kind == "BP"


class FoldCurveSystem(_Codim2):
    """Minimally augmented fold curve (see module docstring)."""

    kind = "LP"
    test_kinds = ("CP", "BT", "ZH", "BP")

    def __init__(self, problem, idx, p, settings, x0):
        super().__init__(problem, idx, p, settings)
        A = problem.jac_x(x0, self.split(np.concatenate([x0, p[self.idx]]))[1])
        U, _, Vt = np.linalg.svd(A)
        self.c = Vt[-1].copy()
        self.b = U[:, -1].copy()

    def _bordered(self, A):
        n = self.n
        M = np.empty((n + 1, n + 1))
        M[:n, :n] = A
        M[:n, n] = self.b
        M[n, :n] = self.c
        M[n, n] = 0.0
        return M

    def g(self, z, A=None):
        if A is None:
            x, p = self.split(z)
            A = self.problem.jac_x(x, p)
        rhs = np.zeros(self.n + 1)
        rhs[-1] = 1.0
        return np.linalg.solve(self._bordered(A), rhs)[self.n:]

    def _g_and_grad(self, x, p, A, P):
        """``g`` and its gradient ``dg/dz = -w^T (dA/dz) v`` (``v``, ``w`` from the bordered system and
        its transpose): one directional derivative of ``[f_x f_a]`` along ``v`` (2 Jacobian calls)."""
        n = self.n
        M = self._bordered(A)
        rhs = np.zeros(n + 1)
        rhs[-1] = 1.0
        sol = np.linalg.solve(M, rhs)
        w = np.linalg.solve(M.T, rhs)[:n]
        DA, DP = self.problem.jac_dir(x, p, sol[:n], self.idx, base=(A, P) if self._one_sided else None)
        row = np.empty((1, self.N))
        row[0, :n] = w @ DA
        row[0, n:] = w @ DP
        row *= -1.0
        return sol[n:], row

    def _null(self, A):
        U, _, Vt = np.linalg.svd(A)
        v, w = Vt[-1].copy(), U[:, -1].copy()
        if v @ self.c < 0:
            v = -v
        if w @ self.b < 0:
            w = -w
        return v, w

    def analyse(self, z, J, t):
        x, p = self.split(z)
        A = J[:, : self.n][: self.n]
        eig = np.linalg.eigvals(A)
        v, w = self._null(A)
        Bvv = self.problem.B(x, p, v, v)
        wv = float(w @ v)
        rest = remove_nearest(eig, [0.0])
        tests = {"CP": float(w @ Bvv), "BT": wv, "ZH": pair_sum_test(rest),
                 "BP": float(np.linalg.det(np.vstack([J, t[None, :]])))}
        a = 0.5 * float(w @ Bvv) / wv if abs(wv) > 1e-12 else float("nan")
        return Analysis(eig, n_unstable(eig), tests, {"a": a})

    def accept(self, z, J, t, an):
        v, w = self._null(J[: self.n, : self.n])
        self.c, self.b = v, w

    def confirm(self, kind, z, J, t, an):
        if kind == "ZH":
            omega = imaginary_pair(remove_nearest(an.eigenvalues, [0.0]), self.settings.test_tol)
            return (omega is not None), {"omega": omega}, None
        if kind == "BT":
            small = np.sort(np.abs(an.eigenvalues))[:2]
            return bool(small[-1] < 1e-4 * (1 + np.max(np.abs(an.eigenvalues)))), {}, None
        return True, {"a": an.data.get("a", float("nan"))} if kind == "CP" else {}, None


class HopfCurveSystem(_Codim2):
    """Minimally augmented Hopf curve with ``kappa = omega^2`` (see module docstring)."""

    kind = "H"
    n_extra = 1
    test_kinds = ("BT", "ZH", "HH", "GH")

    def __init__(self, problem, idx, p, settings, x0, kappa0):
        super().__init__(problem, idx, p, settings)
        if self.n < 2:
            raise ProblemDefinitionError("a Hopf curve needs at least two state variables")
        z0 = np.concatenate([x0, p[self.idx], [kappa0]])
        A = problem.jac_x(*self.split(z0))
        self.Bb, self.Cb = self._borders(A, kappa0)
        self.pair = (0, 3)
        self._since_choice = 0
        self.choose_pair(z0)

    def _borders(self, A, kappa):
        M = A @ A + kappa * np.eye(self.n)
        U, _, Vt = np.linalg.svd(M)
        return U[:, -2:].copy(), Vt[-2:].T.copy()

    def _bordered(self, A, kappa):
        n = self.n
        M = np.empty((n + 2, n + 2))
        M[:n, :n] = A @ A
        M[:n, :n].flat[:: n + 1] += kappa
        M[:n, n:] = self.Bb
        M[n:, :n] = self.Cb.T
        M[n:, n:] = 0.0
        return M

    def _rhs2(self):
        rhs = np.zeros((self.n + 2, 2))
        rhs[self.n, 0] = rhs[self.n + 1, 1] = 1.0
        return rhs

    def _G(self, z, A=None):
        x, p = self.split(z)
        if A is None:
            A = self.problem.jac_x(x, p)
        return np.linalg.solve(self._bordered(A, z[-1]), self._rhs2())[self.n:, :].ravel()

    def g(self, z, A=None):
        G = self._G(z, A)
        return G[list(self.pair)]

    def _G_grads(self, x, p, A, P, kappa, entries):
        """Entries ``k`` of ``G`` (raveled 2x2) and their gradients in ``z = (x, a1, a2, kappa)``.

        With ``M [V; G] = [0; I]`` and ``M^T [W; .] = [0; I]``:
        ``dG_rc = -W_r^T d(A^2 + kappa I) V_c = -(W_r^T dA (A V_c) + (A^T W_r)^T dA V_c) - W_r^T V_c dkappa``;
        ``a^T (dA/dz) b`` for all z at once is ``a^T D_b [f_x f_a]`` (directional derivative along b),
        so each column c used costs two directional derivatives (4 Jacobian calls)."""
        n = self.n
        M = self._bordered(A, kappa)
        E = self._rhs2()
        X = np.linalg.solve(M, E)
        Y = np.linalg.solve(M.T, E)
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
        Jf = np.hstack([A, P, np.zeros((self.n, 1))])
        grads = self._G_grads(x, p, A, P, float(z[-1]), (0, 1, 2, 3))[1]   # 4 x N
        svs = {pr: np.linalg.svd(np.vstack([Jf, grads[list(pr)]]), compute_uv=False)[-1]
               for pr in combinations(range(4), 2)}
        best = max(svs, key=svs.get)
        # a pair from one column of G needs half the directional derivatives: take the better of
        # (G00, G10) and (G01, G11) unless it is much worse conditioned than the best pair
        one_col = max(((0, 2), (1, 3)), key=svs.get)
        self.pair = one_col if svs[one_col] >= 0.5 * svs[best] else best

    def _hopf_pair(self, kappa):
        r = np.sqrt(abs(kappa))
        return [1j * r, -1j * r] if kappa >= 0 else [r, -r]

    def _l1(self, z, A, accurate):
        kappa = float(z[-1])
        if kappa > 0 and self.settings.detects("GH"):
            x, p = self.split(z)
            try:
                return first_lyapunov(self.problem, x, p, float(np.sqrt(kappa)), A=A, accurate=accurate)["l1"]
            except (np.linalg.LinAlgError, ValueError):
                pass
        return float("nan")

    def analyse(self, z, J, t, accurate=False):
        """Eigenvalues and test functions; ``l1`` (the GH test) by the cheap sign-reliable formula
        unless ``accurate`` (located points, see :meth:`analyse_special`)."""
        A = J[: self.n, : self.n]
        eig = np.linalg.eigvals(A)
        kappa = float(z[-1])
        rest = remove_nearest(eig, self._hopf_pair(kappa))
        zh = float(np.prod(rest / (1.0 + np.abs(rest))).real) if rest.size else 1.0
        data = {"kappa": kappa, "omega": float(np.sqrt(kappa)) if kappa > 0 else float("nan")}
        l1 = self._l1(z, A, accurate)
        data["l1"] = l1
        tests = {"BT": kappa, "ZH": zh, "HH": pair_sum_test(rest), "GH": l1}
        return Analysis(eig, n_unstable(eig), tests, data)

    def analyse_special(self, z, J, t):
        return self.analyse(z, J, t, accurate=True)

    def test_value(self, kind, z, J, t):
        if kind == "GH":
            return self._l1(z, J[: self.n, : self.n], True)
        if kind == "BT":
            return float(z[-1])
        eig = np.linalg.eigvals(J[: self.n, : self.n])
        rest = remove_nearest(eig, self._hopf_pair(float(z[-1])))
        if kind == "ZH":
            return float(np.prod(rest / (1.0 + np.abs(rest))).real) if rest.size else 1.0
        return pair_sum_test(rest)

    def accept(self, z, J, t, an):
        B, C = self._borders(J[: self.n, : self.n], float(z[-1]))
        self.Bb, self.Cb = _align(B, self.Bb), _align(C, self.Cb)
        # the Hopf test functions do not depend on which G entries are used, so the pair can be
        # re-chosen now and then to keep the Jacobian well conditioned along long (closed) curves
        self._since_choice += 1
        if self._since_choice >= 10:
            self._since_choice = 0
            self.choose_pair(z)

    def confirm(self, kind, z, J, t, an):
        kappa = float(z[-1])
        rest = remove_nearest(an.eigenvalues, self._hopf_pair(kappa))
        if kind == "BT":
            return True, {}, None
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
    ``data['l1']``."""
    st = settings or ContinuationSettings()
    idx = problem.free_indices(free, 2)
    x0, p0, sp = _start_of(problem, point, free)
    if omega is None and sp is not None and "omega" in sp.data and np.isfinite(sp.data["omega"]):
        omega = float(sp.data["omega"])
    if omega is None:
        ev = np.linalg.eigvals(problem.jac_x(x0, p0))
        cand = ev[ev.imag > 0]
        if cand.size == 0:
            raise ProblemDefinitionError("no complex eigenvalue pair at the start of the Hopf curve")
        omega = float(cand[np.argmin(np.abs(cand.real))].imag)
    z0 = np.concatenate([x0, p0[idx], [omega ** 2]])

    def make(z=None):
        zz = z0 if z is None else z
        pp = p0.copy()
        pp[idx] = zz[problem.n: problem.n + 2]
        return HopfCurveSystem(problem, idx, pp, st, zz[: problem.n], float(zz[-1]))

    return _run_both(make, z0, st, "H", both_directions, problem.n)
