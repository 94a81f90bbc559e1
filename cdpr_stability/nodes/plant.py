"""``plant`` node: the CDPR with its PD/PID controller, integrated in real time.

Subscribes ``reference`` (geometry_msgs/PointStamped, the reference in force, latched by the
monitor) and ``domain`` (DomainDescription, latched by the monitor); publishes ``state`` (PlantState)
and ``pose`` (PoseStamped) at ``rate_hz``, and ``configuration`` (PlantConfiguration, transient
local). Service ``reset`` (std_srvs/Trigger) puts the platform back at the centre at rest. Model
parameters can be changed at run time. A configuration runs only if its design point is usable
(:func:`~cdpr_stability.model.design_point.check_design_point`: at q_r = 0 the loop builds, the centre is
an equilibrium, asymptotically stable, every cable tension is > 0, and on the disc of 1e-4 of the farthest
winder's distance about it the equilibrium stays so: the monitor's domain contains it), so that the monitor
can serve it: otherwise a change is refused with the reason (one log line, the running configuration kept, nothing
republished) and a start-up configuration is exit 2 with one line. The declared ranges exclude what can
never pass (C_moy <= 0: no pretension, see the descriptor texts).

Defence in depth (:mod:`cdpr_stability.gate.plant_guard`): a reference is followed only if the
``monitor_node`` of the plant's namespace is the only publisher of ``reference`` and the reference
lies inside the latest domain that monitor published for the configuration the plant runs now.
Otherwise the last good reference stays in force, ``state.reference_status`` says why and a
rate-limited log line names the offending publisher.
"""

from __future__ import annotations

import math
import sys
import threading

import numpy as np
from cdpr_stability_msgs.msg import DomainDescription, PlantConfiguration, PlantState
from geometry_msgs.msg import PointStamped, PoseStamped
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rclpy.node import Node
from std_srvs.srv import Trigger

from cdpr_stability.gate.integrity import qualified_name
from cdpr_stability.gate.plant_guard import GuardDomain, Judgement, PlantReferenceGuard, ReferenceStatus
from cdpr_stability.model import ClosedLoop, ControllerKind, FixedStepIntegrator, IntegratorStatus, ModelError
from cdpr_stability.model.design_point import check_design_point
from cdpr_stability.model.parameters import CDPRParams, validate_omega0
from cdpr_stability.nodes.common import WORKSPACE_FRAME, run_node
from cdpr_stability.nodes.conversions import configuration_message
from cdpr_stability.nodes.descriptors import declare_float, declare_value
from cdpr_stability.nodes.throttle import ThrottledLog
from cdpr_stability.nodes.topics import CONFIGURATION, DOMAIN, LATCHED, POSE, REFERENCE, RESET, STATE

# ROS parameter name -> CDPRParams field
MODEL_PARAMETERS = {
    "mass": "m",
    "inertia": "inertia",
    "radius": "radius",
    "friction": "b",
    "damping_ratio": "xi",
    "mean_torque": "c_moy",
}
DYNAMIC_PARAMETERS = {"controller", "omega0", "unilateral_cables", *MODEL_PARAMETERS}
# The parameters the design-point check reads: a change of no other one (rate_hz, time_scale, unilateral_cables)
# leaves the running, already checked configuration as it is, so it is not checked again.
DESIGN_PARAMETERS = DYNAMIC_PARAMETERS - {"unilateral_cables"}
# How the design-point check names the model's fields in a reason: by their ROS parameter names.
CHECK_NAMES = {"omega0": "omega0", **{field: name for name, field in MODEL_PARAMETERS.items()}}

#: C_moy's lowest accepted value [N m]: the physical bound is C_moy > 0 (see mean_torque's description);
#: a ROS range is closed, so the bound is a small positive number.
MIN_MEAN_TORQUE = 1e-6
# ROS parameter -> [lowest, highest] accepted. A lower bound that is physical says why in DESCRIPTIONS;
# the upper bounds only keep the numbers sane. The ranges are not narrowed where only some combinations have no
# usable domain: at every corner of the box the centre passes (conditions 1-4 of the design-point check), and a
# combination whose domain is smaller than the check's disc is refused by it (tests/nodes/test_plant_design_point.py).
RANGES = {
    "omega0": (0.01, 20.0),
    "mass": (1e-3, 1e3),
    "inertia": (1e-9, 1.0),
    "radius": (1e-3, 1.0),
    "friction": (0.0, 1e3),
    "damping_ratio": (1e-3, 10.0),
    "mean_torque": (MIN_MEAN_TORQUE, 10.0),
}
DESCRIPTIONS = {
    "omega0": "Desired closed-loop natural frequency ω0 [rad/s]; > 0: the poles placed at the centre are "
              "−ξω0 ± jω0√(1−ξ²) (PID also −ξω0), stable only for ω0 > 0.",
    "mass": "Platform mass m [kg]; > 0.",
    "inertia": "Winder inertia I [kg m^2]; > 0.",
    "radius": "Winder radius R [m]; > 0 (a tension is a torque / R).",
    "friction": "Viscous friction b [N/(m/s)]; >= 0: a negative friction would feed energy in.",
    "damping_ratio": "Desired damping ratio ξ [-]; > 0: with ξ <= 0 the poles placed at the centre are not in "
                     "the left half-plane.",
    "mean_torque": "Constant winding torque C_moy added to every cable [N m]; > 0: at the centre the torques are "
                   "C_moy·1 projected onto the null space of J0ᵀ, a vector of positive entries when the origin is "
                   "inside the winder triangle, so every centre tension has the sign of C_moy and C_moy <= 0 "
                   "gives no pretension (cables would have to push).",
}

STATUS_CODES = {
    IntegratorStatus.OK: PlantState.STATUS_OK,
    IntegratorStatus.WINDER_REACHED: PlantState.STATUS_WINDER_REACHED,
    IntegratorStatus.LEFT_WORKSPACE: PlantState.STATUS_LEFT_WORKSPACE,
    IntegratorStatus.NON_FINITE: PlantState.STATUS_NON_FINITE,
}

USAGE = """plant: simulates the 3-cable CDPR with its PD or PID controller in real time.

  ros2 run cdpr_stability plant --ros-args -r __ns:=/cdpr -p controller:=pid -p omega0:=0.5

Topics: sub reference (PointStamped), domain (DomainDescription); pub state (PlantState),
pose (PoseStamped), configuration (PlantConfiguration, transient local). Service: reset (std_srvs/Trigger).
Parameters: controller, omega0, mass, inertia, radius, friction, damping_ratio, mean_torque,
unilateral_cables, rate_hz, step_s, time_scale, winders (read-only), frame_id (read-only),
monitor_node (read-only: the only node whose references are followed)."""


class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__("plant")
        defaults = CDPRParams()
        declare_value(self, "controller", "pid", ParameterType.PARAMETER_STRING,
                      "Controller designed at the centre: 'pd' (4 states) or 'pid' (6 states).",
                      constraints="one of: pd, pid")
        declare_float(self, "omega0", 0.5, *RANGES["omega0"], DESCRIPTIONS["omega0"])
        # one literal name per call: tools read the declared names from the source (the launch file's check)
        declare_float(self, "mass", defaults.m, *RANGES["mass"], DESCRIPTIONS["mass"])
        declare_float(self, "inertia", defaults.inertia, *RANGES["inertia"], DESCRIPTIONS["inertia"])
        declare_float(self, "radius", defaults.radius, *RANGES["radius"], DESCRIPTIONS["radius"])
        declare_float(self, "friction", defaults.b, *RANGES["friction"], DESCRIPTIONS["friction"])
        declare_float(self, "damping_ratio", defaults.xi, *RANGES["damping_ratio"], DESCRIPTIONS["damping_ratio"])
        declare_float(self, "mean_torque", defaults.c_moy, *RANGES["mean_torque"], DESCRIPTIONS["mean_torque"])
        declare_value(self, "unilateral_cables", False, ParameterType.PARAMETER_BOOL,
                      "A slack cable carries zero tension instead of pushing.")
        declare_value(self, "winders", [float(c) for p in defaults.winders for c in p],
                      ParameterType.PARAMETER_DOUBLE_ARRAY,
                      "Winder positions [x1, y1, x2, y2, x3, y3] [m].", read_only=True,
                      constraints="6 values; a non-degenerate triangle around the origin")
        declare_value(self, "frame_id", WORKSPACE_FRAME, ParameterType.PARAMETER_STRING,
                      "Frame of positions and references.", read_only=True)
        self.rate_hz = declare_float(self, "rate_hz", 100.0, 1.0, 1000.0, "State publication rate [Hz].",
                                     read_only=True)
        self.step_s = declare_float(self, "step_s", 1e-3, 1e-5, 1e-2, "RK4 integration step [s].", read_only=True)
        self.time_scale = declare_float(self, "time_scale", 1.0, 0.1, 100.0,
                                        "Simulated seconds per wall-clock second.", read_only=True)
        monitor = declare_value(self, "monitor_node", "monitor", ParameterType.PARAMETER_STRING,
                                "The node of this namespace whose references and domain are trusted.", read_only=True)
        self.frame_id = self.get_parameter("frame_id").value
        self.guard = PlantReferenceGuard(qualified_name(self.get_namespace(), monitor))
        self._pending_reference: PointStamped | None = None
        self._pending_domain: DomainDescription | None = None
        self._judgement = Judgement(ReferenceStatus.FOLLOWED, "holding the start reference (no reference received)")
        self._ignored_log = ThrottledLog(self.get_logger(), "warn", 1.0)
        self._domain_lock = threading.Lock()
        self._domain_build: tuple[str, str] | None = None   # (config hash, domain id) being indexed

        self.state_pub = self.create_publisher(PlantState, STATE, 10)
        self.pose_pub = self.create_publisher(PoseStamped, POSE, 10)
        self.config_pub = self.create_publisher(PlantConfiguration, CONFIGURATION, LATCHED)
        self.create_subscription(PointStamped, REFERENCE, self._on_reference, LATCHED)
        self.create_subscription(DomainDescription, DOMAIN, self._on_domain, LATCHED)
        self.create_service(Trigger, RESET, self._on_reset)
        # A domain index is built in a thread; its completion wakes the executor to judge a pending reference.
        self._domain_indexed = self.create_guard_condition(self._judge_pending_reference)
        # A reference or a domain whose publisher is not identified yet is judged again at this rate.
        self.create_timer(0.1, self._judge_pending_messages)

        self.integrator = self._build_integrator(self._current_values(), state=None)   # the model's own checks
        refusal = check_design_point(self.params, self.controller, self.omega0, names=CHECK_NAMES).reason
        if refusal:
            # raised while the node is built: run_node makes it one line naming the origin, and exit 2
            raise ValueError(f"parameter values: the design point (the centre) is unusable: {refusal}")
        self._reported_status = IntegratorStatus.OK
        self.add_pre_set_parameters_callback(self._log_out_of_range)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._publish_configuration()
        self.create_timer(1.0 / self.rate_hz, self._tick)
        self.get_logger().info(f"plant running {self.controller.value.upper()} ω0={self.omega0} at {self.rate_hz} Hz")

    # -- configuration -------------------------------------------------------------------
    def _current_values(self) -> dict:
        names = ["controller", "omega0", "unilateral_cables", "winders", *MODEL_PARAMETERS]
        return {name: self.get_parameter(name).value for name in names}

    @staticmethod
    def _model_params(values: dict) -> CDPRParams:
        """Validated physical parameters from parameter values (raises ModelError with the reason)."""
        winders = list(values["winders"])
        return CDPRParams(**{field: values[name] for name, field in MODEL_PARAMETERS.items()},
                          winders=tuple(zip(winders[0::2], winders[1::2])))

    @classmethod
    def _closed_loop(cls, values: dict) -> ClosedLoop:
        """Validated model from parameter values (raises ModelError / ValueError with the reason)."""
        return ClosedLoop(cls._model_params(values), ControllerKind(values["controller"]), values["omega0"])

    def _build_integrator(self, values: dict, state: np.ndarray | None) -> FixedStepIntegrator:
        closed_loop = self._closed_loop(values)
        previous_reference = self.integrator.q_ref if hasattr(self, "integrator") else (0.0, 0.0)
        integrator = FixedStepIntegrator(closed_loop, q_ref=previous_reference,
                                         unilateral_cables=values["unilateral_cables"])
        if state is not None:
            integrator.reset(_resized_state(state, closed_loop.n_states), time=self.integrator.time)
        self.params, self.controller = closed_loop.params, ControllerKind(values["controller"])
        self.omega0 = float(values["omega0"])
        return integrator

    @classmethod
    def _refusal(cls, values: dict) -> str:
        """'' if the configuration ``values`` may run, else why not (one line): the model must accept the
        values, then the design point must be usable (:func:`~cdpr_stability.model.design_point.check_design_point`:
        the loop builds, the centre is an equilibrium, asymptotically stable, every cable tension > 0, and so
        on the disc about it that every domain must contain)."""
        try:
            params = cls._model_params(values)
            kind = ControllerKind(values["controller"])
            omega0 = validate_omega0(values["omega0"])
        except (ModelError, ValueError) as error:
            return " ".join(str(error).split())
        return check_design_point(params, kind, omega0, names=CHECK_NAMES).reason

    def _log_out_of_range(self, parameters: list) -> list:
        """rclpy refuses a value outside its declared range before :meth:`_validate_parameters` is called, with
        a reason that gives the range only: log the refusal with its physical reason (one line). Returns the
        parameters unchanged (a pre-set callback may only edit the request)."""
        refused = []
        for parameter in parameters:
            value, bounds = parameter.value, RANGES.get(parameter.name)
            if bounds is None or isinstance(value, bool) or not isinstance(value, float):
                continue
            low, high = bounds
            # rclpy's own test (Node._apply_floating_point_range): the bounds within PARAM_REL_TOL are inside
            inside = (math.isclose(value, low, rel_tol=self.PARAM_REL_TOL)
                      or math.isclose(value, high, rel_tol=self.PARAM_REL_TOL) or low < value < high)
            if not inside:
                why = DESCRIPTIONS[parameter.name].split("; ", 1)[-1].rstrip(".")   # the bound's reason
                refused.append(f"{parameter.name} {value!r}: outside [{low:g}, {high:g}] ({why})")
        if refused:
            self.get_logger().warning(f"refused {'; '.join(refused)}; keeping configuration {self.config_hash}")
        return parameters

    def _validate_parameters(self, parameters) -> SetParametersResult:
        if not any(p.name in DESIGN_PARAMETERS for p in parameters):
            return SetParametersResult(successful=True)
        values = self._current_values()
        for parameter in parameters:
            values[parameter.name] = parameter.value
        refusal = self._refusal(values)
        if not refusal:
            return SetParametersResult(successful=True)
        changes = ", ".join(f"{p.name} {p.value!r}" for p in parameters)
        reason = f"refused {changes}: {refusal}"
        # the previous configuration stays: nothing is rebuilt or republished (the post-set callback is not called)
        self.get_logger().warning(f"{reason}; keeping {self.controller.value.upper()} ω0={self.omega0}, "
                                  f"configuration {self.config_hash}")
        return SetParametersResult(successful=False, reason=reason)

    def _apply_parameters(self, parameters) -> None:
        if not any(p.name in DYNAMIC_PARAMETERS for p in parameters):
            return
        self.integrator = self._build_integrator(self._current_values(), state=np.array(self.integrator.state))
        self._publish_configuration()
        self.get_logger().info(f"reconfigured: {self.controller.value.upper()} ω0={self.omega0}")

    def _publish_configuration(self) -> None:
        msg = configuration_message(
            self.params, self.controller, self.omega0, unilateral=self.integrator.unilateral_cables,
            rate_hz=self.rate_hz, step_s=self.step_s, stamp=self.get_clock().now().to_msg(), frame_id=self.frame_id)
        self.config_hash = msg.config_hash
        self.config_pub.publish(msg)

    # -- the reference: followed only from the monitor, inside its domain ------------------------
    def _publishers_of(self, topic: str) -> list[str]:
        return [qualified_name(e.node_namespace, e.node_name)
                for e in self.get_publishers_info_by_topic(self.resolve_topic_name(topic))]

    def _judge_pending_messages(self) -> None:
        self._judge_pending_domain()
        self._judge_pending_reference()

    def _on_reference(self, msg: PointStamped) -> None:
        self._pending_reference = msg
        self._judge_pending_reference()

    def _judge_pending_reference(self) -> None:
        """Judge the latest unjudged reference; follow it, drop it, or keep it pending (see plant_guard)."""
        msg = self._pending_reference
        if msg is None:
            return
        x, y = msg.point.x, msg.point.y
        judgement = self.guard.judge(x, y, self._publishers_of(REFERENCE), self.config_hash)
        if judgement.follow:
            self.integrator.set_reference((x, y))
        elif not judgement.pending:
            self._ignored_log(judgement.text)
        if not judgement.pending:
            self._pending_reference = None
        self._judgement = judgement

    def _on_domain(self, msg: DomainDescription) -> None:
        self._pending_domain = msg
        self._judge_pending_domain()

    def _judge_pending_domain(self) -> None:
        """Index the monitor's domain for this configuration (in a thread: the build takes ~0.2 s); one whose
        publisher is not identified yet waits (judged again with the pending reference), another is ignored."""
        msg = self._pending_domain
        if msg is None:
            return
        violation = self.guard.domain_source(self._publishers_of(DOMAIN))
        if violation is None:
            return
        self._pending_domain = None
        if violation:
            self._ignored_log(f"ignored a domain message: {violation}")
            return
        if not msg.boundaries:
            self._ignored_log(f"ignored domain {msg.domain_id[:12]}: it has no boundary")
            return
        key = (msg.config_hash, msg.domain_id)
        with self._domain_lock:
            current = self.guard.domain
            if key == self._domain_build or (current is not None and key == (current.config_hash, current.domain_id)):
                return
            self._domain_build = key
        outer = msg.boundaries[0]
        vertices = [(p.x, p.y) for p in outer.vertices]
        kinds = list(outer.kinds)
        threading.Thread(target=self._index_domain, args=(key, vertices, kinds), daemon=True,
                         name="domain-index").start()

    def _index_domain(self, key: tuple[str, str], vertices, kinds) -> None:
        try:
            domain = GuardDomain.build(key[0], key[1], np.array(vertices, dtype=float), kinds)
        except (ValueError, ArithmeticError) as error:
            self._ignored_log(f"ignored domain {key[1][:12]}: {error}")
            return
        with self._domain_lock:
            if self._domain_build != key:
                return   # a newer domain arrived meanwhile
            self.guard.domain = domain
            self._domain_build = None
        try:
            self._domain_indexed.trigger()
        except Exception:  # noqa: BLE001 - the node is being destroyed: nothing left to judge
            pass

    def _on_reset(self, _request, response: Trigger.Response) -> Trigger.Response:
        self.integrator.reset(None)
        self._reported_status = IntegratorStatus.OK
        response.success = True
        response.message = "plant reset to the centre at rest"
        return response

    def _tick(self) -> None:
        status = self.integrator.advance(self.time_scale / self.rate_hz, self.step_s)
        if status is not IntegratorStatus.OK and status is not self._reported_status:
            self.get_logger().error(f"integration stopped: {status.value} at q={self.integrator.state[:2]}")
        self._reported_status = status
        self._publish_state(status)

    def _publish_state(self, status: IntegratorStatus) -> None:
        x = self.integrator.state
        q_ref = self.integrator.q_ref
        stamp = self.get_clock().now().to_msg()
        msg = PlantState()
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame_id
        msg.position.x, msg.position.y = float(x[0]), float(x[1])
        msg.velocity.x, msg.velocity.y = float(x[2]), float(x[3])
        if x.size == 6:
            msg.integral.x, msg.integral.y = float(x[4]), float(x[5])
        tensions = self.integrator.tensions()
        msg.cable_tensions = [float(t) for t in tensions]
        msg.winding_torques = [float(t * self.params.radius) for t in tensions]
        msg.reference.x, msg.reference.y = float(q_ref[0]), float(q_ref[1])
        msg.controller = self.controller.value
        msg.omega0 = self.omega0
        msg.sim_time = float(self.integrator.time)
        msg.status = STATUS_CODES[status]
        msg.status_text = status.value
        msg.config_hash = self.config_hash
        msg.reference_status = int(self._judgement.status)
        msg.reference_status_text = self._judgement.text
        self.state_pub.publish(msg)
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y = msg.position.x, msg.position.y
        pose.pose.orientation.w = 1.0
        self.pose_pub.publish(pose)


def _resized_state(state: np.ndarray, n_states: int) -> np.ndarray:
    """Keep position and velocity across a PD <-> PID switch; a new integral starts at zero."""
    resized = np.zeros(n_states)
    resized[: min(n_states, state.size)] = state[: min(n_states, state.size)]
    return resized


def main() -> int:
    return run_node(PlantNode, USAGE)


if __name__ == "__main__":
    sys.exit(main())
