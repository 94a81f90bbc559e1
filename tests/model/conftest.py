"""Helpers shared by the model tests."""

import numpy as np
import pytest


def assert_same_spectrum(actual, expected, atol):
    """Multiset equality of eigenvalues: greedy nearest matching (sorting complex numbers whose real
    parts agree only to rounding is order-unstable)."""
    remaining = list(np.asarray(actual, dtype=complex))
    assert len(remaining) == len(expected)
    for e in np.asarray(expected, dtype=complex):
        dist = [abs(a - e) for a in remaining]
        j = int(np.argmin(dist))
        assert dist[j] <= atol, f"eigenvalue {e} not found in {actual} (closest off by {dist[j]:.3g})"
        remaining.pop(j)


@pytest.fixture
def same_spectrum():
    return assert_same_spectrum
