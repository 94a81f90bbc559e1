"""Offline simulation with scipy ``solve_ivp`` (tight tolerances) and event detection.

Terminal events: the platform comes within ``winder_radius`` of a winder (d_k = r_w), or leaves the
triangle (edge distance = ``workspace_margin``).  Non-terminal: a cable goes slack (Γ_k crosses
``gamma_min`` downward) or becomes taut again (upward).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .closed_loop import ClosedLoop
from .geometry import edge_distances
from .integrators import DEFAULT_WINDER_RADIUS


class TerminationReason(str, enum.Enum):
    COMPLETED = "completed"
    WINDER_REACHED = "winder_reached"
    LEFT_WORKSPACE = "left_workspace"
    FAILED = "failed"


class EventKind(str, enum.Enum):
    WINDER_REACHED = "winder_reached"
    LEFT_WORKSPACE = "left_workspace"
    CABLE_SLACK = "cable_slack"
    CABLE_TAUT = "cable_taut"


@dataclass(frozen=True)
class SimulationEvent:
    """One detected event; ``index`` is the winder / edge / cable number (0-based)."""

    kind: EventKind
    time: float
    index: int
    state: np.ndarray


@dataclass(frozen=True)
class SimulationResult:
    """t (N,), states (N, n), tensions (N, 3) [N, commanded Γ/R], events in time order."""

    t: np.ndarray
    states: np.ndarray
    tensions: np.ndarray
    events: tuple[SimulationEvent, ...]
    termination: TerminationReason
    q_ref: np.ndarray
    message: str = ""

    @property
    def final_state(self) -> np.ndarray:
        return self.states[-1]

    def events_of(self, kind: EventKind) -> list[SimulationEvent]:
        return [e for e in self.events if e.kind is kind]


def simulate(closed_loop: ClosedLoop, x0: np.ndarray, q_ref, t_end: float, *, t_eval: np.ndarray | None = None,
             max_step: float = np.inf, rtol: float = 1e-10, atol: float = 1e-12,
             winder_radius: float = DEFAULT_WINDER_RADIUS, workspace_margin: float = 0.0,
             gamma_min: float = 0.0, unilateral_cables: bool = False, method: str = "DOP853") -> SimulationResult:
    """Integrate ẋ = f(x, q_r) from x0 over [0, t_end]; see the module docstring for the events."""
    q_ref = np.asarray(q_ref, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (closed_loop.n_states,):
        raise ValueError(f"x0 must have shape ({closed_loop.n_states},), got {x0.shape}")
    w = closed_loop.winders

    def fun(_t, x):
        return closed_loop.rhs(x, q_ref, unilateral=unilateral_cables)

    events, kinds = [], []
    for k in range(3):
        def ev_w(_t, x, k=k):
            dx, dy = x[0] - w[k, 0], x[1] - w[k, 1]
            return dx * dx + dy * dy - winder_radius * winder_radius
        ev_w.terminal, ev_w.direction = True, -1
        events.append(ev_w)
        kinds.append((EventKind.WINDER_REACHED, k))
    for k in range(3):
        def ev_e(_t, x, k=k):
            return edge_distances(x[0:2], w)[k] - workspace_margin
        ev_e.terminal, ev_e.direction = True, -1
        events.append(ev_e)
        kinds.append((EventKind.LEFT_WORKSPACE, k))
    for k in range(3):
        def ev_t(_t, x, k=k):
            return closed_loop.winding_torques(x, q_ref)[k] - gamma_min
        ev_t.terminal, ev_t.direction = False, 0
        events.append(ev_t)
        kinds.append((EventKind.CABLE_SLACK, k))

    sol = solve_ivp(fun, (0.0, float(t_end)), x0, method=method, t_eval=t_eval, events=events, rtol=rtol,
                    atol=atol, max_step=max_step)
    found: list[SimulationEvent] = []
    for (kind, k), times, states in zip(kinds, sol.t_events, sol.y_events):
        for te, xe in zip(times, states):
            if kind is EventKind.CABLE_SLACK:
                # Direction from the torque's slope: going down = slack, going up = taut again.
                slope = float(closed_loop.winding_torques(fun(te, xe) * 1e-6 + xe, q_ref)[k] - gamma_min)
                kind_here = EventKind.CABLE_SLACK if slope < 0 else EventKind.CABLE_TAUT
            else:
                kind_here = kind
            found.append(SimulationEvent(kind_here, float(te), k, np.array(xe)))
    found.sort(key=lambda e: e.time)
    if sol.status == 1:
        terminal = [e for e in found if e.kind in (EventKind.WINDER_REACHED, EventKind.LEFT_WORKSPACE)]
        reason = TerminationReason(terminal[-1].kind.value) if terminal else TerminationReason.FAILED
    elif sol.status == 0:
        reason = TerminationReason.COMPLETED
    else:
        reason = TerminationReason.FAILED
    t_out, states = sol.t.copy(), sol.y.T.copy()
    if sol.status == 1 and sol.t_events is not None:
        # With t_eval the terminal point is not in sol.y; append it so the trajectory ends at the event.
        last = max(found, key=lambda e: e.time) if found else None
        if last is not None and (len(t_out) == 0 or last.time > t_out[-1]):
            t_out = np.append(t_out, last.time)
            states = np.vstack([states.reshape(-1, x0.size), last.state[None, :]])
    tensions = closed_loop.cable_tensions(states, q_ref, unilateral=unilateral_cables) if len(states) else np.empty((0, 3))
    return SimulationResult(t_out, states, tensions, tuple(found), reason, q_ref, sol.message)
