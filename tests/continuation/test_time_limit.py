"""A run that keeps failing is stopped by max_time_s: typed error or TIME_LIMIT termination, in bounded time."""

import time

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, TerminationReason, TimeLimitError,
                                         continue_equilibrium)


def slow_circle(x, p):
    """x² + μ² = 1, made slow (10 ms per evaluation) so that the budget is hit after a few points."""
    time.sleep(0.01)
    return np.array([x[0] ** 2 + p[0] ** 2 - 1.0])


def test_time_limit_ends_the_branch_with_its_reason():
    problem = ContinuationProblem(slow_circle, x0=[1.0], p0=[0.0], param_names=["mu"])
    settings = ContinuationSettings(max_time_s=0.5, max_step=0.01, init_step=0.01, max_points=10_000)
    start = time.monotonic()
    branch = continue_equilibrium(problem, free="mu", settings=settings)
    assert time.monotonic() - start < 5.0
    assert branch.termination is TerminationReason.TIME_LIMIT
    assert "time limit of 0.5 s exceeded" in branch.message
    assert 1 < len(branch.points) < 10_000


def test_time_limit_raises_when_asked():
    problem = ContinuationProblem(slow_circle, x0=[1.0], p0=[0.0], param_names=["mu"])
    settings = ContinuationSettings(max_time_s=0.3, max_step=0.01, init_step=0.01, max_points=10_000,
                                    raise_on_failure=True)
    with pytest.raises(TimeLimitError, match="time limit"):
        continue_equilibrium(problem, free="mu", settings=settings)
