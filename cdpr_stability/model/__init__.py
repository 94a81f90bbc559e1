"""Pure-Python physics core of the planar 3-cable CDPR (MODEL.md): parameters, geometry, PD/PID
controller synthesis, the closed-loop equations written once (:mod:`.equations`: f, analytic Jacobians and
the scalar fast paths generated from one program), tension feasibility,
a fixed-step RK4 simulator and offline ``solve_ivp`` simulations. No ROS imports here.

Corrections to the paper (StabCont, sections III-IV) implemented here, per MODEL.md:
1. Plant force is −J(q)ᵀΓ (cables pull toward their winders), not +J(q, q̇)ᵀΓ.
2. PD proportional gain uses K0 (the tension stiffness 1.5 C_moy/R I₂), not an undefined K.
3. PID derivative gain uses a2 (not a1).
4. PID integral gain is −P a0 M0 with İ = q − q_r (the printed J0ᵀ† a0 J0ᵀ† M0 has impossible shapes).
5. PID a1 = ω0² + 2ξω0γ (the printed ω0(2ξγ + ω0²) is dimensionally wrong).
6. The nominal poles' real part is −ξω0.
The paper's headline numbers (Hopf at 0.234, PD fold at 0.144) are not reproduced by this model:
here PID loses stability by Hopf at x_r ≈ 0.127 and the PD folds at x_r ≈ 0.126 on the +x ray.
"""

from .closed_loop import ClosedLoop
from .controllers import ControllerDesign, ControllerKind, Gains, design_controller, synthesise_gains
from .equations import LoopEquations
from .errors import EquilibriumNotFoundError, ModelError, ModelParameterError
from .geometry import (cable_lengths, cable_vectors, distance_to_boundary, edge_distances, inside_workspace,
                       jdot_qdot, kinematic_jacobian, rotation_matrix)
from .integrators import DEFAULT_WINDER_RADIUS, FixedStepIntegrator, IntegratorStatus
from .parameters import DEFAULT_WINDERS, CDPRParams, validate_omega0
from .plant import mass_matrix, plant_acceleration
from .scenarios import FIG3_STEPS, STUDY_OMEGA0, StepScenario, fig3_scenarios, run_scenario
from .simulate import EventKind, SimulationEvent, SimulationResult, TerminationReason, simulate
from .tensions import slack_cables, tension_feasible, tension_margin, tensions_from_torques
from .vector_field import PARAM_NAMES, CDPRVectorField, vector_field

__all__ = [
    "CDPRParams", "DEFAULT_WINDERS", "validate_omega0",
    "ModelError", "ModelParameterError", "EquilibriumNotFoundError",
    "cable_vectors", "cable_lengths", "kinematic_jacobian", "jdot_qdot", "edge_distances",
    "distance_to_boundary", "inside_workspace", "rotation_matrix",
    "ControllerKind", "ControllerDesign", "Gains", "design_controller", "synthesise_gains",
    "plant_acceleration", "mass_matrix",
    "ClosedLoop", "LoopEquations",
    "CDPRVectorField", "vector_field", "PARAM_NAMES",
    "tension_feasible", "tension_margin", "tensions_from_torques", "slack_cables",
    "FixedStepIntegrator", "IntegratorStatus", "DEFAULT_WINDER_RADIUS",
    "simulate", "SimulationResult", "SimulationEvent", "EventKind", "TerminationReason",
    "StepScenario", "fig3_scenarios", "run_scenario", "FIG3_STEPS", "STUDY_OMEGA0",
]
