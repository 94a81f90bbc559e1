"""``scenario_player`` node: plays a reference scenario to the monitor and summarises its verdicts.

Reads a scenario YAML (see :mod:`cdpr_stability.suite.scenario`), waits for the monitor's
``domain`` (latched) and for subscribers on ``reference_request``, then publishes each sample
as a ``reference_request`` (PointStamped, stamped now, frame ``cdpr_base`` unless the scenario
asks for a wrong frame or a stale stamp) at ``t / time_scale`` wall seconds. Subscribes
``verdict``, ``margin`` and ``state``; prints one line per verdict outcome change; at the end
writes a JSON summary to ``summary_file`` and exits 0.
"""

from __future__ import annotations

import math
import sys
import time

from cdpr_stability_msgs.msg import DomainDescription, PlantState, ReferenceVerdict, StabilityMargin
from rcl_interfaces.msg import ParameterType
from rclpy.duration import Duration
from rclpy.node import Node

from cdpr_stability.domain.kinds import KIND_NAMES
from cdpr_stability.nodes.common import WORKSPACE_FRAME, run_node
from cdpr_stability.nodes.descriptors import declare_float, declare_int, declare_value
from cdpr_stability.nodes.monitor_client import MonitorClient
from cdpr_stability.nodes.topics import STATE
from cdpr_stability.suite.scenario import ScenarioError, load_scenario
from cdpr_stability.suite.summary import VerdictTally, reason_name, write_summary

EXIT_BAD_SCENARIO = 2
JUMP_M = 0.01  # an accepted request this far from the previous one gets its own summary line

USAGE = """scenario_player: plays a reference scenario (YAML) to the monitor and summarises the verdicts.

  ros2 run cdpr_stability scenario_player --ros-args -r __ns:=/cdpr \\
      -p scenario_file:=config/demo_scenario.yaml -p time_scale:=5.0 -p summary_file:=/tmp/summary.json

Topics: pub reference_request (PointStamped); sub verdict, margin, state, domain (latched).
Parameters: scenario_file, summary_file, time_scale, wait_for_domain_s, wait_for_subscribers,
wait_for_state_subscribers, wait_timeout_s, settle_s, linger_s, stale_age_s (all read-only). Exits 0 when the scenario is done."""


class ScenarioPlayer(Node):
    def __init__(self) -> None:
        super().__init__("scenario_player")
        path = declare_value(self, "scenario_file", "", ParameterType.PARAMETER_STRING,
                             "Scenario YAML to play (segments hold/step/ramp/circle).", read_only=True)
        self.summary_file = declare_value(self, "summary_file", "", ParameterType.PARAMETER_STRING,
                                          "Where to write the JSON summary at the end ('' = nowhere).",
                                          read_only=True)
        self.time_scale = declare_float(self, "time_scale", 1.0, 0.1, 100.0,
                                        "Scenario (simulated) seconds per wall-clock second; use the plant's.",
                                        read_only=True)
        self.wait_for_domain_s = declare_float(
            self, "wait_for_domain_s", 120.0, 0.0, 3600.0,
            "Wait up to this long for the monitor's domain before playing [s]; 0 = do not wait.", read_only=True)
        self.wait_for_subscribers = declare_int(
            self, "wait_for_subscribers", 1, 0, 100,
            "Wait for this many subscribers on reference_request before playing.", read_only=True)
        self.wait_for_state_subscribers = declare_int(
            self, "wait_for_state_subscribers", 1, 0, 100,
            "Wait until the plant's state topic has this many subscriptions in the graph (this node counts; "
            "the launcher adds the recorder and the monitor) and a first state arrived.", read_only=True)
        self.wait_timeout_s = declare_float(self, "wait_timeout_s", 10.0, 0.0, 3600.0,
                                            "Maximum wait for the plant and the subscribers [s].", read_only=True)
        self.settle_s = declare_float(
            self, "settle_s", 0.5, 0.0, 60.0,
            "Once everything waited for is there, wait this long more before playing [s]: the player sees the "
            "graph, not whether the monitor's publishers have matched the recorder's subscriptions yet.",
            read_only=True)
        self.linger_s = declare_float(self, "linger_s", 2.0, 0.0, 600.0,
                                      "After the last sample, wait up to this long for outstanding verdicts [s].",
                                      read_only=True)
        self.stale_age_s = declare_float(self, "stale_age_s", 10.0, 0.0, 1e6,
                                         "Age of the stamp of a 'stale: true' request [s].", read_only=True)
        if not path:
            raise ScenarioError("parameter scenario_file is not set")
        self.scenario = load_scenario(path)

        self.tally = VerdictTally()
        self.monitor = MonitorClient(self, on_verdict=self._on_verdict, on_margin=self._on_margin,
                                     on_domain=self._on_domain)
        self.create_subscription(PlantState, STATE, self._on_state, 10)
        self.domain: DomainDescription | None = None
        self._state_seen = False
        self.phase = "waiting"
        self._created = time.monotonic()
        self._ready_since: float | None = None
        self._play_start = 0.0
        self._play_end = 0.0
        self._next = 0
        self._last_request: tuple[float, float] | None = None
        self._say(
            f"scenario {self.scenario.name!r}: {len(self.scenario.samples)} requests over "
            f"{self.scenario.duration:.1f} s (x{self.time_scale} -> {self.scenario.duration / self.time_scale:.1f} s wall)")
        self.create_timer(0.01, self._tick)

    # -- subscriptions -----------------------------------------------------------------------
    def _on_domain(self, msg: DomainDescription) -> None:
        if self.domain is None:
            self._say(f"domain {msg.domain_id[:12]} ready ({msg.controller.upper()} ω0={msg.omega0:g}, "
                      f"area {msg.area:.4f} m^2)")
        self.domain = msg

    def _on_verdict(self, msg: ReferenceVerdict) -> None:
        changed = self.tally.add_verdict(msg.accepted, msg.reason, msg.clamped)
        x, y = msg.request.point.x, msg.request.point.y
        previous, self._last_request = self._last_request, (x, y)
        # one line per outcome change, and per jump of an accepted request (a new step target)
        jumped = previous is not None and math.hypot(x - previous[0], y - previous[1]) > JUMP_M
        if not (changed or (msg.accepted and jumped)):
            return
        where = f"({x:+.3f}, {y:+.3f}) [{msg.request.header.frame_id or '-'}]"
        margin = f"margin {msg.margin:+.4f} m" if math.isfinite(msg.margin) else "margin n/a"
        kind = KIND_NAMES.get(msg.boundary_kind.value, "?")
        if msg.accepted:
            text = f"ACCEPTED {where} {margin}, nearest {kind}" + (" (clamped)" if msg.clamped else "")
        else:
            text = f"REJECTED {where} {reason_name(msg.reason)}: {msg.reason_text} ({margin})"
        self._say(f"t={self._scenario_time():6.1f} s  {text}")

    def _on_margin(self, msg: StabilityMargin) -> None:
        self.tally.add_margin(msg.margin, msg.inside, msg.nearest_kind.value,
                              (msg.reference.x, msg.reference.y), msg.domain_id)

    def _on_state(self, msg: PlantState) -> None:
        self._state_seen = True
        self.tally.final_position = (msg.position.x, msg.position.y)
        self.tally.final_reference = (msg.reference.x, msg.reference.y)

    # -- playing -----------------------------------------------------------------------------
    def _scenario_time(self) -> float:
        if self.phase == "waiting":
            return 0.0
        return (time.monotonic() - self._play_start) * self.time_scale

    def _ready(self) -> bool:
        waited = time.monotonic() - self._created
        if self.wait_for_domain_s > 0.0 and self.domain is None:
            if waited < self.wait_for_domain_s:
                return False
            self.get_logger().warn(f"no domain after {self.wait_for_domain_s} s: playing anyway")
            self.wait_for_domain_s = 0.0
        if waited >= self.wait_timeout_s:
            return True
        if self.monitor.request_subscribers() < self.wait_for_subscribers:
            return False
        if self.wait_for_state_subscribers > 0:
            state_topic = self.resolve_topic_name(STATE)
            if not self._state_seen or \
                    len(self.get_subscriptions_info_by_topic(state_topic)) < self.wait_for_state_subscribers:
                return False
        return True

    def _settled(self, now: float) -> bool:
        """True once :meth:`_ready` has held for ``settle_s`` without a break."""
        if not self._ready():
            self._ready_since = None
            return False
        if self._ready_since is None:
            self._ready_since = now
        return now - self._ready_since >= self.settle_s

    def _tick(self) -> None:
        now = time.monotonic()
        if self.phase == "waiting":
            if not self._settled(now):
                return
            self.phase, self._play_start = "playing", now
            self._say(f"playing {self.scenario.name!r} ({len(self.scenario.samples)} requests)")
        if self.phase == "playing":
            samples = self.scenario.samples
            elapsed = (now - self._play_start) * self.time_scale
            while self._next < len(samples) and samples[self._next].t <= elapsed:
                self._publish(samples[self._next])
                self._next += 1
            if self._next >= len(samples) and elapsed >= self.scenario.duration:
                self.phase, self._play_end = "lingering", now
        if self.phase == "lingering":
            if self.domain is None:  # no monitor answers: linger only long enough to flush the last requests
                done = now - self._play_end >= min(self.linger_s, 0.3)
            else:
                done = self.tally.verdicts >= self.tally.requests or now - self._play_end >= self.linger_s
            if done:
                self._finish()

    def _publish(self, sample) -> None:
        stamp = self.get_clock().now()
        if sample.stale:
            stamp = stamp - Duration(nanoseconds=int(self.stale_age_s * 1e9))
        self.monitor.request(sample.x, sample.y, stamp=stamp, frame_id=sample.frame or WORKSPACE_FRAME)
        self.tally.requests += 1

    def _finish(self) -> None:
        self.phase = "done"
        summary = self.tally.summary(
            scenario=self.scenario.name,
            scenario_duration_s=self.scenario.duration,
            time_scale=self.time_scale,
            domain_ready=self.domain is not None,
            domain_id=self.domain.domain_id if self.domain is not None else "",
            controller=self.domain.controller if self.domain is not None else "",
            omega0=self.domain.omega0 if self.domain is not None else None,
        )
        counts = ", ".join(f"{name} {n}" for name, n in summary["by_reason"].items()) or "no verdicts"
        self._say(f"done: {summary['requests_published']} requests, {summary['verdicts']} verdicts ({counts})")
        if self.summary_file:
            write_summary(self.summary_file, summary)
            self._say(f"summary written to {self.summary_file}")
        self.context.try_shutdown()  # spin returns; run_node exits 0

    def _say(self, text: str) -> None:
        print(f"[scenario] {text}", flush=True)


def main() -> int:
    return run_node(ScenarioPlayer, USAGE)  # a bad scenario or parameter: one line, exit 2


if __name__ == "__main__":
    sys.exit(main())
