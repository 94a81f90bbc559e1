"""Recorder node: subscribes (raw CDR) to the suite's topics and writes a rosbag2 MCAP bag.

A thin rclpy adapter over :class:`cdpr_stability.bag.BagWriter`: topic discovery, QoS
matching and the node lifecycle live here, everything about files lives in ``bag/``.

Run::

    python -m cdpr_stability.nodes.recorder --ros-args -r __ns:=/cdpr -p output_dir:=bags/

SIGINT / SIGTERM finalise the bag (summary, footer, ``metadata.yaml``) and exit 0; a second SIGINT
during that is ignored. An unwritable output directory or a write error (disk full) logs the
reason and exits 1, leaving the bag as of its last flush (readable). Invalid parameters exit 2
(:func:`cdpr_stability.nodes.common.run_node`).
"""

from __future__ import annotations

import importlib
import sys
import time
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from cdpr_stability.bag.qos import qos_profile
from cdpr_stability.bag.writer import COMPRESSIONS, BagWriteError, BagWriter
from cdpr_stability.nodes.common import EXIT_FAILURE, checking_parameters, refuse_unknown_parameters, run_node

USAGE = """usage: python -m cdpr_stability.nodes.recorder [--ros-args -r __ns:=/cdpr -p NAME:=VALUE ...]

Records the suite's topics into a rosbag2 MCAP bag directory <output_dir>/<bag_name>.
Parameters: output_dir (default bags/), bag_name (default: a timestamp), topics (default []:
every topic on the graph, discovered periodically), flush_period_s (0.5), max_bag_size_mb (100),
compression (zstd|lz4|none). Stop with Ctrl-C / SIGTERM."""

DIAGNOSTICS_TOPIC = "/diagnostics"
EXCLUDED_BY_DEFAULT = ("/rosout", "/parameter_events")
DRAIN_BATCH = 1000  # messages taken per wake-up at most


def import_message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` -> the rosidl Python class (``rosidl_runtime_py`` is not on PyPI)."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ImportError(f"not a message type: {type_name!r}")
    module = importlib.import_module(f"{parts[0]}.msg")
    return getattr(module, parts[2])


def profile_to_dict(qos: Any) -> dict[str, Any]:
    """An rclpy ``QoSProfile`` -> the rosbag2 (metadata v9) dict of :mod:`cdpr_stability.bag.qos`."""
    return qos_profile(
        history=qos.history,
        depth=qos.depth,
        reliability=qos.reliability,
        durability=qos.durability,
        deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=qos.liveliness,
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


def default_bag_name() -> str:
    return datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def _make_node_class():  # rclpy is imported only once ensure_localhost() ran
    from rcl_interfaces.msg import ParameterType
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from cdpr_stability.nodes.descriptors import declare_float, declare_int, declare_string_list, declare_value

    def subscription_qos(publishers: Sequence[Any]) -> QoSProfile:
        """rosbag2's ``adapt_request_to_offers``: what to request given the offers."""
        if not publishers:
            return QoSProfile(depth=10)
        offers = [p.qos_profile for p in publishers]
        depth = max(int(q.depth) for q in offers)
        if depth > 1:
            profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth)
        else:
            profile = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000)
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
        profile.reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
        profile.durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
        return profile

    class Recorder(Node):
        """Records topics into a :class:`BagWriter`; see the module docstring."""

        def __init__(self) -> None:
            super().__init__("recorder")
            output_dir = declare_value(self, "output_dir", "bags/", ParameterType.PARAMETER_STRING,
                                       "Directory that receives the bag directory <output_dir>/<bag_name>.",
                                       read_only=True)
            bag_name = declare_value(self, "bag_name", "", ParameterType.PARAMETER_STRING,
                                     "Name of the bag directory (and its files <bag_name>_N.mcap); "
                                     "empty: rosbag2_YYYY_MM_DD-HH_MM_SS of the start time.", read_only=True)
            wanted = declare_string_list(self, "topics", "Topics to record (relative names resolve in the node "
                                         "namespace), /diagnostics is always added. Empty: every topic on the graph "
                                         "(except /rosout and /parameter_events), discovered periodically.",
                                         read_only=True)
            flush_period_s = declare_float(self, "flush_period_s", 0.5, 0.05, 10.0,
                                           "Period (s) of chunk close + fsync + metadata.yaml rewrite: "
                                           "a crash loses at most this much data.", read_only=True)
            max_bag_size_mb = declare_int(self, "max_bag_size_mb", 100, 1, 10000,
                                          "Split into a new .mcap file when the current one would exceed this "
                                          "size (MiB).", read_only=True)
            compression = declare_value(self, "compression", "zstd", ParameterType.PARAMETER_STRING,
                                        "MCAP chunk compression: zstd, lz4 or none.", read_only=True,
                                        constraints="one of: zstd, lz4, none")
            discovery_period_s = declare_float(self, "discovery_period_s", 0.5, 0.05, 60.0,
                                               "Period (s) of the graph scan that subscribes to new topics.",
                                               read_only=True)

            if compression not in COMPRESSIONS or compression == "":
                raise ValueError(f"parameter compression must be zstd, lz4 or none, got {compression!r}")
            self._wanted: set[str] | None = None
            if wanted:
                self._wanted = {self.resolve_topic_name(t) for t in wanted} | {DIAGNOSTICS_TOPIC}
            self.bag_path = Path(output_dir) / (bag_name or default_bag_name())
            refuse_unknown_parameters(self)  # before the bag directory is created
            if checking_parameters():
                return  # only the parameters are checked: no bag

            self.writer = BagWriter(
                self.bag_path,
                compression=compression,
                max_bag_size=max_bag_size_mb * 1024 * 1024,
                flush_period_s=flush_period_s,
            )
            self._recorded: dict[str, Any] = {}
            self._skipped: set[str] = set()
            self._last_log_ns = 0
            self.get_logger().info(
                f"recording {'all topics' if self._wanted is None else sorted(self._wanted)} "
                f"to {self.bag_path} ({compression}, flush every {self.writer.flush_period_s} s)"
            )
            self._discover()
            self._timer = self.create_timer(discovery_period_s, self._discover)

        # ------------------------------------------------------------ discovery
        def _selected(self, name: str) -> bool:
            if self._wanted is not None:
                return name in self._wanted
            if name in EXCLUDED_BY_DEFAULT:
                return False
            return not any(part.startswith("_") for part in name.split("/"))  # hidden topics

        def _discover(self) -> None:
            if self.writer.error is not None:
                raise self.writer.error
            for name, types in self.get_topic_names_and_types():
                if name in self._recorded or name in self._skipped or not self._selected(name):
                    continue
                self._subscribe(name, types)

        def _subscribe(self, name: str, types: Sequence[str]) -> None:
            msg_type = types[0]
            if len(types) > 1:
                self.get_logger().warning(f"topic {name} has several types {list(types)}; recording {msg_type}")
            try:
                msg_class = import_message_class(msg_type)
            except (ImportError, AttributeError) as exc:
                self.get_logger().warning(f"not recording {name}: cannot import {msg_type} ({exc})")
                self._skipped.add(name)
                return
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                # Only subscribers so far: wait for a publisher (next scan) so that the requested QoS
                # follows the offers; a volatile request would miss a latched topic's message.
                return
            offered = [profile_to_dict(p.qos_profile) for p in publishers]
            self.writer.add_topic(name, msg_type, offered, allow_missing_schema=True)
            qos = subscription_qos(publishers)

            def on_message(data: bytes, info: dict[str, Any], topic: str = name) -> None:
                self._record(topic, data, info)
                self._drain(topic)

            self._recorded[name] = self.create_subscription(msg_class, name, on_message, qos, raw=True)
            self.get_logger().info(
                f"recording {name} [{msg_type}] ({qos.reliability.name.lower()}, {qos.durability.name.lower()})"
            )

        def _drain(self, topic: str) -> None:
            """Take what else is queued on the topic now: one executor wake-up per burst instead of per
            message (the executor's per-callback cost caps a plain subscriber at a few thousand msg/s).
            Bounded, so timers and the other topics still get their turn."""
            subscription = self._recorded.get(topic)
            if subscription is None:
                return
            for _ in range(DRAIN_BATCH):
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    return
                self._record(topic, taken[0], taken[1])

        def _record(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
            # log time = receive time; kept non-decreasing so a bag killed before close
            # (no MCAP summary, read in file order) is still in log-time order.
            now = max(time.time_ns(), self._last_log_ns)
            self._last_log_ns = now
            publish = info.get("source_timestamp") if isinstance(info, dict) else None
            self.writer.write(topic, data, now, publish or now)

        # ------------------------------------------------------------ shutdown
        @property
        def failed(self) -> BagWriteError | None:
            return self.writer.error

        def close_bag(self) -> None:
            """Finalise the bag (idempotent)."""
            if not self.writer.closed:
                self.writer.close()

    return Recorder


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run cdpr_stability recorder`` / ``python -m ...``): :func:`run_node` with the
    recorder's loop (until a write error) and its clean-up (close the bag, report, exit 0 or 1)."""
    return run_node(lambda: _make_node_class()(), USAGE, argv, name="recorder", spin=_spin_until_failed,
                    finish=_close_and_report, failures=(BagWriteError,))


def _spin_until_failed(node) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while rclpy.ok() and node.failed is None:
        executor.spin_once(timeout_sec=0.1)


def _close_and_report(node, code: int) -> int:
    """Finalise the bag (SIGINT is ignored meanwhile); the exit code: 1 after a write error."""
    import rclpy

    def report(message: str, fatal: bool = True) -> None:
        # after SIGINT/SIGTERM the context is gone and logging to /rosout would fail
        if rclpy.ok():
            (node.get_logger().fatal if fatal else node.get_logger().info)(message)
        else:
            print(f"[{'FATAL' if fatal else 'INFO'}] [recorder]: {message}", file=sys.stderr, flush=True)

    if node.failed is not None:
        report(f"{node.failed}; the bag keeps what was flushed before the error")
        code = EXIT_FAILURE
    else:
        try:
            node.close_bag()
            report(f"wrote {node.writer.message_count} messages on {len(node.writer.topics)} topics "
                   f"to {node.bag_path}", fatal=False)
        except BagWriteError as exc:
            report(str(exc))
            code = EXIT_FAILURE
    try:
        node.close_bag()
    except BagWriteError:
        pass  # already reported
    return code


if __name__ == "__main__":
    sys.exit(main())
