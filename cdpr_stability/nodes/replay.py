"""``replay`` node: republishes a recorded bag with its original timing and QoS.

One raw publisher per topic (the recorded CDR bytes are published as they are), with the
first offered QoS profile of the recording (so latched topics such as ``configuration`` and
``domain`` are transient local again). Timing comes from :func:`cdpr_stability.bag.replay`
(log-time spacing divided by ``rate``). Exits 0 when the bag is done (``exit_when_done``).

    python -m cdpr_stability.nodes.replay --ros-args -p bag:=bags/demo_pid -p rate:=2.0
"""

from __future__ import annotations

import sys
import threading
import time

from rcl_interfaces.msg import ParameterType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from cdpr_stability.bag import BagReader, replay
from cdpr_stability.bag.reader import BagReadError
from cdpr_stability.nodes.common import run_node
from cdpr_stability.nodes.descriptors import declare_float, declare_string_list, declare_value
from cdpr_stability.nodes.recorder import import_message_class

USAGE = """replay: republishes a bag (directory or .mcap) with its original timing and QoS.

  python -m cdpr_stability.nodes.replay --ros-args -p bag:=bags/demo_pid -p rate:=1.0 \\
      -p "topics:=[/cdpr/state,/cdpr/domain]"

Parameters (read-only): bag, rate (>0; 1 = recorded speed), topics (default: all),
wait_for_subscribers_s (wait up to this long for a first subscriber), linger_s,
exit_when_done."""

MATCH_SETTLE_S = 0.3  # after the first subscriber appears, before the first message
# Discovery of a new participant on loopback takes up to ~3 s here: wait_for_subscribers_s defaults to 5 s.
_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL}
_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"transient_local": DurabilityPolicy.TRANSIENT_LOCAL, "volatile": DurabilityPolicy.VOLATILE}
_LIVELINESS = {"automatic": LivelinessPolicy.AUTOMATIC, "manual_by_topic": LivelinessPolicy.MANUAL_BY_TOPIC}


def _duration(value: dict) -> Duration | None:
    ns = int(value["sec"]) * 1_000_000_000 + int(value["nsec"])
    # rosbag2 writes "infinite" as a huge value; 0 and huge both mean "unset" for us
    return Duration(nanoseconds=ns) if 0 < ns < 2**62 else None


def qos_from_dict(profiles: list[dict]) -> QoSProfile:
    """The QoS to offer for a topic, from the recorded offered profiles (first one wins)."""
    if not profiles:
        return QoSProfile(depth=10)
    p = profiles[0]
    depth = max(1, int(p.get("depth", 10)))
    qos = QoSProfile(history=_HISTORY.get(p["history"], HistoryPolicy.KEEP_LAST), depth=depth)
    qos.reliability = _RELIABILITY.get(p["reliability"], ReliabilityPolicy.RELIABLE)
    qos.durability = _DURABILITY.get(p["durability"], DurabilityPolicy.VOLATILE)
    qos.liveliness = _LIVELINESS.get(p["liveliness"], LivelinessPolicy.AUTOMATIC)
    for name in ("deadline", "lifespan", "liveliness_lease_duration"):
        duration = _duration(p[name])
        if duration is not None:
            setattr(qos, name, duration)
    return qos


class ReplayNode(Node):
    def __init__(self) -> None:
        super().__init__("replay")
        bag_path = declare_value(self, "bag", "", ParameterType.PARAMETER_STRING,
                                 "Bag directory (metadata.yaml + *.mcap) or a .mcap file.", read_only=True)
        self.rate = declare_float(self, "rate", 1.0, 1e-3, 1e3, "Playback speed factor (2 = twice as fast).",
                                  read_only=True)
        wanted = declare_string_list(self, "topics", "Topics to replay; empty: every topic of the bag.")
        self.wait_s = declare_float(self, "wait_for_subscribers_s", 5.0, 0.0, 600.0,
                                    "Wait up to this long for a first subscriber before playing [s].", read_only=True)
        self.linger_s = declare_float(self, "linger_s", 1.0, 0.0, 3600.0,
                                      "Stay up this long after the last message (latched data stays available) [s].",
                                      read_only=True)
        self.exit_when_done = declare_value(self, "exit_when_done", True, ParameterType.PARAMETER_BOOL,
                                            "Exit when the bag is done.", read_only=True)
        if not bag_path:
            raise ValueError("parameter bag is not set")
        self.bag = BagReader(bag_path)
        unknown = [t for t in wanted if t not in self.bag.topics]
        if unknown:
            raise ValueError(f"topics not in the bag: {unknown} (it has {sorted(self.bag.topics)})")
        self.topics = wanted or sorted(self.bag.topics)
        self.publishers_by_topic = {}
        for name in self.topics:
            info = self.bag.topics[name]
            try:
                msg_class = import_message_class(info.type)
            except (ImportError, AttributeError) as error:
                self.get_logger().warning(f"not replaying {name}: cannot import {info.type} ({error})")
                continue
            self.publishers_by_topic[name] = self.create_publisher(msg_class, name, qos_from_dict(
                info.offered_qos_profiles))
        if not self.publishers_by_topic:
            self.bag.close()
            raise BagReadError(f"{bag_path}: nothing to replay: no message type of the bag is known here "
                               f"({', '.join(sorted({self.bag.topics[t].type or '?' for t in self.topics}))[:200]})")
        self.stop = threading.Event()
        self.published = 0
        self.get_logger().info(f"replaying {len(self.publishers_by_topic)} topics of {bag_path} at x{self.rate}")
        self.thread = threading.Thread(target=self._play, name="replay", daemon=True)
        self.thread.start()

    def _play(self) -> None:
        deadline = time.monotonic() + self.wait_s
        while (time.monotonic() < deadline and not self.stop.is_set()
               and not any(p.get_subscription_count() for p in self.publishers_by_topic.values())):
            self.stop.wait(0.05)
        if any(p.get_subscription_count() for p in self.publishers_by_topic.values()):
            # Our writer sees the reader before the reader has matched our writer: a message sent at once
            # can be lost. Let the other side of the match complete before the first message.
            self.stop.wait(MATCH_SETTLE_S)
        try:
            self.published = replay(self.bag.messages(list(self.publishers_by_topic)),
                                    lambda m: self.publishers_by_topic[m.topic].publish(m.data),
                                    rate=self.rate, stop=self.stop)
        except Exception as error:  # noqa: BLE001 - report and stop the node
            if not self.stop.is_set():
                _FAILED.append(error)
                print(f"replay: {error}" if isinstance(error, BagReadError) else
                      f"replay: {type(error).__name__}: {error}", file=sys.stderr, flush=True)
            self.context.try_shutdown()
            return
        if self.stop.is_set():
            return
        print(f"replay: published {self.published} messages on {len(self.publishers_by_topic)} topics",
              flush=True)
        if self.exit_when_done:
            self.stop.wait(self.linger_s)
            self.context.try_shutdown()

    def destroy_node(self) -> None:
        self.stop.set()
        self.thread.join(timeout=2.0)
        self.bag.close()
        super().destroy_node()


_FAILED: list[BaseException] = []


def main() -> int:
    code = run_node(ReplayNode, USAGE)  # a bad bag or parameter: one line, exit 2
    if _FAILED:  # found while playing: a defect of the bag is bad input, anything else a failure
        return 2 if isinstance(_FAILED[0], BagReadError) else 1
    return code


if __name__ == "__main__":
    sys.exit(main())
