"""Branch switching at a pitchfork: the new branch is x^2 = mu."""

import numpy as np

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_equilibrium, switch_branch

from models import pitchfork


def test_pitchfork_bp_and_switch():
    pb = ContinuationProblem(pitchfork, [0.0, 0.0], [-0.5], ["mu"], free="mu")
    st = ContinuationSettings(bounds={"mu": (-1, 1)})
    br = continue_equilibrium(pb, settings=st)
    bps = br.special("BP")
    assert len(bps) == 1 and abs(bps[0].p[0]) < 1e-10
    new = switch_branch(pb, br, bps[0], settings=st.copy(max_points=100, bounds={"mu": (-1, 0.8)}),
                        both_directions=True)
    x, mu = new.x[:, 0], new.p[:, 0]
    assert np.allclose(x ** 2, mu, atol=1e-7)
    assert x.max() > 0.8 and x.min() < -0.8           # both halves x = +-sqrt(mu)
    assert np.allclose(new.x[:, 1], 0, atol=1e-10)
    assert all(pt.n_unstable == 0 for pt in new if pt.p[0] > 1e-3)   # supercritical pitchfork: stable


def test_transcritical_switch():
    # x' = mu x - x^2 (+ y' = -y): branches x = 0 and x = mu cross at 45 degrees
    f = lambda u, p: np.array([p[0] * u[0] - u[0] ** 2, -u[1]])  # noqa: E731
    pb = ContinuationProblem(f, [0.0, 0.0], [-0.5], ["mu"], free="mu")
    st = ContinuationSettings(bounds={"mu": (-0.6, 0.6)})
    br = continue_equilibrium(pb, settings=st)
    bp = br.special("BP")[0]
    new = switch_branch(pb, br, bp, settings=st, both_directions=True)
    assert np.allclose(new.x[:, 0], new.p[:, 0], atol=1e-8)
    assert new.p[:, 0].min() < -0.5 and new.p[:, 0].max() > 0.5
