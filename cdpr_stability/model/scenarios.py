"""The paper's Fig. 3 time responses: steps x_r ∈ {0.01, 0.1, 0.3} m from the centre at rest,
PID (ω0 = 0.5 rad/s) and PD (ω0 = 0.8 rad/s)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .closed_loop import ClosedLoop
from .controllers import ControllerKind
from .parameters import CDPRParams
from .simulate import SimulationResult, simulate

#: Study frequencies of the paper (MODEL.md "Parameters").
STUDY_OMEGA0 = {ControllerKind.PID: 0.5, ControllerKind.PD: 0.8}
FIG3_STEPS = (0.01, 0.1, 0.3)


@dataclass(frozen=True)
class StepScenario:
    """A step of the reference to (x_step, y_step) from the centre at rest."""

    name: str
    kind: ControllerKind
    omega0: float
    x_step: float
    y_step: float = 0.0
    t_end: float = 60.0

    @property
    def q_ref(self) -> np.ndarray:
        return np.array([self.x_step, self.y_step])


def fig3_scenarios(t_end: float = 60.0) -> list[StepScenario]:
    """The six Fig. 3 scenarios (3 step sizes × {PID, PD}), PID first."""
    out = []
    for kind in (ControllerKind.PID, ControllerKind.PD):
        for x in FIG3_STEPS:
            out.append(StepScenario(f"fig3_{kind.value}_x{x:g}", kind, STUDY_OMEGA0[kind], x, 0.0, t_end))
    return out


def run_scenario(spec: StepScenario, params: CDPRParams | None = None, *, n_samples: int = 601,
                 **simulate_kwargs) -> SimulationResult:
    """Simulate one scenario (defaults: Table I parameters, ``n_samples`` output points)."""
    cl = ClosedLoop(params if params is not None else CDPRParams(), spec.kind, spec.omega0)
    x0 = np.zeros(cl.n_states)
    t_eval = np.linspace(0.0, spec.t_end, n_samples) if n_samples else None
    return simulate(cl, x0, spec.q_ref, spec.t_end, t_eval=t_eval, **simulate_kwargs)
