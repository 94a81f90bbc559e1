"""The driver shared by :func:`~.fold.continue_fold_curve` and :func:`~.hopf.continue_hopf_curve`:
the start point, its correction onto the curve ``F(z) = 0`` (Gauss-Newton) and the run(s) of the
curve tracer from it, oriented by the sign of the tangent component ``orient_index``
(``t[orient_index] > 0`` forward, ``< 0`` with ``settings.backward``): one direction by default (as
MatCont), both with ``both_directions=True``."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..corrector import gauss_newton
from ..engine import CurveSystem, CurveTracer, merge_directions
from ..errors import NoConvergenceError
from ..predictor import initial_tangent
from ..problem import ContinuationProblem
from ..results import Branch, BranchPoint, SpecialPoint
from ..settings import ContinuationSettings


def start_of(problem: ContinuationProblem, point, free: Sequence[str]
             ) -> tuple[np.ndarray, np.ndarray, SpecialPoint | BranchPoint | None]:
    """``(x, p, point)`` of a start ``point`` given as a ``SpecialPoint`` / ``BranchPoint``, or
    ``(x, p, None)`` of an ``(x, p)`` pair."""
    if isinstance(point, (SpecialPoint, BranchPoint)):
        return np.asarray(point.x, float), np.asarray(point.p, float), point
    x, p = point
    return np.asarray(x, float), np.asarray(p, float), None


def system_factory(problem: ContinuationProblem, idx: Sequence[int], p0: np.ndarray, z0: np.ndarray,
                   build: Callable[[np.ndarray, np.ndarray], CurveSystem]) -> Callable[..., CurveSystem]:
    """``make(z=None)``: the curve system ``build(p, z)`` at the curve point ``z`` (default ``z0``),
    ``p`` the parameters ``p0`` with the two free ones ``idx`` taken from ``z = (x, a1, a2, ...)``."""
    def make(z: np.ndarray | None = None) -> CurveSystem:
        zz = z0 if z is None else z
        pp = p0.copy()
        pp[idx] = zz[problem.n: problem.n + 2]
        return build(pp, zz)
    return make


def run_directions(make_system: Callable[..., CurveSystem], z0: np.ndarray, settings: ContinuationSettings,
                   kind: str, both_directions: bool, orient_index: int) -> Branch:
    """The curve through ``z0`` traced by :class:`~.engine.CurveTracer` in one direction
    (``t[orient_index] > 0``, or ``< 0`` with ``settings.backward``), and with ``both_directions``
    in the other one too, the two runs merged (:func:`~.engine.merge_directions`; the second run is
    skipped when the first closed the curve).  Each run starts from ``z0`` corrected by Gauss-Newton
    on ``F(z) = 0`` with a fresh system ``make_system()`` (its borders from ``z0``), then a system
    ``make_system(z)`` built at the corrected point ``z``."""
    runs = []
    for backward in ((settings.backward, not settings.backward) if both_directions else (settings.backward,)):
        system = make_system()
        correction = gauss_newton(system.residual_jacobian, z0, max(1e-10, 1e-2 * settings.fun_tol),
                                  settings.max_start_iters)
        if not correction.ok:
            x, p = system.split(z0)
            F = system.residual(z0)
            raise NoConvergenceError(f"initial point of the {kind} curve", x=x, p=p, residual=float(np.linalg.norm(F)),
                                     iterations=settings.max_start_iters, detail=correction.reason)
        z = correction.z
        system = make_system(z)
        J = system.residual_jacobian(z)[1]
        t0 = initial_tangent(J, index=orient_index, sign=-1.0 if backward else 1.0)
        branch = CurveTracer(system, z, t0, settings, kind).run()
        runs.append(branch)
        if branch.closed:
            break
    return runs[0] if len(runs) == 1 else merge_directions(runs[0], runs[1])
