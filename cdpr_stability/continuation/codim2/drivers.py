"""The driver shared by :func:`~.fold.continue_fold_curve` and :func:`~.hopf.continue_hopf_curve`:
the start point, its correction onto the curve ``F(z) = 0`` (Gauss-Newton) and the run(s) of the
curve tracer from it, oriented by the sign of the tangent component ``orient_index``
(``t[orient_index] > 0`` forward, ``< 0`` with ``settings.backward``)."""

from __future__ import annotations

import numpy as np

from ..corrector import gauss_newton
from ..engine import CurveTracer, merge_directions
from ..errors import NoConvergenceError
from ..predictor import initial_tangent
from ..results import BranchPoint, SpecialPoint


def start_of(problem, point, free):
    if isinstance(point, (SpecialPoint, BranchPoint)):
        return np.asarray(point.x, float), np.asarray(point.p, float), point
    x, p = point
    return np.asarray(x, float), np.asarray(p, float), None


def run_directions(make_system, z0, settings, kind, both_directions, orient_index):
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
