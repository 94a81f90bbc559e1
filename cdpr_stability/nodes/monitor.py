"""``monitor`` node: stability domain of the plant's configuration, reference gate, margin, diagnostics.

Subscribes ``configuration`` (PlantConfiguration, latched), ``state`` (PlantState) and
``reference_request`` (PointStamped). Publishes ``reference`` (the reference in force, latched),
``verdict`` (ReferenceVerdict, one per request), ``margin`` (StabilityMargin, at ``margin_rate_hz``
and on every change), ``domain`` (DomainDescription, latched) and ``/diagnostics``. Service
``check_reference`` (CheckReference) evaluates a reference without applying it.
Until a domain matching the plant's configuration is ready, every request is refused
(REASON_DOMAIN_NOT_READY); the same reason, with its text saying why, while there is none to serve: a
configuration with no usable domain (:class:`~cdpr_stability.domain.errors.NoUsableDomainError`: the centre
unusable or not above ``min_tension``, an area below the minimum), a domain whose interior certification
failed (not served, not published: ``domain`` carries only domains the monitor serves), or a computation
that failed or ran past ``domain_time_budget_s``.  Each is one ERROR log line and the diagnostics' ERROR
message until the next configuration or parameter change.

Trust (DDS security is not available, see :mod:`cdpr_stability.gate.integrity`): the configuration
gated against is the one of the ``plant_node`` of the monitor's namespace, and only if its content
hashes to its ``config_hash`` and the plant's own state reports that hash; any other publisher on
``configuration``, ``state``, ``reference``, ``verdict``, ``domain`` or ``margin``, or a second node
with the monitor's name, is an integrity fault: ERROR diagnostics and every request refused until it
is gone.  A (re)starting monitor commands no motion: it adopts the reference the plant follows if the
domain admits it (otherwise the fallback).  A new domain or safety margin re-checks the reference in
force; one no longer safe is replaced by the ``fallback`` with a REASON_DOMAIN_CHANGED verdict.
Domain computations coalesce (a superseded one is abandoned) and the cache holds at most
``cache_max_entries`` domains.  Requests lost before they were read (a flood overflowing the
``request_queue_depth`` history) are counted from DDS sequence numbers and reported.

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
from rclpy.serialization import deserialize_message

from cdpr_stability import __version__
from cdpr_stability.domain import BoundaryKind as Kind
from cdpr_stability.domain import DomainComputationCancelled, load_or_compute
from cdpr_stability.domain.errors import NoUsableDomainError
from cdpr_stability.gate import FALLBACKS, Decision, GatePolicy, Reason, ReferenceGate
from cdpr_stability.gate.integrity import (PublisherRule, SequenceGapCounter, duplicate_nodes, first_violation,
                                           qualified_name)
from cdpr_stability.nodes.common import WORKSPACE_FRAME, run_node
from cdpr_stability.nodes.conversions import configuration_hash, params_from_configuration
from cdpr_stability.nodes.descriptors import declare_float, declare_int, declare_value
from cdpr_stability.nodes.throttle import ThrottledLog
from cdpr_stability.nodes.topics import (CHECK_REFERENCE, CONFIGURATION, DIAGNOSTICS, DOMAIN, LATCHED, MARGIN,
                                         REFERENCE, REFERENCE_REQUEST, STATE, VERDICT)
GATE_PARAMETERS = {"safety_margin", "clamp", "max_reference_age_s", "fallback"}
#: At most one rejection is logged per this interval [s], with the count of those not logged since: a
#: log call costs ~0.5 ms in rclpy (it inspects the caller's source), a flood of bad requests must not.
REJECTION_LOG_INTERVAL_S = 1.0
#: Requests served per executor wake-up beyond the one that woke it (bounded: timers and the domain's
#: hand-over still get their turn under a flood).
DRAIN_BATCH = 64
#: The ROS graph is checked at this rate [Hz] (each check ~0.3 ms: a few graph queries).
INTEGRITY_RATE_HZ = 4.0
#: A publisher whose node discovery has not identified yet is tolerated this long [s] before it is a fault.
#: Node names come from each participant's latched ``ros_discovery_info``; when its first delivery to a
#: newcomer misses (the reader not matched yet), Fast DDS repairs it at the next writer heartbeat, every
#: 3 s by default: two heartbeat periods and slack, so that a loaded machine's lag is not a fault (a
#: 2 s grace faulted a restarted monitor on a loaded 2-core CI machine).
UNIDENTIFIED_GRACE_S = 7.0
# No QoS-event handlers on the hot-path topics: each is a waitable the executor handles on every
# wake-up (18 of them doubled the cost of a wake-up, 120 -> 60 µs).  A peer with incompatible QoS still
# warns on its side; the latched configuration subscription keeps them (a mismatch there would leave
# the monitor without a domain).
_QUIET_PUB = PublisherEventCallbacks(use_default_callbacks=False)
_QUIET_SUB = SubscriptionEventCallbacks(use_default_callbacks=False)
#: Default of ``domain_time_budget_s`` [s]: a domain takes 0.5-3.6 s of CPU at the corners of the plant's
#: ranges (bench/bench_domain.py's spread: median 1.2 s); a generous multiple of that on a loaded 2-core
#: machine, so that only a stuck computation hits it.
DEFAULT_DOMAIN_TIME_BUDGET_S = 60.0
#: the parameters that change the domain (they are part of its cache key)
DOMAIN_PARAMETERS = {"min_tension", "certify_min_decay_rate"}

USAGE = """monitor: stability domain of the plant's configuration, reference gate and margin.

  ros2 run cdpr_stability monitor --ros-args -r __ns:=/cdpr -p safety_margin:=0.01

Topics: sub configuration, state, reference_request (PointStamped); pub reference (latched),
verdict, margin, domain (latched), /diagnostics. Service: check_reference (CheckReference).
Parameters: safety_margin, clamp, fallback, max_reference_age_s, min_tension, certify_min_decay_rate,
domain_time_budget_s, warn_margin, stale_timeout_s, margin_rate_hz, frame_id, cache_dir,
cache_max_entries, request_queue_depth, plant_node (the last six read-only)."""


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
        declare_float(self, "certify_min_decay_rate", 0.0, 0.0, 1000.0,
                      "A domain is served only if every interior sample of its certification decays faster than "
                      "this, -max Re(eigenvalue) > it [1/s] (0: asymptotically stable); changing it recomputes "
                      "the domain.")
        declare_float(self, "domain_time_budget_s", DEFAULT_DOMAIN_TIME_BUDGET_S, 0.001, 3600.0,
                      "A domain computation still running after this long is stopped (checked between its "
                      "stages) and reported as failed [s]; changing it retries a failed computation.")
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
        declare_value(self, "fallback", "nearest_safe", ParameterType.PARAMETER_STRING,
                      "What replaces a reference in force a new domain no longer admits: the safe point "
                      "nearest to it toward the centre, or the centre.", constraints="one of: " + ", ".join(FALLBACKS))
        self._cache_max_entries = declare_int(
            self, "cache_max_entries", 64, 1, 100_000,
            "At most this many domains are kept in the cache (least recently used evicted).", read_only=True)
        queue_depth = declare_int(self, "request_queue_depth", 1000, 1, 100_000,
                                  "History depth of reference_request (requests buffered while busy).", read_only=True)
        plant_node = declare_value(self, "plant_node", "plant", ParameterType.PARAMETER_STRING,
                                   "The node of this namespace whose configuration the monitor gates against.",
                                   read_only=True)
        self._me = qualified_name(self.get_namespace(), self.get_name())
        self._plant = qualified_name(self.get_namespace(), plant_node)
        self._rules = tuple(PublisherRule(topic, self._plant) for topic in (CONFIGURATION, STATE)) + tuple(
            PublisherRule(topic, self._me) for topic in (REFERENCE, VERDICT, DOMAIN, MARGIN))
        self._resolved = {rule.topic: self.resolve_topic_name(rule.topic) for rule in self._rules}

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
        self._rejection_log = ThrottledLog(self.get_logger(), "warn", REJECTION_LOG_INTERVAL_S)
        self._integrity_log = ThrottledLog(self.get_logger(), "error", REJECTION_LOG_INTERVAL_S)
        self._unserved = SequenceGapCounter()
        self._unserved_log = ThrottledLog(self.get_logger(), "warn", REJECTION_LOG_INTERVAL_S)
        self.reference_pub = self.create_publisher(PointStamped, REFERENCE, LATCHED, event_callbacks=_QUIET_PUB)
        # one verdict per request: the writer keeps as many as the request queue, so that a burst reaches a
        # slower requester instead of being overwritten in the writer's history
        self.verdict_pub = self.create_publisher(ReferenceVerdict, VERDICT, queue_depth, event_callbacks=_QUIET_PUB)
        self.margin_pub = self.create_publisher(StabilityMargin, MARGIN, 10, event_callbacks=_QUIET_PUB)
        self.domain_pub = self.create_publisher(DomainDescription, DOMAIN, LATCHED, event_callbacks=_QUIET_PUB)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10, event_callbacks=_QUIET_PUB)
        self.create_subscription(PlantConfiguration, CONFIGURATION, self._on_configuration, LATCHED)
        # The plant state (100 Hz) only feeds the diagnostics (10 Hz): taken serialised, decoded when read.
        self.create_subscription(PlantState, STATE, self._on_state, 10, event_callbacks=_QUIET_SUB, raw=True)
        self._request_sub = self.create_subscription(PointStamped, REFERENCE_REQUEST, self._on_request, queue_depth,
                                 event_callbacks=_QUIET_SUB)
        self.create_service(CheckReference, CHECK_REFERENCE, self._on_check)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="domain")
        self._running: tuple[tuple, concurrent.futures.Future, float] | None = None
        self._wanted_key: tuple | None = None
        self._configuration: PlantConfiguration | None = None   # trusted: the plant's, confirmed by its state
        self._candidate: PlantConfiguration | None = None       # received, not yet confirmed by the state
        self._domain = None            # the domain of (configuration, min_tension), once computed
        self._domain_key: tuple | None = None
        self._served_domain_id = ""    # the domain the reference in force was last judged on
        self._adopted = False          # the reference the plant follows has been taken over
        self._fault = ""
        self._graph_checked = False    # nothing is served before the first look at the ROS graph
        self._unidentified_since: float | None = None
        self._mismatch_since: float | None = None
        self._domain_error = ""
        self._last_state_raw: bytes | None = None
        self._last_state: PlantState | None = None
        self._last_state_time: float | None = None
        self.counts = {"accepted": 0, "rejected": 0}
        self.create_timer(1.0 / margin_rate, self._on_timer)
        self.create_timer(1.0 / INTEGRITY_RATE_HZ, self._check_integrity)
        # The domain is computed in a worker thread; its completion wakes the executor through a guard
        # condition, so the node needs no polling timer competing with the requests.
        self._domain_ready = self.create_guard_condition(self._collect_domain)
        self.get_logger().info(f"waiting for the configuration of {self._plant} (refusing requests until its "
                               "domain is ready)")

    # -- trust: whose configuration, which publishers ---------------------------------------------
    def _publishers_of(self, topic: str) -> list[str]:
        return [qualified_name(e.node_namespace, e.node_name) for e in self.get_publishers_info_by_topic(topic)]

    def _on_configuration(self, msg: PlantConfiguration) -> None:
        """A configuration is a candidate only if its content hashes to its config_hash; it is gated
        against once the plant's state reports that hash (:meth:`_consider_candidate`)."""
        try:
            params, controller, omega0 = params_from_configuration(msg)
            consistent = configuration_hash(params, controller.value, omega0) == msg.config_hash
        except ValueError as error:
            self._integrity_log(f"ignored an invalid plant configuration: {error}")
            return
        if not consistent:
            self._integrity_log(f"ignored a configuration whose config_hash {msg.config_hash!r} is not the hash "
                                "of its content")
            return
        self._candidate = msg
        self._consider_candidate()

    def _consider_candidate(self) -> None:
        candidate, state = self._candidate, self._last_state
        if candidate is None or state is None or candidate.config_hash != state.config_hash or self._fault:
            return
        self._candidate = None
        if self._configuration is None or candidate.config_hash != self._configuration.config_hash:
            self._configuration = candidate
            self._request_domain()

    def _check_integrity(self) -> None:
        """The ROS graph and the plant's state against the trust rules (module docstring)."""
        fault = self._graph_fault()
        now = time.monotonic()
        state = self._last_state
        if self._configuration is not None and state is not None \
                and state.config_hash != self._configuration.config_hash:
            self._mismatch_since = self._mismatch_since or now
            if not fault and now - self._mismatch_since > self._stale_timeout_s:
                fault = (f"the plant's state reports configuration {state.config_hash} ({state.controller} "
                         f"ω0={state.omega0:g}), the monitor gates against {self._configuration.config_hash}")
        else:
            self._mismatch_since = None
        if fault != self._fault or not self._graph_checked:
            if fault:
                self.get_logger().error(f"integrity fault, refusing every request: {fault}")
            elif self._fault:
                self.get_logger().info(f"integrity restored (was: {self._fault})")
            self._fault, self._graph_checked = fault, True
            self._update_serving()
        self._consider_candidate()

    def _graph_fault(self) -> str:
        """The first publisher rule violated, or a second node with this monitor's name; '' if none.  A
        publisher whose node is not identified yet is a fault only after UNIDENTIFIED_GRACE_S."""
        violation, unidentified = first_violation(self._rules,
                                                  lambda topic: self._publishers_of(self._resolved[topic]))
        if violation:
            return violation
        nodes = (qualified_name(ns, name) for name, ns in self.get_node_names_and_namespaces())
        duplicate = duplicate_nodes(self._me, nodes)
        if duplicate:
            return duplicate
        now = time.monotonic()
        if not unidentified:
            self._unidentified_since = None
            return ""
        self._unidentified_since = self._unidentified_since or now
        return unidentified if now - self._unidentified_since > UNIDENTIFIED_GRACE_S else ""

    # -- domain lifecycle ------------------------------------------------------------------
    def _request_domain(self) -> None:
        """Compute (or load) the domain of the trusted configuration; coalesced: while one computation runs,
        only the latest wanted key waits, and the running one is abandoned at its next stage."""
        if self._configuration is None:
            return
        key = (self._configuration.config_hash, float(self.get_parameter("min_tension").value),
               float(self.get_parameter("certify_min_decay_rate").value))
        if key == self._domain_key and self._domain is not None:
            return
        self._wanted_key = key
        self._domain_error = ""   # about another key (or a retry): "not ready" until this one's outcome
        if self._domain is not None:
            self._domain = None   # fail-safe: nothing is accepted until the matching domain is ready
            self._update_serving()
        if self._running is None:
            self._start_domain(key)

    def _start_domain(self, key: tuple) -> None:
        try:
            params, controller, omega0 = params_from_configuration(self._configuration)
        except ValueError as error:
            self._domain_error = f"invalid plant configuration: {error}"
            self.get_logger().error(self._domain_error)
            return
        self.get_logger().info(f"loading or computing the domain for {controller.value.upper()} ω0={omega0}")
        future = self._executor.submit(load_or_compute, params, controller, omega0, min_tension=key[1],
                                       settings={"certify_min_decay_rate": key[2]}, cache_dir=self.cache_dir,
                                       max_entries=self._cache_max_entries, cancelled=lambda: self._wanted_key != key,
                                       time_budget_s=float(self.get_parameter("domain_time_budget_s").value))
        self._running = (key, future, time.monotonic())
        future.add_done_callback(self._on_domain_computed)

    def _on_domain_computed(self, _future) -> None:
        """Worker thread: hand the finished domain to the executor thread."""
        try:
            self._domain_ready.trigger()
        except Exception:  # the node was destroyed while computing: nothing left to hand over to
            pass

    def _collect_domain(self) -> None:
        if self._running is None or not self._running[1].done():
            return
        key, future, started = self._running
        self._running = None
        if key != self._wanted_key:
            self._start_domain(self._wanted_key)  # superseded while computing: the latest one now
            return
        try:
            domain = future.result()
        except DomainComputationCancelled:
            return
        except NoUsableDomainError as error:   # the configuration has none: said once, every request refused
            self._refuse_all(f"{error} ({controller_text(self._configuration)}, config {key[0][:12]})")
            return
        except Exception as error:  # a failed continuation, the time budget: reported, the node stays up and refuses
            self._refuse_all(f"domain computation failed: {type(error).__name__}: {error}")
            return
        if not domain.certification.certified:
            self._refuse_all(_not_certified(domain, key[2]))
            return
        self._domain_error = ""
        self._domain, self._domain_key = domain, key
        self.get_logger().info(f"domain {domain.domain_id} ready in {time.monotonic() - started:.2f} s "
                               f"(area {domain.area:.4f} m^2, {domain.origin})")
        self._publish_domain(domain)
        self._update_serving()
        # The long-lived heap (modules, messages, the domain and its index) is final now: a full collection
        # here, then freezing it out of the cyclic GC, keeps later collections small and the tail of the
        # request latency free of multi-millisecond generation-2 pauses.
        gc.collect()
        gc.freeze()

    def _refuse_all(self, why: str) -> None:
        """No domain to serve for the wanted key: ``why`` is the ERROR log line (once), the diagnostics'
        message and the text of every DOMAIN_NOT_READY verdict until the next key."""
        self._domain_error = why
        self.get_logger().error(f"{why}; refusing every reference")

    def _update_serving(self) -> None:
        """Serve the domain only while it is for the configuration the plant reports and nothing is faulty;
        on the first serving adopt the plant's reference, on a new domain re-check the reference in force."""
        if not self._graph_checked:
            self._check_integrity()   # a first look at the graph now (it comes back here), not at the next tick
            return
        self.gate.fault = self._fault
        state = self._last_state
        serving = (self._domain is not None and not self._fault and state is not None
                   and state.config_hash == self._configuration.config_hash)
        self.gate.set_domain(self._domain if serving else None)
        if not serving:
            return
        if not self._adopted:
            self._adopted = True
            self.gate.reference_in_force = (float(state.reference.x), float(state.reference.y))
            self.get_logger().info(f"adopted the reference the plant follows: ({state.reference.x:.4f}, "
                                   f"{state.reference.y:.4f})")
            self._recheck_reference_in_force()
            self._publish_reference()
        elif self._domain.domain_id != self._served_domain_id:
            self._recheck_reference_in_force()
        self._served_domain_id = self._domain.domain_id
        self._publish_margin()

    def _recheck_reference_in_force(self) -> Decision | None:
        """A reference in force the domain (or the policy) no longer admits is replaced by the fallback:
        verdict (REASON_DOMAIN_CHANGED), reference in force and a log line; the decision, or None if kept."""
        old = self.gate.reference_in_force
        decision = self.gate.recheck()
        if decision is None:
            return None
        stamp = self._clock.now().to_msg()
        request = PointStamped()
        request.header.stamp, request.header.frame_id = stamp, self.frame_id
        request.point.x, request.point.y = old
        self.verdict_pub.publish(self._fill_verdict(ReferenceVerdict(), request, decision, stamp))
        self._publish_reference(stamp)
        self.get_logger().warn(decision.text)
        return decision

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
        msg.config_hash = self._configuration.config_hash
        self.domain_pub.publish(msg)

    # -- reference gate ----------------------------------------------------------------------
    def _policy(self) -> GatePolicy:
        return GatePolicy(
            safety_margin=float(self.get_parameter("safety_margin").value),
            frame_id=self.frame_id,
            max_age_s=float(self.get_parameter("max_reference_age_s").value),
            clamp=bool(self.get_parameter("clamp").value),
            fallback=str(self.get_parameter("fallback").value),
        )

    def _on_request(self, request: PointStamped, info) -> None:
        """Serve this request, then up to DRAIN_BATCH more already waiting, in one executor wake-up.

        A wake-up of the rclpy executor (wait set rebuilt, every waitable scanned) costs more than a
        decision; under a flood, taking the waiting requests directly keeps the cost per request at the
        decision and its verdict, so the queue stays short and a valid request is not stuck behind it."""
        self._serve(request, info)
        sub = self._request_sub
        for _ in range(DRAIN_BATCH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self._serve(*taken)

    def _serve(self, request: PointStamped, info) -> None:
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
            self._rejection_log(f"rejected ({_coordinate(request.point.x)}, {_coordinate(request.point.y)}): "
                                f"{decision.text}")
        if self._unserved.observe(info["publication_sequence_number"]):
            self._unserved_log(f"{self._unserved.lost} requests lost unanswered so far (the request queue of "
                               f"depth {self.get_parameter('request_queue_depth').value} overflowed)")

    def _on_check(self, request: CheckReference.Request, response: CheckReference.Response):
        now = self._clock.now()
        stamp = now.to_msg()
        decision = self._decide(self.gate.evaluate, request.reference, now.nanoseconds, check_stamp=False)
        self._fill_verdict(response.verdict, request.reference, decision, stamp)
        stale = self.gate.stamp_problem(_age_s(request.reference.header.stamp, now.nanoseconds))
        response.stamp_fresh = not stale
        response.stamp_text = stale or "fresh"
        response.verdict.reference_in_force = _point(self.gate.reference_in_force)
        response.margin = self._margin_message((request.reference.point.x, request.reference.point.y), stamp)
        return response

    def _decide(self, gate_call, request: PointStamped, now_ns: int, **options) -> Decision:
        """The gate's decision; a request the gate cannot evaluate is refused, the node stays up (fail-safe)."""
        x, y = request.point.x, request.point.y
        try:
            decision = gate_call(x, y, request.header.frame_id, _age_s(request.header.stamp, now_ns), **options)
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
        if decision.reason is Reason.DOMAIN_NOT_READY and self._domain_error:
            decision = replace(decision, text=f"refused: {self._domain_error}")   # why there is no domain
        return decision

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
        """The plant state: its arrival time (staleness) and the configuration it reports (~20 µs to decode)."""
        self._last_state_raw = raw
        self._last_state_time = time.monotonic()
        previous = self._last_state
        self._last_state = state = deserialize_message(raw, PlantState)
        if previous is None or previous.config_hash != state.config_hash:
            self._consider_candidate()
            self._update_serving()

    @property
    def last_state(self) -> PlantState | None:
        """The latest plant state received."""
        return self._last_state

    def _on_timer(self) -> None:
        margin = self._publish_margin()
        self.diagnostics_pub.publish(self._diagnostics(margin))

    def _diagnostics(self, margin: StabilityMargin) -> DiagnosticArray:
        status = DiagnosticStatus(name="cdpr_stability: monitor", hardware_id="cdpr")
        stale_after = self._stale_timeout_s
        if self._last_state_time is None or time.monotonic() - self._last_state_time > stale_after:
            status.level, status.message = DiagnosticStatus.STALE, f"no plant state for more than {stale_after} s"
        elif self._fault:
            status.level, status.message = DiagnosticStatus.ERROR, f"integrity fault, refusing requests: {self._fault}"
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
            KeyValue(key="nearest_kind", value=Kind(margin.nearest_kind.value).name.lower()),
            KeyValue(key="domain_id", value=margin.domain_id),
            KeyValue(key="accepted", value=str(self.counts["accepted"])),
            KeyValue(key="rejected", value=str(self.counts["rejected"])),
            KeyValue(key="unserved", value=str(self._unserved.lost)),
            KeyValue(key="integrity", value=self._fault or "ok"),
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
            if self.gate.domain is not None:
                self._recheck_reference_in_force()
                self._publish_margin()
        self._stale_timeout_s = float(self.get_parameter("stale_timeout_s").value)
        self._warn_margin = float(self.get_parameter("warn_margin").value)
        if names & DOMAIN_PARAMETERS:
            self._request_domain()
        elif "domain_time_budget_s" in names and self._domain_error and self._running is None:
            self._request_domain()    # a new budget: the failed computation is tried again

    def destroy_node(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


_POLICY_FIELDS = {"safety_margin": "safety_margin", "clamp": "clamp", "max_reference_age_s": "max_age_s",
                  "fallback": "fallback"}


def controller_text(configuration: PlantConfiguration) -> str:
    """'PID ω0=0.5' for a log line."""
    return f"{configuration.controller.upper()} ω0={configuration.omega0:g}"


def _not_certified(domain, min_decay_rate: float) -> str:
    """Why a domain is not served: its certification found pockets (samples with −max Re λ <= the rate, or
    where the equilibrium branch from the centre was lost)."""
    certification = domain.certification
    pockets = np.asarray(certification.pockets).reshape(-1, 2)
    where = ""
    if len(pockets):
        nearest = pockets[int(np.argmin(np.hypot(pockets[:, 0], pockets[:, 1])))]
        where = f", the one nearest the centre at ({nearest[0]:.4f}, {nearest[1]:.4f}) m"
    return (f"domain {domain.domain_id[:12]} is not certified: {len(pockets)} of {certification.samples} interior "
            f"samples decay no faster than certify_min_decay_rate {min_decay_rate:g} 1/s (min decay rate "
            f"{certification.min_decay_rate:.3g} 1/s{where})")


def _point(xy: tuple[float, float]) -> Point:
    return Point(x=float(xy[0]), y=float(xy[1]))


def _coordinate(value: float) -> str:
    """A request coordinate for a log line: fixed point in the workspace's range, else 4 significant digits."""
    return f"{value:.4f}" if abs(value) < 1e4 else f"{value:.4g}"


def _age_s(stamp, now_ns: int) -> float | None:
    """Age of a header stamp at now [s]: (now − (sec·10⁹ + nanosec))·10⁻⁹; None for a zero stamp (no time
    given); a stamp before the epoch is not a valid time (rclpy's Time refuses it), hence infinitely stale."""
    stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    if stamp_ns == 0:
        return None
    if stamp_ns < 0:
        return float("inf")
    return (now_ns - stamp_ns) * 1e-9


def main() -> int:
    return run_node(MonitorNode, USAGE)


if __name__ == "__main__":
    sys.exit(main())
