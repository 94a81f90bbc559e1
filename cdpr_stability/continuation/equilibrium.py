r"""Equilibrium curves ``f(x, alpha) = 0`` in one free parameter.

Unknowns ``z = (x, alpha)`` (``N = n + 1``), residual ``f(x, p(alpha))``, Jacobian ``[f_x  f_alpha]``.
At every point the eigenvalues of ``f_x`` and the number of unstable ones are stored; LP, BP and H
are detected by the test functions of :mod:`.events`.  Data of located points:

* LP: ``a`` (fold coefficient, :func:`~.normal_forms.fold_coefficient`), ``b = <p, f_alpha>``;
* H: ``omega``, ``l1`` (:func:`~.normal_forms.first_lyapunov`; negative = supercritical);
* BP: refined by Newton on the regular augmented system
  ``f + beta psi = 0, [f_x f_alpha]^T psi = 0, psi^T psi = 1`` (unknowns ``x, alpha, beta, psi``).

The starting point is first corrected by Newton at fixed parameters (at most
``settings.max_start_iters`` iterations); if that fails (or ``f_x`` is singular) a minimum-norm Newton
with ``alpha`` free is tried; if both fail :class:`~.errors.NoConvergenceError` is raised.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .corrector import gauss_newton
from .engine import Analysis, CurveSystem, CurveTracer, merge_directions
from .errors import NoConvergenceError
from .events import imaginary_pair, stability_and_pair_sum
from .linalg import det, eigvals
from .normal_forms import first_lyapunov, fold_coefficient
from .predictor import initial_tangent
from .problem import ContinuationProblem
from .results import Branch
from .settings import ContinuationSettings


class EquilibriumSystem(CurveSystem):
    """``f(x, alpha) = 0`` with ``alpha = p[free]``; see the module docstring."""

    kind = "EQ"
    test_kinds = ("LP", "BP", "H")
    predictor_order = 6        # extrapolation predictor (engine): one corrector iteration instead of two
    chord_start = True         # ... and that iteration with the last point's Jacobian
    posterior_convergence = True   # ... or none, when the prediction is within var_tol (engine)

    def __init__(self, problem: ContinuationProblem, free_index: int, p: np.ndarray,
                 settings: ContinuationSettings) -> None:
        self.problem = problem
        self.i = int(free_index)
        self.p = np.asarray(p, dtype=float).copy()
        self.n = problem.n
        self.N = self.n + 1
        self.free = (problem.param_names[self.i],)
        self.param_names = problem.param_names
        self.settings = settings
        # bound once: residual / residual_jacobian run once or twice per point
        self._rhs = problem.rhs
        self._f_ext = problem.f_and_extended_jacobian

    def split(self, z):
        p = self.p.copy()
        p[self.i] = z[-1]
        return z[:-1], p

    def free_values(self, z):
        return z[-1:]

    def residual(self, z):
        p = self.p.copy()          # split(z), inlined: these two run once or twice per point
        p[self.i] = z[-1]
        return self._rhs(z[:-1], p)

    def residual_jacobian(self, z):
        p = self.p.copy()
        i = self.i
        p[i] = z[-1]
        return self._f_ext(z[:-1], p, i)

    def analyse(self, z, J, t):
        At = np.empty((self.N, self.N))
        At[:-1] = J
        At[-1] = t
        return self._analysis(J, t, det(At), check_finite=True)

    def analyse_step(self, z, J, t, det_Jt):
        # J is finite here: its bordered solve gave a finite tangent, which a NaN / inf entry prevents
        # (_analysis inlined: once per point)
        eig = eigvals(J[:, : self.n], check_finite=False)
        n_un, psi_h = stability_and_pair_sum(eig)
        return Analysis(eig, n_un, {"LP": float(t[-1]), "BP": float(det_Jt), "H": psi_h})

    def _analysis(self, J, t, det_Jt, check_finite: bool) -> Analysis:
        """Eigenvalues of ``f_x`` and the tests ``psi_LP = t_alpha``, ``psi_BP = det([J; t^T])`` (given),
        ``psi_H`` (:func:`~.events.pair_sum_test`)."""
        eig = eigvals(J[:, : self.n], check_finite=check_finite)
        n_un, psi_h = stability_and_pair_sum(eig)
        return Analysis(eig, n_un, {"LP": float(t[-1]), "BP": float(det_Jt), "H": psi_h})

    def confirm(self, kind, z, J, t, an):
        x, p = self.split(z)
        st = self.settings
        if kind == "H":
            omega = imaginary_pair(an.eigenvalues, st.test_tol)
            if omega is None:
                return False, {}, None      # neutral saddle
            data = {"omega": omega}
            if st.compute_normal_forms:
                try:
                    data["l1"] = first_lyapunov(self.problem, x, p, omega, A=J[:, : self.n])["l1"]
                except (np.linalg.LinAlgError, ValueError):
                    data["l1"] = float("nan")
            return True, data, None
        if kind == "LP":
            data = {}
            if st.compute_normal_forms:
                nf = fold_coefficient(self.problem, x, p, self.i)
                data = {"a": nf["a"], "b": nf.get("b", float("nan"))}
            return True, data, None
        if kind == "BP":
            zr = self.refine_bp(z, t)
            return True, {}, zr
        return True, {}, None

    def refine_bp(self, z, t) -> np.ndarray | None:
        """Newton on the augmented BP system; ``None`` if it does not converge near ``z``."""
        n = self.n
        J = self.residual_jacobian(z)[1]
        U, _, _ = np.linalg.svd(J)
        psi = U[:, -1]

        def G(u):
            zz, beta, ps = u[: n + 1], u[n + 1], u[n + 2:]
            F, JJ = self.residual_jacobian(zz)
            return np.concatenate([F + beta * ps, JJ.T @ ps, [ps @ ps - 1.0]])

        u = np.concatenate([z, [0.0], psi])
        for _ in range(8):
            g = G(u)
            if np.linalg.norm(g) < 1e-13:
                break
            M = np.empty((u.size, u.size))
            for k in range(u.size):
                hk = 1e-7 * max(1.0, abs(u[k]))
                e = np.zeros(u.size)
                e[k] = hk
                M[:, k] = (G(u + e) - G(u - e)) / (2 * hk)
            try:
                du = np.linalg.solve(M, g)
            except np.linalg.LinAlgError:
                return None
            u = u - du
            if np.linalg.norm(du) < 1e-13 * (1 + np.linalg.norm(u)):
                break
        if not np.all(np.isfinite(u)) or np.linalg.norm(G(u)) > 1e-9 or np.linalg.norm(u[: n + 1] - z) > 1e-3 * (1 + np.linalg.norm(z)):
            return None
        return u[: n + 1]


def correct_start(problem: ContinuationProblem, x0: np.ndarray, p0: np.ndarray, free_index: int,
                  settings: ContinuationSettings) -> np.ndarray:
    """Corrected start ``z0 = (x, alpha)``: Newton at fixed ``p``, then minimum-norm Newton with
    ``alpha`` free; raises :class:`NoConvergenceError` (with residual and location) on failure."""
    x = np.asarray(x0, dtype=float).copy()
    p = np.asarray(p0, dtype=float)
    fn = np.inf
    tol = min(settings.fun_tol, 1e-10)
    it = 0
    with np.errstate(all="ignore"):
        for it in range(1, settings.max_start_iters + 1):
            f, A, _ = problem.f_and_jacobians(x, p, ())
            fn = float(np.linalg.norm(f))
            if not np.isfinite(fn):
                break
            try:
                dx = np.linalg.solve(A, f)
            except np.linalg.LinAlgError:
                break
            x = x - dx
            if np.linalg.norm(dx) < 1e-12 * (1 + np.linalg.norm(x)) or fn < 1e-14:
                f = problem.rhs(x, p)
                fn = float(np.linalg.norm(f))
                if fn < tol:
                    return np.append(x, p[free_index])
                break
        else:
            f = problem.rhs(x, p)
            fn = float(np.linalg.norm(f))
            if fn < tol:
                return np.append(x, p[free_index])
        system = EquilibriumSystem(problem, free_index, p, settings)
        z0 = np.append(np.asarray(x0, dtype=float), p[free_index])
        correction = gauss_newton(system.residual_jacobian, z0, tol, settings.max_start_iters)
    if correction.ok:
        return correction.z
    raise NoConvergenceError("initial equilibrium", x=x, p=p, residual=fn, iterations=it,
                             detail=f"Newton at fixed parameters and with {problem.param_names[free_index]} free both failed")


def equilibrium_run(problem: ContinuationProblem, free: str | None = None,
                    settings: ContinuationSettings | None = None, x0: Sequence[float] | None = None,
                    p0: Sequence[float] | None = None, backward: bool | None = None) -> CurveTracer:
    """A lazy equilibrium continuation in parameter ``free`` (iterate it to compute points).

    ``for pt in equilibrium_run(pb, 'b'): ...`` yields :class:`~.results.BranchPoint` objects as
    they are computed (special points included, ``pt.label`` set); ``run.branch`` holds the result.
    The start is corrected first (raises :class:`~.errors.NoConvergenceError` immediately).
    """
    settings = settings or ContinuationSettings()
    i = problem.free_indices(free, 1)[0]
    x0 = problem.x0 if x0 is None else np.asarray(x0, dtype=float)
    p0 = problem.p0 if p0 is None else np.asarray(p0, dtype=float)
    z0 = correct_start(problem, x0, p0, i, settings)
    system = EquilibriumSystem(problem, i, p0, settings)
    J = system.residual_jacobian(z0)[1]
    backward = settings.backward if backward is None else backward
    t0 = initial_tangent(J, index=problem.n, sign=-1.0 if backward else 1.0)
    return CurveTracer(system, z0, t0, settings, "EQ")


def continue_equilibrium(problem: ContinuationProblem, free: str | None = None,
                         settings: ContinuationSettings | None = None, x0: Sequence[float] | None = None,
                         p0: Sequence[float] | None = None, both_directions: bool = False) -> Branch:
    """Equilibrium curve in ``free`` as a :class:`~.results.Branch`.

    One direction by default (``free`` increasing at the start, decreasing with
    ``settings.backward``; as MatCont); ``both_directions=True`` runs the other one too and merges
    (backward part reversed first) unless the forward run closed the curve.
    """
    settings = settings or ContinuationSettings()
    forward = equilibrium_run(problem, free, settings, x0, p0).run()
    if not both_directions or forward.closed:
        return forward
    backward = equilibrium_run(problem, free, settings, x0, p0, backward=not settings.backward).run()
    return merge_directions(forward, backward)
