"""Pure-Python physics core of the planar 3-cable CDPR (MODEL.md): parameters, geometry, PD/PID
controller synthesis, closed-loop vector field with analytic Jacobians, tension feasibility,
a fixed-step RK4 simulator and offline ``solve_ivp`` simulations. No ROS imports here."""

from .closed_loop import ClosedLoop
from .controllers import ControllerDesign, ControllerKind, Gains, design_controller, synthesise_gains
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
    "ClosedLoop",
    "CDPRVectorField", "vector_field", "PARAM_NAMES",
    "tension_feasible", "tension_margin", "tensions_from_torques", "slack_cables",
    "FixedStepIntegrator", "IntegratorStatus", "DEFAULT_WINDER_RADIUS",
    "simulate", "SimulationResult", "SimulationEvent", "EventKind", "TerminationReason",
    "StepScenario", "fig3_scenarios", "run_scenario", "FIG3_STEPS", "STUDY_OMEGA0",
]
