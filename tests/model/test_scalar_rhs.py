"""The real-time integrator's float field equals the numpy closed loop (both controllers, both cable models)."""

import numpy as np
import pytest

from cdpr_stability.model import CDPRParams, ClosedLoop


@pytest.mark.parametrize("kind, omega0", [("pd", 0.8), ("pid", 0.5), ("pid", 2.0)])
@pytest.mark.parametrize("unilateral", [False, True])
def test_plant_field_matches_closed_loop(kind, omega0, unilateral):
    closed_loop = ClosedLoop(CDPRParams(), kind, omega0)
    rng = np.random.default_rng(3)
    for _ in range(50):
        state = rng.normal(scale=[0.2, 0.2, 0.5, 0.5, 1.0, 1.0])[: closed_loop.n_states]
        q_ref = rng.normal(scale=0.2, size=2)
        expected = closed_loop.rhs(state, q_ref, unilateral=unilateral)
        padded = np.zeros(6)
        padded[: state.size] = state
        got = np.array(closed_loop.equations.plant_field(tuple(q_ref), unilateral)(*padded))[: state.size]
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
