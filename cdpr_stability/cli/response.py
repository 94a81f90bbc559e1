"""The verdict of ``simulate``: what a time response means, judged from the model first.

A trajectory alone cannot tell "decaying slowly" from "settling on a limit cycle", nor "not yet
converged" from "drifting away", within a finite duration.  The equilibrium connected to the centre
and its eigenvalues can: a stable equilibrium is where the response goes (unless the start is outside
its basin), an unstable one is never settled on, and no equilibrium at all (past a fold) means a drift.
The trajectory then says how far along it is (envelope of the deviation, window by window).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from cdpr_stability.model import ClosedLoop
    from cdpr_stability.model.simulate import SimulationResult

#: deviation from the equilibrium [m] under which the response counts as settled
SETTLE_TOL = 1e-6
#: |Im λ| [rad/s] below which the slowest mode is taken as real (no oscillation)
REAL_TOL = 1e-6
#: bounds of a duration chosen from the slowest mode [s]
AUTO_DURATION = (20.0, 3000.0)
#: a relative envelope change per window below this is a sustained (neither growing nor decaying) oscillation
SUSTAINED_PER_WINDOW = 0.01

WORDS = {
    "settled": "settled",
    "converging": "converging (not yet settled)",
    "oscillating_decaying": "oscillating, decaying (not yet settled)",
    "oscillating_sustained": "oscillating, sustained (a limit cycle around the unstable equilibrium)",
    "oscillating_growing": "oscillating, growing",
    "drifting_away": "drifting away",
    "at_unstable_equilibrium": "at the unstable equilibrium (its unstable mode was not excited)",
    "winder_reached": "reached a winder",
    "left_workspace": "left the workspace",
    "failed": "integration failed",
}


@dataclass
class Equilibrium:
    """The equilibrium connected to the centre at q_r (None: the branch ends before q_r, a fold) and
    its eigenvalues, the slowest (largest real part) first."""

    state: np.ndarray | None
    eigenvalues: np.ndarray = field(default_factory=lambda: __import__("numpy").zeros(0, complex))

    @property
    def stable(self) -> bool | None:
        return None if self.state is None else bool(self.eigenvalues[0].real < 0)

    @property
    def slowest(self) -> complex | None:
        return None if self.state is None else complex(self.eigenvalues[0])


def connected_equilibrium(cl: "ClosedLoop", q_ref: "np.ndarray", steps: int = 60) -> Equilibrium:
    """Newton along the segment 0 → q_r from the centre's equilibrium, refusing a jump to another branch
    (a large step or a residual above 1e-10: beyond a fold the connected branch does not exist).  A
    branch point is passed (the branch goes on, unstable), so det ∂f/∂x is not required to keep its sign."""
    import numpy as np

    from cdpr_stability.model import EquilibriumNotFoundError

    q_ref = np.asarray(q_ref, dtype=float)
    x = np.zeros(cl.n_states)
    jump = max(20.0 * float(np.hypot(*q_ref)) / steps, 1e-3)
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        q = s * q_ref
        try:
            xn = cl.solve_equilibrium(q, guess=x)
        except EquilibriumNotFoundError:
            return Equilibrium(None)
        if (float(np.hypot(*(xn[0:2] - x[0:2]))) > jump
                or float(np.max(np.abs(cl.rhs(xn, q)))) > 1e-10):
            return Equilibrium(None)
        x = xn
    ev = cl.eigenvalues(x, q_ref)
    return Equilibrium(x, ev[np.argsort(-ev.real)])


def auto_duration(eq: Equilibrium) -> float:
    """Long enough for the slowest mode to decay (or grow) by e^12 and for 20 of its periods; no
    equilibrium: 120 s (the drift reaches a winder or the workspace edge well before)."""
    lo, hi = AUTO_DURATION
    if eq.state is None:
        return 120.0
    lam = eq.slowest
    sigma = max(abs(lam.real), 1e-9)
    period = 2 * math.pi / abs(lam.imag) if abs(lam.imag) > REAL_TOL else 0.0
    return float(min(max(12.0 / sigma, 20.0 * period, lo), hi))


@dataclass
class Verdict:
    outcome: str
    words: str
    growth_rate: float            # 1/s, of the deviation's envelope over the second half
    amplitude_early: float        # m, deviation envelope at the start of the second half
    amplitude_late: float         # m, over the last window
    oscillates: bool
    settle_time: float | None     # s, estimated time to a deviation of SETTLE_TOL (stable equilibrium only)
    window: float                 # s, the envelope's window


def _deviation(X: np.ndarray, centre: np.ndarray) -> np.ndarray:
    import numpy as np

    return np.hypot(X[:, 0] - centre[0], X[:, 1] - centre[1])


def _oscillates(P: np.ndarray) -> bool:
    """At least 4 sign changes of the deviation along its principal direction, counting only excursions
    above a fifth of the largest (the numerical noise of a monotone drift is not an oscillation)."""
    import numpy as np

    if len(P) < 8:
        return False
    D = P - P.mean(axis=0)
    _, _, vt = np.linalg.svd(D, full_matrices=False)
    s = D @ vt[0]
    big = np.abs(s) > 0.2 * np.max(np.abs(s))
    signs = np.sign(s[big])
    return int(np.count_nonzero(signs[1:] != signs[:-1])) >= 4


def classify(res: "SimulationResult", eq: Equilibrium) -> Verdict:
    """The outcome of a simulation ``res`` (model.SimulationResult) given the connected equilibrium."""
    import numpy as np

    t, X = res.t, res.states[:, 0:2]
    term = res.termination.value
    lam = eq.slowest
    if lam is not None and abs(lam.imag) > REAL_TOL:
        window = 2 * math.pi / abs(lam.imag)
    else:
        window = 0.0
    # at least 4 windows in the second half, whatever the period (a short --duration)
    span = t[-1] - t[0]
    window = min(max(window, span / 40.0), span / 8.0) if span > 0 else 1.0
    half = t >= t[0] + 0.5 * span
    centre = eq.state[0:2] if eq.state is not None else X[half].mean(axis=0)
    dev = _deviation(X, centre)
    edges = np.arange(t[half][0], t[-1] + window, window) if half.any() else np.array([t[0], t[-1]])
    env, tc = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (t >= a) & (t < b)
        if np.count_nonzero(m) >= 2:
            env.append(float(dev[m].max()))
            tc.append(0.5 * (a + b))
    env_a, tc_a = np.array(env), np.array(tc)
    if len(env_a) >= 2:
        growth = float(np.polyfit(tc_a, np.log(np.maximum(env_a, 1e-300)), 1)[0])
    else:
        growth = float("nan")
    a_early = float(env_a[0]) if env_a.size else float("nan")
    last = t >= t[-1] - window
    a_late = float(dev[last].max()) if last.any() else float("nan")
    osc = _oscillates(X[half])
    settle = None
    sustained = math.isfinite(growth) and abs(growth) * window < SUSTAINED_PER_WINDOW
    if term in ("winder_reached", "left_workspace", "failed"):
        outcome = term
    elif eq.state is None:
        outcome = "drifting_away"
    elif eq.stable:
        if a_late < SETTLE_TOL:
            outcome = "settled"
        elif not math.isfinite(growth) or (growth < 0 and not sustained):
            outcome = "oscillating_decaying" if osc and abs(lam.imag) > REAL_TOL else "converging"
            settle = float(t[-1] + math.log(a_late / SETTLE_TOL) / abs(lam.real))
        else:
            # a stable equilibrium the response does not approach: the start is outside its basin
            outcome = ("oscillating_growing" if growth > 0 and not sustained else "oscillating_sustained") if osc \
                else "drifting_away"
    else:
        if a_late < SETTLE_TOL:
            outcome = "at_unstable_equilibrium"
        elif osc:
            # an unstable equilibrium is never settled on: a decaying envelope is the approach to a limit cycle
            outcome = "oscillating_growing" if growth > 0 and not sustained else "oscillating_sustained"
        else:
            outcome = "drifting_away"
    words = WORDS[outcome]
    if outcome == "oscillating_sustained" and eq.stable:
        words = "oscillating, sustained (outside the stable equilibrium's basin of attraction)"
    return Verdict(outcome, words, growth, a_early, a_late, osc, settle, window)


def model_reason(eq: Equilibrium) -> str:
    """One clause on the equilibrium, for the verdict line."""
    if eq.state is None:
        return "no equilibrium connected to the centre at this reference (the branch ends at a fold before it)"
    lam = eq.slowest
    mode = f"{lam.real:+.3g} ± {abs(lam.imag):.3g}j 1/s" if abs(lam.imag) > REAL_TOL else f"{lam.real:+.3g} 1/s (real)"
    return f"equilibrium {'stable' if eq.stable else 'UNSTABLE'}, slowest mode λ = {mode}"
