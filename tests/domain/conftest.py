"""Shared, once-per-session domain computations for the paper's two cases."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.domain import compute_domain
from cdpr_stability.model import CDPRParams, ClosedLoop

CASES = {"pid": 0.5, "pd": 0.8}


@pytest.fixture(scope="session")
def params() -> CDPRParams:
    return CDPRParams()


@pytest.fixture(scope="session")
def loops(params):
    return {k: ClosedLoop(params, k, w) for k, w in CASES.items()}


@pytest.fixture(scope="session")
def domains(params):
    return {k: compute_domain(params, k, w) for k, w in CASES.items()}


@pytest.fixture
def computations(monkeypatch) -> list[tuple]:
    """The domain computations :func:`load_or_compute` starts during the test, one (args, kwargs) each: the
    real :func:`compute_domain` wrapped where load_or_compute calls it, so a hit that recomputed is seen."""
    from cdpr_stability.domain import artifact

    calls: list[tuple] = []
    real = artifact.compute_domain

    def counted(*args, **kwargs):
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    monkeypatch.setattr(artifact, "compute_domain", counted)
    return calls
