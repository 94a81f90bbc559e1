"""A probe node run inside a network namespace ("host"): talks to the test over stdin / stdout (JSON lines).

The test process itself stays in the root namespace on LOCALHOST and cannot see DDS traffic inside the
namespaces, so everything it observes there goes through a probe. Events (stdout, one JSON object a line,
``t`` = CLOCK_MONOTONIC, shared by every namespace):

  {"event": "ready"}                                   the node is up
  {"event": "diag", "t", "level", "message"}           every /diagnostics status of the monitor (--diagnostics)
  {"event": "state", "t", "ref", "status", "reference_status"}   /cdpr/state, at most 20 a second (--state)
  {"event": "nodes", "names": [...]}                   answer to {"cmd": "nodes"}
  {"event": "count", "verdicts", "requests"}           answer to {"cmd": "count"}
  {"event": "subscribers", "names"}                    answer to {"cmd": "subscribers", "topic"}
  {"event": "matched", "ok"}                           answer to {"cmd": "wait_matched", "timeout"}
  {"event": "latency", "samples": [s or null, ...]}    answer to {"cmd": "latency", "n", "x", "y", "gap"}

Commands (stdin): nodes, subscribers, count, wait_matched, latency, quit. The probe's node is not named ``monitor`` (the
plant follows only its namespace's monitor) and publishes only ``reference_request``.
"""

from __future__ import annotations

import argparse
import json
import queue
import sys
import threading
import time


def emit(**event) -> None:
    sys.stdout.write(json.dumps(event) + "\n")
    sys.stdout.flush()


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--name", required=True)
    parser.add_argument("--diagnostics", action="store_true")
    parser.add_argument("--state", action="store_true")
    parser.add_argument("--verdicts", action="store_true", help="count /cdpr/verdict (and requests) from the start")
    args = parser.parse_args()

    import rclpy
    from cdpr_stability_msgs.msg import PlantState, ReferenceVerdict
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node(args.name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    counts = {"verdicts": 0, "requests": 0}
    pending: dict = {"stamp": None, "sent": 0.0, "got": None}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        now = time.monotonic()
        for status in msg.status:
            if status.name == "cdpr_stability: monitor":
                level = status.level if isinstance(status.level, int) else ord(status.level)
                emit(event="diag", t=now, level=level, message=status.message)

    last_state = [0.0]

    def on_state(msg: PlantState) -> None:
        now = time.monotonic()
        if now - last_state[0] < 0.05:
            return
        last_state[0] = now
        emit(event="state", t=now, ref=[msg.reference.x, msg.reference.y], status=msg.status,
             reference_status=msg.reference_status, sim_time=msg.sim_time)

    def on_verdict(msg: ReferenceVerdict) -> None:
        counts["verdicts"] += 1
        stamp = (msg.request.header.stamp.sec, msg.request.header.stamp.nanosec)
        if pending["stamp"] == stamp and pending["got"] is None:
            pending["got"] = time.perf_counter()

    if args.diagnostics:
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 100)
    if args.state:
        node.create_subscription(PlantState, "/cdpr/state", on_state, 100)
    verdict_sub = node.create_subscription(ReferenceVerdict, "/cdpr/verdict", on_verdict, 1000)
    request_pub = node.create_publisher(PointStamped, "/cdpr/reference_request", 100)
    node.create_subscription(PointStamped, "/cdpr/reference_request",
                             lambda _msg: counts.__setitem__("requests", counts["requests"] + 1), 1000)

    commands: queue.Queue = queue.Queue()

    def read_stdin() -> None:
        for line in sys.stdin:
            if line.strip():
                commands.put(json.loads(line))
        commands.put({"cmd": "quit"})

    threading.Thread(target=read_stdin, daemon=True).start()
    emit(event="ready")

    def spin_for(seconds: float, until=lambda: False) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if until():
                return True
            executor.spin_once(timeout_sec=0.002)
        return until()

    def send(x: float, y: float) -> tuple[int, int]:
        msg = PointStamped()
        msg.header.frame_id = "cdpr_base"
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.point.x, msg.point.y = float(x), float(y)
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        pending.update(stamp=stamp, got=None, sent=time.perf_counter())
        request_pub.publish(msg)
        return stamp

    try:
        while True:
            executor.spin_once(timeout_sec=0.01)
            try:
                command = commands.get_nowait()
            except queue.Empty:
                continue
            cmd = command["cmd"]
            if cmd == "quit":
                break
            if cmd == "nodes":
                emit(event="nodes", names=sorted(f"{ns.rstrip('/')}/{name}"
                                                 for name, ns in node.get_node_names_and_namespaces()))
            elif cmd == "subscribers":
                emit(event="subscribers", names=sorted(
                    info.node_name for info in node.get_subscriptions_info_by_topic(command["topic"])))
            elif cmd == "count":
                spin_for(float(command.get("settle", 0.0)))
                emit(event="count", **counts)
            elif cmd == "wait_matched":
                ok = spin_for(float(command.get("timeout", 30.0)),
                              lambda: request_pub.get_subscription_count() >= int(command.get("subscribers", 1))
                              and verdict_sub.get_publisher_count() >= 1)
                emit(event="matched", ok=ok)
            elif cmd == "latency":
                samples = []
                for _ in range(int(command["n"])):
                    send(command["x"], command["y"])
                    if spin_for(float(command.get("timeout", 2.0)), lambda: pending["got"] is not None):
                        samples.append(pending["got"] - pending["sent"])
                    else:
                        samples.append(None)
                    spin_for(float(command.get("gap", 0.005)))
                pending["stamp"] = None
                emit(event="latency", samples=samples)
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
