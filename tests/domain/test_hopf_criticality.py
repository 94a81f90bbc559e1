"""PID Hopf criticality checked by simulation, independently of the engine's l1.

The engine's l1 says: supercritical on +x (l1 < 0), subcritical on +y (l1 > 0; GH at φ ≈ 80.4°, 99.6°).
Near a Hopf point the amplitude a of the oscillation obeys ȧ ≈ (μ + l a²) a (l ∝ l1), so independently
of any normal-form computation:
* just outside (μ > 0): l < 0 → a saturates at a small amplitude ∝ √μ (stable cycle); l > 0 → runaway;
* just inside (μ < 0): the effective decay rate |μ + l a²| grows with the amplitude if l < 0 and shrinks
  if l > 0 (in the subcritical case an unstable cycle sits at a = √(−μ/l); here l1 is small and that
  cycle is larger than 0.1 m even at 0.2 % inside, so perturbations up to 0.1 m still decay — but more
  slowly the larger they are).
Perturbations are along a generic direction (on +y a symmetric one would not excite the critical,
antisymmetric, mode).
"""

import numpy as np
import pytest

from cdpr_stability.domain import ray_oracle
from cdpr_stability.model import simulate
from cdpr_stability.model.simulate import TerminationReason

DIRECTION = np.array([0.6, 0.8])


def _run(cl, phi, f, amp, T):
    o = ray_oracle(cl, phi, tol=1e-9)
    q = f * o.r * np.array([np.cos(phi), np.sin(phi)])
    xeq = cl.equilibrium_guess(q)
    x0 = xeq.copy()
    x0[0:2] += amp * DIRECTION
    sim = simulate(cl, x0, q, T, t_eval=np.linspace(0, T, int(T) + 1), rtol=1e-8, atol=1e-11)
    dev = np.linalg.norm(sim.states[:, :2] - xeq[:2], axis=1)
    n = len(dev)
    windows = np.array([dev[k * n // 8:(k + 1) * n // 8].max() for k in range(8)])
    return sim.termination, windows


@pytest.mark.parametrize("f", [1.01, 1.03])
def test_outside_supercritical_x_saturates_subcritical_y_runs_away(loops, f):
    cl = loops["pid"]
    term, w = _run(cl, 0.0, f, 1e-3, 4000.0)
    assert term is TerminationReason.COMPLETED
    assert w[-1] < 0.2 and abs(w[-1] - w[-2]) < 0.05 * w[-1]          # a small stable cycle
    term, w = _run(cl, np.pi / 2, f, 1e-3, 4000.0)
    assert term is not TerminationReason.COMPLETED or w[-1] > 0.3      # no small stable cycle: runaway


def test_inside_decay_rate_versus_amplitude(loops):
    cl = loops["pid"]
    ratios = {}
    for phi in (0.0, np.pi / 2):
        for amp in (0.01, 0.1):
            term, w = _run(cl, phi, 0.998, amp, 2000.0)
            assert term is TerminationReason.COMPLETED and w[-1] < w[0]    # stable: everything decays
            ratios[phi, amp] = w[-1] / w[0]
    assert ratios[0.0, 0.1] < ratios[0.0, 0.01]                # +x: larger oscillations decay faster (l < 0)
    assert ratios[np.pi / 2, 0.1] > ratios[np.pi / 2, 0.01]    # +y: larger oscillations decay slower (l > 0)
