"""Continuation settings with MatCont-like meaning and defaults (snake_case names).

=====================  ===================  =========  =============================================
attribute              MatCont name         default    meaning
=====================  ===================  =========  =============================================
``init_step``          InitStepsize         0.01       first arclength step
``min_step``           MinStepsize          1e-5       step below which the run stops (typed error /
                                                       termination reason, see ``raise_on_failure``)
``max_step``           MaxStepsize          0.1        largest arclength step
``max_points``         MaxNumPoints         300        points per direction (start point included)
``max_newton_iters``   MaxNewtonIters       3          corrector iterations with a fresh Jacobian;
                                                       later ones reuse it (Newton-chord); on
                                                       equilibrium curves they follow one chord
                                                       iteration with the last point's Jacobian
``max_corr_iters``     MaxCorrIters         10         corrector iterations in total
``fun_tol``            FunTolerance         1e-6       ``|F| <`` for convergence
``var_tol``            VarTolerance         1e-6       ``|dz| <`` for convergence
``test_tol``           TestTolerance        1e-5       tolerance in test-function based decisions
                                                       (e.g. "is this eigenvalue pair imaginary?")
``backward``           Backward             False      start in the direction of decreasing free
                                                       parameter
``detect``             Singularities        all        set of special-point kinds to detect
``stop_at``            (AUTO's STOP)        none       set of kinds: the run ends at the first one
                                                       located (``termination = special_point``)
``user_functions``     Userfunctions        none       ``{name: g(x, p) -> float}``: zeros located as
                       (AUTO's UZR)                    ``UZ`` points (``data['function'] = name``) on
                                                       any curve; ``'UZ'`` in ``stop_at`` stops there
``compute_normal_forms`` (always in MatCont) True      l1 at H, fold coefficient at LP, ...
=====================  ===================  =========  =============================================

Further engine knobs: ``bounds`` (``{name: (lo, hi)}`` for free parameters, the run stops with an
``EP`` located exactly on the bound), ``max_retries`` (failed corrections per step before giving up),
``step_increase`` / ``step_decrease`` (factors), ``easy_iters`` (grow the step when the corrector
needed at most this many iterations), ``min_tangent_cos`` (reject a step whose tangent turned by more
than arccos of this; avoids branch jumping), ``locate_tol`` (arclength tolerance when locating special
points; 1e-11 gives parameter errors far below 1e-8), ``closed_tol`` (distance to the start point
that counts as having closed the curve; ``None`` = automatic), ``raise_on_failure``,
``one_sided_gradients`` (fold / Hopf curves: the second-derivative rows of the Jacobian by one-sided
differences from the known Jacobian, one evaluation per direction instead of two; relative error
~1e-8, which only affects Newton's convergence rate and the tangent at that level).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable


@dataclass
class ContinuationSettings:
    """MatCont-like continuation settings; see the module docstring for the table of names."""

    init_step: float = 0.01
    min_step: float = 1e-5
    max_step: float = 0.1
    max_points: int = 300
    max_newton_iters: int = 3
    max_corr_iters: int = 10
    fun_tol: float = 1e-6
    var_tol: float = 1e-6
    test_tol: float = 1e-5
    backward: bool = False
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    max_retries: int = 40
    step_increase: float = 1.3
    step_decrease: float = 0.5
    easy_iters: int = 3
    min_tangent_cos: float = 0.9
    locate_tol: float = 1e-11
    closed_tol: float | None = None
    detect: frozenset[str] | None = None
    stop_at: frozenset[str] = frozenset()
    user_functions: dict[str, Callable] = field(default_factory=dict)
    compute_normal_forms: bool = True
    detect_closed: bool = True
    raise_on_failure: bool = False
    max_start_iters: int = 20
    max_time_s: float | None = None
    one_sided_gradients: bool = True

    def copy(self, **changes) -> "ContinuationSettings":
        """A copy with some fields changed (``settings.copy(max_points=50)``)."""
        return replace(self, **changes)

    def detects(self, kind: str) -> bool:
        """Whether special points of ``kind`` ('LP', 'H', ...) are to be detected."""
        return self.detect is None or kind in self.detect
