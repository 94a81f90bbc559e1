r"""Branch switching at a simple branch point (BP) of an equilibrium curve.

At a simple BP ``y* = (x*, alpha*)`` the Jacobian ``F_y = [f_x f_alpha]`` (``n x (n+1)``) has a
two-dimensional null space ``span(phi1, phi2)`` and a one-dimensional left null space ``psi``.  With
``phi1`` the tangent of the known branch, tangents ``a phi1 + b phi2`` of the branches through ``y*``
solve the **algebraic branching equation** (Kuznetsov Sect. 10.2.2, Keller)

.. math::  c_{11} a^2 + 2 c_{12} a b + c_{22} b^2 = 0, \qquad c_{ij} = \psi^T F_{yy}[\phi_i, \phi_j].

``(a, b) = (1, 0)`` is a root (``c11 = 0``) so the other one is ``(a, b) ~ (-c22, 2 c12)``; in
general both roots are computed and the one most transversal to ``phi1`` is taken.  The new branch
starts from ``y* + h t2`` corrected on the hyperplane ``t2 . (y - y* - h t2) = 0`` and is continued
away from the BP along ``t2`` by default (one direction, as every driver here); with
``both_directions=True`` also from ``y* - h t2`` along ``-t2``, the two runs merged, so that it passes
through the BP and covers both halves (e.g. ``x = +-sqrt(mu)`` for a pitchfork).
"""

from __future__ import annotations

import numpy as np

from .corrector import hyperplane_newton
from .engine import CurveTracer, merge_directions
from .equilibrium import EquilibriumSystem
from .errors import ContinuationError
from .problem import ContinuationProblem
from .results import Branch, PointKind, SpecialPoint
from .settings import ContinuationSettings


def branch_tangents(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, free_index: int,
                    t_known: np.ndarray) -> tuple[np.ndarray, dict]:
    """Tangent of the other branch at a BP (see module docstring); returns ``(t2, info)``."""
    _, A, P = problem.f_and_jacobians(x, p, [free_index])
    J = np.hstack([A, P])
    U, sv, Vt = np.linalg.svd(J)
    null = Vt[-2:].T                                    # (n+1) x 2, assumes a simple BP (rank n-1)
    psi = U[:, -1]
    phi1 = null @ (null.T @ t_known)
    phi1 /= np.linalg.norm(phi1)
    phi2 = null[:, 0] - (null[:, 0] @ phi1) * phi1
    if np.linalg.norm(phi2) < 0.1:
        phi2 = null[:, 1] - (null[:, 1] @ phi1) * phi1
    phi2 /= np.linalg.norm(phi2)
    y = np.append(x, p[free_index])
    Bf = lambda u, v: problem.B_full(y, [free_index], p, u, v)  # noqa: E731
    c11, c12, c22 = psi @ Bf(phi1, phi1), psi @ Bf(phi1, phi2), psi @ Bf(phi2, phi2)
    roots = []
    if abs(c11) > 1e-6 * (abs(c12) + abs(c22) + 1e-300):
        disc = c12 * c12 - c11 * c22
        if disc < 0:
            raise ContinuationError(f"branching equation has no real roots (c11={c11:.3e}, c12={c12:.3e}, c22={c22:.3e})")
        for sg in (1.0, -1.0):                           # a/b = (-c12 +- sqrt(disc))/c11
            roots.append(np.array([(-c12 + sg * np.sqrt(disc)) / c11, 1.0]))
    else:
        roots.append(np.array([-c22, 2 * c12]))
    best = min(roots, key=lambda r: abs(r[0]) / np.linalg.norm(r))
    t2 = best[0] * phi1 + best[1] * phi2
    t2 /= np.linalg.norm(t2)
    return t2, {"c11": float(c11), "c12": float(c12), "c22": float(c22), "sigma": sv}


def switch_branch(problem: ContinuationProblem, branch: Branch, bp: SpecialPoint | int,
                  settings: ContinuationSettings | None = None, amplitude: float | None = None,
                  both_directions: bool = False) -> Branch:
    """Continue the other branch through the BP ``bp`` (a SpecialPoint of ``branch`` or its index in
    ``branch.special_points``) of the equilibrium ``branch``: one direction by default (from
    ``y* + h t2``, module docstring), both halves with ``both_directions=True``."""
    settings = settings or ContinuationSettings()
    if isinstance(bp, int):
        bp = branch.special_points[bp]
    if bp.kind != PointKind.BP:
        raise ContinuationError(f"switch_branch needs a BP, got {bp.kind.value}")
    i = problem.index(branch.free[0])
    n = problem.n
    k = bp.index
    zs = np.array([np.append(pt.x, pt.p[i]) for pt in branch.points[max(0, k - 1): k + 2]])
    t_known = zs[-1] - zs[0]
    t_known /= np.linalg.norm(t_known)
    t2, _ = branch_tangents(problem, bp.x, bp.p, i, t_known)
    y0 = np.append(bp.x, bp.p[i])
    start_system = EquilibriumSystem(problem, i, bp.p, settings)
    h = amplitude if amplitude is not None else max(10 * settings.init_step, 1e-3)
    runs = []
    for sign in ((1.0, -1.0) if both_directions else (1.0,)):
        d = sign * t2
        correction = hyperplane_newton(start_system.residual_jacobian, y0 + h * d, d, tol=1e-12, max_iters=15,
                                       accept_tol=settings.fun_tol)
        if not correction.ok:
            raise ContinuationError(f"branch switching: cannot correct the first point of the new branch "
                                    f"at {problem.param_names[i]} = {y0[n] + h * d[n]:.6g}: {correction.reason}")
        system = EquilibriumSystem(problem, i, bp.p, settings)
        runs.append(CurveTracer(system, correction.z, d, settings, "EQ").run())
    if len(runs) == 1:
        return runs[0]
    return merge_directions(runs[0], runs[1])
