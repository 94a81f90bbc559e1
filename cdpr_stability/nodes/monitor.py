"""``monitor`` node: stability domain of the plant's configuration, reference gate, margin, diagnostics.

Subscribes ``configuration`` (PlantConfiguration, latched), ``state`` (PlantState) and
``reference_request`` (PointStamped). Publishes ``reference`` (the reference in force, latched),
``verdict`` (ReferenceVerdict, one per request), ``margin`` (StabilityMargin, at ``margin_rate_hz``
and on every change), ``domain`` (DomainDescription, latched) and ``/diagnostics``. Service
``check_reference`` (CheckReference) evaluates a reference without applying it.
Until a domain matching the plant's configuration is ready, every request is refused.

Request path (one executor wake-up per request, budget p99 <= 5 ms request -> verdict over loopback DDS):
decide (scalar margin query) -> publish the verdict -> the reference in force -> its margin -> a
rate-limited log line.  Everything that does not depend on the request is done once: message objects
are reused (``publish`` serialises synchronously), the clock and the read-mostly parameters are held,
the topics of the hot path carry no QoS-event waitables (the rclpy executor walks every waitable on every
wake-up), and the heap built at start-up is frozen out of the cyclic GC once a domain is installed.
"""

from __future__ import annotations

import concurrent.futures
import gc
import sys
import time
from dataclasses import replace

import numpy as np
from cdpr_stability_msgs.msg import (
    BoundaryKind,
    BoundaryPolyline,
    DomainDescription,
    PlantConfiguration,
    PlantState,
    ReferenceVerdict,
    StabilityMargin,
)
from cdpr_stability_msgs.srv import CheckReference
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PointStamped
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from cdpr_stability import __version__
from cdpr_stability.domain import load_or_compute
from cdpr_stability.gate import Decision, GatePolicy, Reason, ReferenceGate
from cdpr_stability.nodes.common import WORKSPACE_FRAME, run_node
from cdpr_stability.nodes.conversions import params_from_configuration
from cdpr_stability.nodes.descriptors import declare_float, declare_value

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
GATE_PARAMETERS = {"safety_margin", "clamp", "max_reference_age_s"}
#: At most one rejection is logged per this interval [s], with the count of those not logged since: a
#: log call costs ~0.5 ms in rclpy (it inspects the caller's source), a flood of bad requests must not.
REJECTION_LOG_INTERVAL_S = 1.0
# No QoS-event handlers on the hot-path topics: each is a waitable the executor handles on every
# wake-up (18 of them doubled the cost of a wake-up, 120 -> 60 µs).  A peer with incompatible QoS still
# warns on its side; the latched configuration subscription keeps them (a mismatch there would leave
# the monitor without a domain).
_QUIET_PUB = PublisherEventCallbacks(use_default_callbacks=False)
_QUIET_SUB = SubscriptionEventCallbacks(use_default_callbacks=False)

USAGE = """monitor: stability domain of the plant's configuration, reference gate and margin.

  ros2 run cdpr_stability monitor --ros-args -r __ns:=/cdpr -p safety_margin:=0.01

Topics: sub configuration, state, reference_request (PointStamped); pub reference (latched),
verdict, margin, domain (latched), /diagnostics. Service: check_reference (CheckReference).
Parameters: safety_margin, clamp, max_reference_age_s, min_tension, warn_margin, stale_timeout_s,
margin_rate_hz (read-only), frame_id (read-only), cache_dir (read-only)."""


class MonitorNode(Node):
    def __init__(self) -> None:
        super().__init__("monitor")
        declare_float(self, "safety_margin", 0.01, 0.0, 0.5,
                      "Accepted references are at least this far inside the usable domain [m].")
        declare_value(self, "clamp", False, ParameterType.PARAMETER_BOOL,
                      "Move a refused request to the nearest safe point instead of keeping the last one.")
        declare_float(self, "max_reference_age_s", 1.0, 0.0, 3600.0,
                      "Requests stamped older (or further in the future) than this are stale [s]; 0 disables.")
        declare_float(self, "min_tension", 0.0, -100.0, 1000.0,
                      "Minimum admissible cable tension Γ_k/R [N]; changing it recomputes the domain.")
        declare_float(self, "warn_margin", 0.02, 0.0, 1.0, "Diagnostics WARN below this margin [m].")
        declare_float(self, "stale_timeout_s", 1.0, 0.05, 600.0,
                      "Diagnostics STALE when no plant state arrived for this long [s].")
        margin_rate = declare_float(self, "margin_rate_hz", 10.0, 0.1, 200.0,
                                    "Rate of margin and diagnostics publication [Hz].", read_only=True)
        self.frame_id = declare_value(self, "frame_id", WORKSPACE_FRAME, ParameterType.PARAMETER_STRING,
                                      "Frame references must be expressed in.", read_only=True)
        cache_dir = declare_value(self, "cache_dir", "", ParameterType.PARAMETER_STRING,
                                  "Domain cache folder ('' = ~/.cache/cdpr_stability).", read_only=True)
        self.cache_dir = cache_dir or None

        self._clock = self.get_clock()
        self._stale_timeout_s = float(self.get_parameter("stale_timeout_s").value)
        self._warn_margin = float(self.get_parameter("warn_margin").value)
        self.gate = ReferenceGate(self._policy())
        # reused message objects of the request path (filled in place, serialised by publish)
        self._verdict_msg = ReferenceVerdict()
        self._reference_msg = PointStamped()
        self._margin_msg = StabilityMargin()
        for msg in (self._verdict_msg, self._reference_msg, self._margin_msg):
            msg.header.frame_id = self.frame_id
        self._rejections_unlogged = 0
        self._next_rejection_log = 0.0
        self.reference_pub = self.create_publisher(PointStamped, "reference", LATCHED, event_callbacks=_QUIET_PUB)
        self.verdict_pub = self.create_publisher(ReferenceVerdict, "verdict", 10, event_callbacks=_QUIET_PUB)
        self.margin_pub = self.create_publisher(StabilityMargin, "margin", 10, event_callbacks=_QUIET_PUB)
        self.domain_pub = self.create_publisher(DomainDescription, "domain", LATCHED, event_callbacks=_QUIET_PUB)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10, event_callbacks=_QUIET_PUB)
        self.create_subscription(PlantConfiguration, "configuration", self._on_configuration, LATCHED)
        # The plant state (100 Hz) only feeds the diagnostics (10 Hz): taken serialised, decoded when read.
        self.create_subscription(PlantState, "state", self._on_state, 10, event_callbacks=_QUIET_SUB, raw=True)
        self.create_subscription(PointStamped, "reference_request", self._on_request, 10,
                                 event_callbacks=_QUIET_SUB)
        self.create_service(CheckReference, "check_reference", self._on_check)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="domain")
        self._pending: tuple[tuple, concurrent.futures.Future, float] | None = None
        self._wanted_key: tuple | None = None
        self._configuration: PlantConfiguration | None = None
        self._domain_error = ""
        self._last_state_raw: bytes | None = None
        self._last_state_time: float | None = None
        self.counts = {"accepted": 0, "rejected": 0}
        self._publish_reference()
        self.create_timer(1.0 / margin_rate, self._on_timer)
        # The domain is computed in a worker thread; its completion wakes the executor through a guard
        # condition, so the node needs no polling timer competing with the requests.
        self._domain_ready = self.create_guard_condition(self._collect_domain)

    # -- domain lifecycle ------------------------------------------------------------------
    def _on_configuration(self, msg: PlantConfiguration) -> None:
        self._configuration = msg
        self._request_domain()

    def _request_domain(self) -> None:
        if self._configuration is None:
            return
        key = (self._configuration.config_hash, float(self.get_parameter("min_tension").value))
        current = self.gate.domain
        if key == self._wanted_key and (current is not None or self._pending is not None):
            return
        self._wanted_key = key
        self.gate.set_domain(None)  # fail-safe: nothing is accepted until the matching domain is ready
        try:
            params, controller, omega0 = params_from_configuration(self._configuration)
        except ValueError as error:
            self._domain_error = f"invalid plant configuration: {error}"
            self.get_logger().error(self._domain_error)
            return
        self.get_logger().info(f"loading or computing the domain for {controller.value.upper()} ω0={omega0}")
        future = self._executor.submit(load_or_compute, params, controller, omega0,
                                       min_tension=key[1], cache_dir=self.cache_dir)
        self._pending = (key, future, time.monotonic())
        future.add_done_callback(self._on_domain_computed)

    def _on_domain_computed(self, _future) -> None:
        """Worker thread: hand the finished domain to the executor thread."""
        try:
            self._domain_ready.trigger()
        except Exception:  # the node was destroyed while computing: nothing left to hand over to
            pass

    def _collect_domain(self) -> None:
        if self._pending is None or not self._pending[1].done():
            return
        key, future, started = self._pending
        self._pending = None
        if key != self._wanted_key:
            self._request_domain()  # the configuration changed while computing
            return
        try:
            domain = future.result()
        except Exception as error:  # a failed continuation is reported, the node stays up and refuses
            self._domain_error = f"domain computation failed: {type(error).__name__}: {error}"
            self.get_logger().error(self._domain_error)
            return
        self._domain_error = ""
        self.gate.set_domain(domain)
        origin = {"built": "computed", "loaded": "loaded from the cache"}.get(domain.index_origin,
                                                                               f"cached, index {domain.index_origin}")
        self.get_logger().info(f"domain {domain.domain_id} ready in {time.monotonic() - started:.2f} s "
                               f"(area {domain.area:.4f} m^2, {origin})")
        self._publish_domain(domain)
        self._publish_margin()
        # The long-lived heap (modules, messages, the domain and its index) is final now: a full collection
        # here, then freezing it out of the cyclic GC, keeps later collections small and the tail of the
        # request latency free of multi-millisecond generation-2 pauses.
        gc.collect()
        gc.freeze()

    def _publish_domain(self, domain) -> None:
        msg = DomainDescription()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        msg.domain_id = domain.domain_id
        msg.controller = self._configuration.controller
        msg.omega0 = self._configuration.omega0
        names, values = domain.parameters_flat()
        msg.parameter_names = list(names)
        msg.parameter_values = [float(v) for v in values]
        for vertices, kinds, closed in domain.polylines:
            msg.boundaries.append(BoundaryPolyline(
                vertices=[Point(x=float(x), y=float(y)) for x, y in np.asarray(vertices)],
                kinds=[int(k) for k in kinds], closed=bool(closed)))
        msg.area = float(domain.area)
        certification = domain.certification
        msg.interior_certified = bool(certification.certified)
        msg.interior_min_decay_rate = float(certification.min_decay_rate)
        msg.interior_samples = int(certification.samples)
        msg.code_version = __version__
        self.domain_pub.publish(msg)

    # -- reference gate ----------------------------------------------------------------------
    def _policy(self) -> GatePolicy:
        return GatePolicy(
            safety_margin=float(self.get_parameter("safety_margin").value),
            frame_id=self.frame_id,
            max_age_s=float(self.get_parameter("max_reference_age_s").value),
            clamp=bool(self.get_parameter("clamp").value),
        )

    def _on_request(self, request: PointStamped) -> None:
        """Verdict first (what the requester waits for), then the reference in force and its margin, then the log."""
        now = self._clock.now()
        stamp = now.to_msg()
        before = self.gate.reference_in_force
        decision = self._decide(self.gate.submit, request, now.nanoseconds)
        self.verdict_pub.publish(self._fill_verdict(self._verdict_msg, request, decision, stamp))
        if decision.accepted:
            self.counts["accepted"] += 1
        else:
            self.counts["rejected"] += 1
        if self.gate.reference_in_force != before or decision.accepted:
            self._publish_reference(stamp)
            self._publish_margin(decision if decision.accepted else None, stamp)
        if not decision.accepted:
            self._log_rejection(request, decision)

    def _log_rejection(self, request: PointStamped, decision: Decision) -> None:
        """Log the first rejection of each REJECTION_LOG_INTERVAL_S, with how many were not logged before it."""
        now = time.monotonic()
        if now < self._next_rejection_log:
            self._rejections_unlogged += 1
            return
        more = f" ({self._rejections_unlogged} more rejections not logged)" if self._rejections_unlogged else ""
        self._rejections_unlogged = 0
        self._next_rejection_log = now + REJECTION_LOG_INTERVAL_S
        self.get_logger().warn(f"rejected ({request.point.x:.4f}, {request.point.y:.4f}): {decision.text}{more}")

    def _on_check(self, request: CheckReference.Request, response: CheckReference.Response):
        now = self._clock.now()
        stamp = now.to_msg()
        decision = self._decide(self.gate.evaluate, request.reference, now.nanoseconds)
        self._fill_verdict(response.verdict, request.reference, decision, stamp)
        response.verdict.reference_in_force = _point(self.gate.reference_in_force)
        response.margin = self._margin_message((request.reference.point.x, request.reference.point.y), stamp)
        return response

    def _decide(self, gate_call, request: PointStamped, now_ns: int) -> Decision:
        """The gate's decision; a request the gate cannot evaluate is refused, the node stays up (fail-safe)."""
        x, y = request.point.x, request.point.y
        try:
            return gate_call(x, y, request.header.frame_id, _age_s(request.header.stamp, now_ns))
        except Exception as error:  # noqa: BLE001 - e.g. a margin query overflowing on |q| ~ 1e308
            self.get_logger().error(f"cannot evaluate request ({x!r}, {y!r}): {type(error).__name__}: {error}")
            winders = [] if self._configuration is None else self._configuration.winders
            far = bool(winders) and not (min(p.x for p in winders) <= x <= max(p.x for p in winders)
                                         and min(p.y for p in winders) <= y <= max(p.y for p in winders))
            reason = Reason.OUTSIDE_WORKSPACE if far else Reason.DOMAIN_NOT_READY
            domain_id = self.gate.domain.domain_id if self.gate.domain is not None else ""
            return Decision(False, reason, f"refused: the request could not be evaluated ({type(error).__name__})",
                            float("nan"), 0, (float("nan"), float("nan")), self.gate.reference_in_force,
                            domain_id=domain_id)

    def _fill_verdict(self, msg: ReferenceVerdict, request: PointStamped, decision: Decision,
                      stamp) -> ReferenceVerdict:
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame_id
        msg.request = request
        msg.accepted = decision.accepted
        msg.clamped = decision.clamped
        msg.reason = int(decision.reason)
        msg.reason_text = decision.text
        msg.boundary_kind.value = int(decision.boundary_kind)
        msg.margin = float(decision.margin)
        msg.reference_in_force.x, msg.reference_in_force.y = decision.reference_in_force
        msg.domain_id = decision.domain_id
        return msg

    def _publish_reference(self, stamp=None) -> None:
        msg = self._reference_msg
        msg.header.stamp = stamp if stamp is not None else self._clock.now().to_msg()
        msg.point.x, msg.point.y = self.gate.reference_in_force
        self.reference_pub.publish(msg)

    # -- margin and diagnostics --------------------------------------------------------------
    def _margin_message(self, q_ref: tuple[float, float], stamp=None, msg: StabilityMargin | None = None
                        ) -> StabilityMargin:
        """Margin of q_ref: m(q) = ± min distance to the usable boundary (+ inside), its nearest point and kind."""
        msg = StabilityMargin() if msg is None else msg
        msg.header.stamp = stamp if stamp is not None else self._clock.now().to_msg()
        msg.header.frame_id = self.frame_id
        msg.reference = _point(q_ref)
        domain = self.gate.domain
        if domain is None or not np.all(np.isfinite(q_ref)):
            msg.margin = float("nan")
            msg.inside = False
            msg.nearest_kind = BoundaryKind(value=BoundaryKind.NONE)
            msg.nearest_point = Point(x=float("nan"), y=float("nan"))
            msg.domain_id = ""
            return msg
        distance, kind, nearest = domain.margin_at(float(q_ref[0]), float(q_ref[1]))
        msg.margin = float(distance)
        msg.inside = distance > 0.0
        msg.nearest_kind = BoundaryKind(value=int(kind))
        msg.nearest_point = _point(nearest)
        msg.domain_id = domain.domain_id
        return msg

    def _publish_margin(self, accepted: Decision | None = None, stamp=None) -> StabilityMargin:
        """Margin of the reference in force; an accepted decision already carries it (no recomputation)."""
        msg = self._margin_msg
        if accepted is None:
            self._margin_message(self.gate.reference_in_force, stamp, msg)
        else:
            msg.header.stamp = stamp if stamp is not None else self._clock.now().to_msg()
            msg.reference.x, msg.reference.y = accepted.reference_in_force
            msg.margin = float(accepted.margin)
            msg.inside = accepted.margin > 0.0
            msg.nearest_kind.value = int(accepted.boundary_kind)
            msg.nearest_point.x, msg.nearest_point.y = accepted.nearest_point
            msg.domain_id = accepted.domain_id
        self.margin_pub.publish(msg)
        return msg

    def _on_state(self, raw: bytes) -> None:
        """Serialised PlantState: its arrival time is what staleness needs; the content is decoded on demand."""
        self._last_state_raw = raw
        self._last_state_time = time.monotonic()

    @property
    def last_state(self) -> PlantState | None:
        """The latest plant state received (decoded from its serialised form)."""
        return None if self._last_state_raw is None else deserialize_message(self._last_state_raw, PlantState)

    def _on_timer(self) -> None:
        margin = self._publish_margin()
        self.diagnostics_pub.publish(self._diagnostics(margin))

    def _diagnostics(self, margin: StabilityMargin) -> DiagnosticArray:
        status = DiagnosticStatus(name="cdpr_stability: monitor", hardware_id="cdpr")
        stale_after = self._stale_timeout_s
        if self._last_state_time is None or time.monotonic() - self._last_state_time > stale_after:
            status.level, status.message = DiagnosticStatus.STALE, f"no plant state for more than {stale_after} s"
        elif self._domain_error:
            status.level, status.message = DiagnosticStatus.ERROR, self._domain_error
        elif (state := self.last_state).status != PlantState.STATUS_OK:
            status.level, status.message = DiagnosticStatus.ERROR, f"plant stopped: {state.status_text}"
        elif self.gate.domain is None:
            status.level, status.message = DiagnosticStatus.WARN, "stability domain not ready: refusing references"
        elif margin.margin < 0.0:
            status.level, status.message = DiagnosticStatus.ERROR, "reference in force is outside the usable domain"
        elif margin.margin < self._warn_margin:
            status.level, status.message = DiagnosticStatus.WARN, f"margin {margin.margin:.4f} m below warn_margin"
        else:
            status.level, status.message = DiagnosticStatus.OK, f"margin {margin.margin:.4f} m"
        status.values = [
            KeyValue(key="margin_m", value=f"{margin.margin:.6f}"),
            KeyValue(key="nearest_kind", value=str(margin.nearest_kind.value)),
            KeyValue(key="domain_id", value=margin.domain_id),
            KeyValue(key="accepted", value=str(self.counts["accepted"])),
            KeyValue(key="rejected", value=str(self.counts["rejected"])),
        ]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._clock.now().to_msg()
        return array

    # -- parameters ----------------------------------------------------------------------------
    def _validate_parameters(self, parameters) -> SetParametersResult:
        try:
            policy = self._policy()
            replace(policy, **{_POLICY_FIELDS[p.name]: p.value for p in parameters if p.name in _POLICY_FIELDS})
        except (TypeError, ValueError) as error:
            return SetParametersResult(successful=False, reason=f"refused: {error}")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        names = {p.name for p in parameters}
        if names & GATE_PARAMETERS:
            self.gate.policy = self._policy()
        self._stale_timeout_s = float(self.get_parameter("stale_timeout_s").value)
        self._warn_margin = float(self.get_parameter("warn_margin").value)
        if "min_tension" in names:
            self._request_domain()

    def destroy_node(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


_POLICY_FIELDS = {"safety_margin": "safety_margin", "clamp": "clamp", "max_reference_age_s": "max_age_s"}


def _point(xy: tuple[float, float]) -> Point:
    return Point(x=float(xy[0]), y=float(xy[1]))


def _age_s(stamp, now_ns: int) -> float:
    """Age of a header stamp at now [s]: (now − (sec·10⁹ + nanosec))·10⁻⁹; a stamp before the epoch is not a
    valid time (rclpy's Time refuses it), hence infinitely stale."""
    stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    if stamp_ns < 0:
        return float("inf")
    return (now_ns - stamp_ns) * 1e-9


def main() -> int:
    return run_node(MonitorNode, USAGE)


if __name__ == "__main__":
    sys.exit(main())
