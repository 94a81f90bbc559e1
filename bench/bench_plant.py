"""Plant real-time factor at a 1 kHz step (target >= 50x), against a baseline in the same run.

Baseline: the same RK4 written naively on ClosedLoop.rhs (new arrays at every stage), i.e. what a
node would do without the preallocated FixedStepIntegrator. Prints one table.
"""

from __future__ import annotations

import time

import numpy as np

from cdpr_stability.model import CDPRParams, ClosedLoop, FixedStepIntegrator

SIM_SECONDS = 20.0
DT = 1e-3


def naive_rk4(closed_loop: ClosedLoop, q_ref: np.ndarray, steps: int) -> np.ndarray:
    x = np.zeros(closed_loop.n_states)
    for _ in range(steps):
        k1 = closed_loop.rhs(x, q_ref)
        k2 = closed_loop.rhs(x + 0.5 * DT * k1, q_ref)
        k3 = closed_loop.rhs(x + 0.5 * DT * k2, q_ref)
        k4 = closed_loop.rhs(x + DT * k3, q_ref)
        x = x + DT / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def main() -> None:
    steps = int(SIM_SECONDS / DT)
    q_ref = np.array([0.05, 0.02])
    print(f"{'controller':10} {'integrator':22} {'wall s':>8} {'RTF':>8} {'ratio':>7}  target RTF >= 50")
    for kind, omega0 in (("pid", 0.5), ("pd", 0.8)):
        closed_loop = ClosedLoop(CDPRParams(), kind, omega0)
        start = time.perf_counter()
        reference = naive_rk4(closed_loop, q_ref, steps)
        baseline = time.perf_counter() - start
        integrator = FixedStepIntegrator(closed_loop, q_ref=q_ref)
        start = time.perf_counter()
        for _ in range(steps):
            integrator.step(DT)
        ours = time.perf_counter() - start
        assert np.allclose(integrator.state, reference, atol=1e-12), "integrators disagree"
        print(f"{kind:10} {'naive RK4 (baseline)':22} {baseline:8.3f} {SIM_SECONDS / baseline:8.1f} {1.0:7.2f}")
        print(f"{kind:10} {'FixedStepIntegrator':22} {ours:8.3f} {SIM_SECONDS / ours:8.1f} {baseline / ours:7.2f}")


if __name__ == "__main__":
    main()
