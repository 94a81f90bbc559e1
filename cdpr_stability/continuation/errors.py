"""Typed errors of the continuation engine.

Every error carries *where* (state, parameters) and *why* (residual, step size, iteration count)
both as attributes and in its message, so that a failed run can be diagnosed from the traceback.
"""

from __future__ import annotations

import numpy as np


def _fmt(v) -> str:
    if v is None:
        return "?"
    a = np.atleast_1d(np.asarray(v, dtype=float))
    if a.size > 8:
        return np.array2string(a[:8], precision=6) + f"... ({a.size} entries)"
    return np.array2string(a, precision=8)


class ContinuationError(RuntimeError):
    """Base class of all errors raised by :mod:`cdpr_stability.continuation`."""


class ProblemDefinitionError(ContinuationError, ValueError):
    """The problem is ill-defined (wrong shapes, unknown parameter name, non-finite f at x0...)."""


class NoConvergenceError(ContinuationError):
    """Newton did not converge (typically at the starting point).

    Attributes: ``x``, ``p`` (last iterate), ``residual`` (norm of f there), ``iterations``, ``stage``.
    """

    def __init__(self, stage: str, x=None, p=None, residual: float = float("nan"), iterations: int = 0,
                 detail: str = "") -> None:
        self.stage, self.x, self.p = stage, x, p
        self.residual, self.iterations = float(residual), int(iterations)
        msg = (f"{stage}: Newton did not converge after {iterations} iterations; "
               f"residual |f| = {self.residual:.3e} at x = {_fmt(x)}, p = {_fmt(p)}")
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


class StepSizeTooSmallError(ContinuationError):
    """The corrector kept failing until the step size dropped below ``min_step``.

    Raised only when no usable branch exists yet (only the start point was computed) or when
    ``ContinuationSettings.raise_on_failure`` is set; otherwise the branch ends with
    ``TerminationReason.STEP_TOO_SMALL`` and this error's message in ``Branch.message``.
    Attributes: ``x``, ``p`` (last accepted point), ``step``, ``free_value`` (free parameter value(s)).
    """

    def __init__(self, x=None, p=None, step: float = float("nan"), free_value=None, reason: str = "") -> None:
        self.x, self.p, self.step, self.free_value = x, p, float(step), free_value
        msg = (f"step size {self.step:.3e} below the minimum at free parameter = {_fmt(free_value)} "
               f"(x = {_fmt(x)}, p = {_fmt(p)})")
        if reason:
            msg += f"; last failure: {reason}"
        super().__init__(msg)


class SingularSystemError(ContinuationError):
    """A linear system that must be regular was singular (e.g. a degenerate starting tangent)."""


class LocationError(ContinuationError):
    """A special point was bracketed but could not be located."""


class TimeLimitError(ContinuationError):
    """The run exceeded ``ContinuationSettings.max_time_s`` (with the last accepted point)."""

    def __init__(self, seconds: float, x=None, p=None, free_value=None, steps: int = 0) -> None:
        self.seconds, self.x, self.p, self.free_value, self.steps = float(seconds), x, p, free_value, steps
        super().__init__(f"time limit of {self.seconds:g} s exceeded after {steps} accepted points, at free "
                         f"parameter = {_fmt(free_value)} (x = {_fmt(x)}, p = {_fmt(p)})")
