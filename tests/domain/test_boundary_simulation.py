"""Time simulations just inside / outside boundary points."""

import numpy as np

from cdpr_stability.domain import ray_oracle
from cdpr_stability.model import simulate
from cdpr_stability.model.simulate import TerminationReason


def test_pd_fold_inside_settles_outside_diverges(loops):
    cl = loops["pd"]
    orc = ray_oracle(cl, 0.0, tol=1e-9)
    e = np.array([1.0, 0.0])
    x0 = np.zeros(cl.n_states)
    inside = simulate(cl, x0, (orc.r - 2e-3) * e, 200.0, rtol=1e-8, atol=1e-10)
    assert inside.termination is TerminationReason.COMPLETED
    xeq = cl.solve_equilibrium((orc.r - 2e-3) * e, guess=orc.state)
    assert np.linalg.norm(inside.final_state[:2] - xeq[:2]) < 1e-3
    outside = simulate(cl, x0, (orc.r + 2e-3) * e, 400.0, rtol=1e-8, atol=1e-10)
    # the platform runs off toward a winder / out of the triangle
    moved = np.linalg.norm(outside.states[-1, :2] - orc.state[:2])
    assert outside.termination is not TerminationReason.COMPLETED or moved > 0.2


def test_pid_hopf_inside_decays_outside_grows(loops):
    cl = loops["pid"]
    orc = ray_oracle(cl, 0.0, tol=1e-9)
    e = np.array([1.0, 0.0])
    for dr, grows in ((-0.02, False), (0.02, True)):
        q = (orc.r + dr) * e
        xeq = cl.equilibrium_guess(q)
        x0 = xeq.copy()
        x0[0] += 1e-3
        t = np.linspace(0, 300, 6001)
        sim = simulate(cl, x0, q, 300.0, t_eval=t, rtol=1e-9, atol=1e-12)
        dev = np.linalg.norm(sim.states[:, :2] - xeq[:2], axis=1)
        n = len(dev)
        early, late = dev[: n // 6].max(), dev[-n // 6:].max()
        assert (late > 2 * early) if grows else (late < 0.5 * early), (dr, early, late)
