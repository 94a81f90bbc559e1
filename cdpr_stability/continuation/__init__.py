"""Generic numerical continuation of equilibria and their bifurcations (numpy/scipy only).

Knows nothing of robots: a problem is a vector field ``f(x, p)`` with named parameters.

Pieces (BifurcationKit.jl style): :mod:`.problem` (f and its derivatives), :mod:`.settings`
(MatCont-like settings), :mod:`.predictor` / :mod:`.corrector` (pseudo-arclength, Moore-Penrose),
:mod:`.engine` (generic curve tracer with step control, events, bounds, closed curves),
:mod:`.events` (test functions), :mod:`.equilibrium` (1-parameter equilibrium curves),
:mod:`.normal_forms` (l1 at H, fold coefficient at LP), :mod:`.normal_forms_codim2` (c at CP, a and b
at BT), :mod:`.branch_switch` (switching at BP), :mod:`.codim2` (fold and Hopf curves in two
parameters with CP/BT/ZH/HH/GH; BT -> Hopf and Hopf -> fold switching), :mod:`.limit_cycles`
(cycles from a Hopf point or an orbit by orthogonal collocation, Floquet multipliers, LPC/PD/NS), :mod:`.results`
(Branch / BranchPoint / SpecialPoint, JSON and npz), :mod:`.errors` (typed errors).

Worked example -- the Brusselator ``x' = a - (b+1) x + x^2 y``, ``y' = b x - x^2 y``, equilibrium
``(a, b/a)``, Hopf at ``b = 1 + a^2``::

    import numpy as np
    from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings,
                                             continue_equilibrium, continue_hopf_curve)

    def brusselator(u, p):
        x, y = u
        a, b = p
        return np.array([a - (b + 1) * x + x * x * y, b * x - x * x * y])

    pb = ContinuationProblem(brusselator, x0=[2.0, 0.5], p0=[2.0, 1.0], param_names=["a", "b"])
    eq = continue_equilibrium(pb, free="b", settings=ContinuationSettings(max_points=200))
    hopf = eq.special("H")[0]          # b = 5 = 1 + a^2, omega = a = 2, l1 < 0 (supercritical)
    print(hopf.p, hopf.data["omega"], hopf.data["l1"])
    # the Hopf curve b = 1 + a^2 in the (a, b) plane, both ways from a = 2 (drivers run one by default)
    hc = continue_hopf_curve(pb, hopf, free=("a", "b"), both_directions=True,
                             settings=ContinuationSettings(max_points=100, bounds={"a": (0.2, 3.0)}))
    print(hc.param("a")[:5], hc.param("b")[:5])
"""

from .errors import (ContinuationError, LocationError, NoConvergenceError, ProblemDefinitionError,
                     SingularSystemError, StepSizeTooSmallError, TimeLimitError)
from .settings import ContinuationSettings
from .problem import ContinuationProblem
from .results import Branch, BranchPoint, PointKind, SpecialPoint, TerminationReason, read_export
from .engine import Analysis, CurveSystem, CurveTracer, merge_directions
from .equilibrium import EquilibriumSystem, continue_equilibrium, equilibrium_run
from .normal_forms import first_lyapunov, fold_coefficient
from .normal_forms_codim2 import bogdanov_takens_coefficients, cusp_coefficient
from .normal_forms_gh import second_lyapunov

__all__ = [
    "ContinuationError", "LocationError", "NoConvergenceError", "ProblemDefinitionError", "SingularSystemError",
    "StepSizeTooSmallError", "TimeLimitError", "ContinuationSettings", "ContinuationProblem", "Branch", "BranchPoint", "PointKind",
    "SpecialPoint", "TerminationReason", "Analysis", "CurveSystem", "CurveTracer", "merge_directions",
    "EquilibriumSystem", "continue_equilibrium", "equilibrium_run", "first_lyapunov", "fold_coefficient",
    "cusp_coefficient", "bogdanov_takens_coefficients", "second_lyapunov", "read_export",
]

from .branch_switch import branch_tangents, switch_branch  # noqa: E402

__all__ += ["branch_tangents", "switch_branch"]

from .codim2 import FoldCurveSystem, HopfCurveSystem, continue_fold_curve, continue_hopf_curve  # noqa: E402

__all__ += ["FoldCurveSystem", "HopfCurveSystem", "continue_fold_curve", "continue_hopf_curve"]

from .limit_cycles import LimitCycleSystem, continue_limit_cycles, continue_limit_cycles_from_orbit  # noqa: E402

__all__ += ["LimitCycleSystem", "continue_limit_cycles", "continue_limit_cycles_from_orbit"]
