"""The request path under attack, over loopback DDS with the real plant and monitor processes. Three tables:

1. request -> verdict with 50 % of the requests outside the domain (near: just outside, far: 0.3 m, absurd:
   |x| ~ 1e308), 200 Hz, against a bare echo node measured in the same run (blocks alternate, as in
   bench_gate_latency). Target: p99 <= 5 ms and <= 1.5x the echo p99.
2. a 2,000 req/s flood of mixed bad requests from another process (tests/faults/flood_script.py) for
   FLOOD_S, while valid requests at 50 Hz are timed. Target: valid p99 <= 20 ms, and every request is
   answered or counted (the monitor's diagnostics: accepted + rejected + unserved >= sent).
3. configuration floods of 50 Hz x CONFIG_FLOOD_S: (a) a rogue node publishing distinct configurations,
   (b) the plant itself retuned (omega0 set through its parameter service at 50 Hz); then the rogue stops /
   the plant's configuration is restored. Target: the monitor serves the real configuration (diagnostics
   OK, an inside request accepted) within 2 s.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_gate_latency import ECHO, Probe, bench_environment, cpu_seconds, percentiles, stop  # noqa: E402

from cdpr_stability.rosenv import ensure_localhost  # noqa: E402


ROOT = Path(__file__).resolve().parents[1]
RATE_HZ = 200.0
COUNT = 1000            # requests per path in table 1
BLOCK = 100
WARM_UP = 50            # requests per path before the measured ones
FLOOD_HZ, FLOOD_S = 2000, 5.0
CONFIG_FLOOD_HZ, CONFIG_FLOOD_S = 50.0, 20.0
# request kinds of table 1: x of each (a unique offset is added: the verdict is matched by its x)
MIX = {"inside": 0.02, "near outside": 0.14, "far outside": 0.3, "absurd": 1e308}


def spin_for(node, seconds: float) -> None:
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=min(0.01, max(0.0, end - time.monotonic())))


def spin_until(node, condition, timeout: float) -> bool:
    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        rclpy.spin_once(node, timeout_sec=0.01)
    return bool(condition())


class MixedProbe(Probe):
    """Probe whose requests cycle through MIX; latencies are also kept per request kind."""

    def __init__(self, node, request_topic: str, replies: dict) -> None:
        super().__init__(node, request_topic, replies)
        self.kind_of: dict[float, str] = {}
        self.by_kind: dict[str, list[float]] = {k: [] for k in MIX}
        self._i = 0

    def publish(self, node, x: float) -> None:
        outside = list(MIX)[1:]
        kind = outside[(self._i // 2) % len(outside)] if self._i % 2 else "inside"
        self._i += 1
        offset = x - 0.02
        value = MIX[kind] * (1 + offset) if kind == "absurd" else MIX[kind] + offset
        self.kind_of[value] = kind
        super().publish(node, value)

    def _on_reply(self, name: str, key):
        sent, latencies = self.sent[name], self.latencies[name]

        def on_reply(msg) -> None:
            x = key(msg)
            t = sent.pop(x, None)
            if t is not None:
                latencies.append(time.perf_counter() - t)
                self.by_kind[self.kind_of.get(x, "inside")].append(latencies[-1])
        return on_reply


def alternate(node, paths: list[Probe]) -> None:
    """COUNT requests per path at RATE_HZ, paths alternating by blocks of BLOCK (as bench_gate_latency.run)."""
    import rclpy

    spin_until(node, lambda: all(p.pub.get_subscription_count() for p in paths), 30)
    for path in paths:             # warm-up, not measured: every reply path matched and exercised once
        for j in range(WARM_UP):
            path.publish(node, 0.019 - 1e-6 * j)
            spin_for(node, 1.0 / RATE_HZ)
    spin_for(node, 0.5)
    for path in paths:
        for samples in (*path.latencies.values(), *getattr(path, "by_kind", {}).values()):
            samples.clear()
        for sent in path.sent.values():
            sent.clear()
    period, next_time = 1.0 / RATE_HZ, time.perf_counter()
    for i in range(COUNT * len(paths)):
        block, j = divmod(i, BLOCK)
        paths[block % len(paths)].publish(node, 0.02 + 1e-6 * (block // len(paths) * BLOCK + j))
        next_time += period
        while time.perf_counter() < next_time:
            rclpy.spin_once(node, timeout_sec=max(0.0, next_time - time.perf_counter()))
    spin_until(node, lambda: not any(s for p in paths for s in p.sent.values()), 2.0)


class Diagnostics:
    def __init__(self, node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from cdpr_stability.nodes.topics import DIAGNOSTICS

        self.last = None
        node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on, 50)

    def _on(self, msg) -> None:
        for status in msg.status:
            if status.name == "cdpr_stability: monitor":
                self.last = status

    def value(self, key: str) -> str:
        return next(v.value for v in self.last.values if v.key == key)

    def ok(self) -> bool:
        return self.last is not None and self.last.level == b"\x00"   # DiagnosticStatus.OK


def verdict_offsets() -> dict[str, int]:
    """Byte offsets, in a serialised ReferenceVerdict whose frame ids are 'cdpr_base', of its stamp, its
    request's stamp and its request's x (found on a sample, so a change of the layout fails here)."""
    from cdpr_stability_msgs.msg import ReferenceVerdict
    from rclpy.serialization import serialize_message

    sample = ReferenceVerdict()
    sample.header.frame_id = sample.request.header.frame_id = "cdpr_base"
    sample.header.stamp.sec, sample.header.stamp.nanosec = 123456789, 987654321
    sample.request.header.stamp.sec, sample.request.header.stamp.nanosec = 223456789, 887654321
    sample.request.point.x = 0.0113579
    raw = serialize_message(sample)
    return {"stamp": raw.find(struct.pack("<iI", 123456789, 987654321)),
            "request_stamp": raw.find(struct.pack("<iI", 223456789, 887654321)),
            "x": raw.find(struct.pack("<d", 0.0113579))}


def main() -> None:
    ensure_localhost()
    env, log_dir = bench_environment()
    import rclpy
    from cdpr_stability_msgs.msg import DomainDescription, PlantConfiguration, ReferenceVerdict
    from geometry_msgs.msg import PointStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from cdpr_stability.nodes.topics import CONFIGURATION, DOMAIN, LATCHED, REFERENCE_REQUEST, VERDICT, absolute

    cache = tempfile.mkdtemp(prefix="cdpr_bench_cache_")
    args = ["--ros-args", "-r", "__ns:=/cdpr"]
    quiet = dict(cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    monitor_log = open(Path(log_dir) / "monitor.out", "w")
    procs = [
        subprocess.Popen([sys.executable, "-c", ECHO], env=env, **quiet),
        subprocess.Popen([sys.executable, "-m", "cdpr_stability.nodes.plant", *args], env=env, **quiet),
        subprocess.Popen([sys.executable, "-m", "cdpr_stability.nodes.monitor", *args, "-p", f"cache_dir:={cache}",
                          "-p", "max_reference_age_s:=5.0"], env=env, cwd=ROOT, stdout=monitor_log,
                         stderr=subprocess.STDOUT),
    ]
    monitor_pid = procs[2].pid
    rclpy.init()
    node = rclpy.create_node("attack_bench")
    rows: list[str] = []
    try:
        ready: list = []
        configurations: list = []
        node.create_subscription(DomainDescription, absolute(DOMAIN), ready.append, LATCHED)
        node.create_subscription(PlantConfiguration, absolute(CONFIGURATION), configurations.append, LATCHED)
        diagnostics = Diagnostics(node)
        if not spin_until(node, lambda: ready and configurations and diagnostics.ok(), 120):
            raise SystemExit(f"the monitor did not serve a domain in 120 s: {diagnostics.last}")

        # -- 1. 50 % outside -----------------------------------------------------------------------
        echo = Probe(node, "/cdpr/echo_in", {"echo": (PointStamped, "/cdpr/echo_out", lambda m: m.point.x)})
        mixed = MixedProbe(node, absolute(REFERENCE_REQUEST),
                           {"verdict": (ReferenceVerdict, absolute(VERDICT), lambda m: m.request.point.x)})
        cpu0, wall0 = cpu_seconds(monitor_pid), time.monotonic()
        alternate(node, [echo, mixed])
        cpu1, wall1 = cpu_seconds(monitor_pid), time.monotonic()
        _, base99 = percentiles(echo.latencies["echo"])
        rows.append(f"{'1. 200 Hz, 50 % outside':34} {'n':>6} {'p50 ms':>8} {'p99 ms':>8} {'p99 / echo':>10}"
                    "   target p99 <= 5 ms and <= 1.5x echo")
        for name, samples in [("echo node (baseline)", echo.latencies["echo"]),
                              ("request -> verdict, all", mixed.latencies["verdict"]),
                              *[(f"  {kind}", mixed.by_kind[kind]) for kind in MIX]]:
            p50, p99 = percentiles(samples)
            rows.append(f"{name:34} {len(samples):6d} {p50:8.3f} {p99:8.3f} {p99 / base99:10.2f}")
        rows.append(f"monitor CPU {(cpu1 - cpu0) / (wall1 - wall0):.0%} of a core")

        # -- 2. a 2,000 req/s flood of mixed bad requests ---------------------------------------------
        before = {k: int(diagnostics.value(k)) for k in ("accepted", "rejected", "unserved")}
        flood = subprocess.Popen([sys.executable, str(ROOT / "tests/faults/flood_script.py"), str(FLOOD_HZ),
                                  str(FLOOD_S)], env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True)
        # The valid verdicts are picked out of the flood's raw (CDR) verdicts without decoding the rest: this
        # reader must not fall behind 2,000 verdicts/s and load the 2 cores it shares with the monitor.
        offsets = verdict_offsets()
        sent_at: dict[float, float] = {}
        decided: list[float] = []     # request stamp -> verdict stamp [s], both from this machine's clock
        round_trip: list[float] = []  # publish -> verdict received here [s]

        def account(raw: bytes) -> None:
            x = struct.unpack_from("<d", raw, offsets["x"])[0]
            if 0.011 <= x < 0.012:
                sec, nsec = struct.unpack_from("<iI", raw, offsets["stamp"])
                rsec, rnsec = struct.unpack_from("<iI", raw, offsets["request_stamp"])
                decided.append((sec - rsec) + 1e-9 * (nsec - rnsec))
                t = sent_at.pop(x, None)
                if t is not None:
                    round_trip.append(time.perf_counter() - t)

        def on_raw_verdict(raw: bytes) -> None:
            account(raw)
            for _ in range(256):          # the waiting ones too, in this wake-up (as the monitor does)
                with verdicts.handle:
                    taken = verdicts.handle.take_message(verdicts.msg_type, verdicts.raw)
                if taken is None:
                    return
                account(taken[0])
        verdicts = node.create_subscription(ReferenceVerdict, absolute(VERDICT), on_raw_verdict, 1000, raw=True)
        valid_pub = node.create_publisher(PointStamped, absolute(REFERENCE_REQUEST), 100)
        spin_for(node, 1.0)       # the flood starts (it waits for the subscription, then 0.5 s)
        i, valid_sent = 0, 0
        cpu0, wall0 = cpu_seconds(monitor_pid), time.monotonic()
        while flood.poll() is None:
            msg = PointStamped()
            msg.header.frame_id = "cdpr_base"
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.point.x = 0.011 + 1e-7 * i
            sent_at[msg.point.x] = time.perf_counter()
            valid_pub.publish(msg)
            i += 1
            valid_sent += 1
            spin_for(node, 1.0 / 50)
        cpu1, wall1 = cpu_seconds(monitor_pid), time.monotonic()
        flood_sent = int(flood.stdout.read().split("SENT ")[-1])
        spin_for(node, 2.0)
        after = {k: int(diagnostics.value(k)) for k in ("accepted", "rejected", "unserved")}
        counted = {k: after[k] - before[k] for k in after}
        total = flood_sent + valid_sent
        p50, p99 = percentiles(round_trip)
        rows.append("")
        rows.append(f"2. flood {FLOOD_HZ} req/s x {FLOOD_S:g} s (half bad) + valid requests at 50 Hz"
                    "   target valid p99 <= 20 ms, every request answered or counted")
        d50, d99 = percentiles(decided)
        rows.append(f"   valid requests, request stamp -> verdict stamp (queueing + decision in the monitor): "
                    f"n {len(decided)}, p50 {d50:.3f} ms, p99 {d99:.3f} ms")
        rows.append(f"   valid requests, round trip to this bench's reader ({len(round_trip)}/{valid_sent} received): "
                    f"p50 {p50:.3f} ms, p99 {p99:.3f} ms")
        rows.append(f"   sent {total}: answered {counted['accepted'] + counted['rejected']} "
                    f"(accepted {counted['accepted']}, rejected {counted['rejected']}), counted unserved "
                    f"{counted['unserved']}, unaccounted {max(0, total - sum(counted.values()))}; "
                    f"monitor CPU {(cpu1 - cpu0) / (wall1 - wall0):.0%} of a core")

        # -- 3a. a rogue floods distinct configurations --------------------------------------------------
        rogue = rclpy.create_node("rogue_configurator", namespace="/cdpr")
        publisher = rogue.create_publisher(PlantConfiguration, CONFIGURATION, LATCHED)
        real = configurations[-1]
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < CONFIG_FLOOD_S:
            spoof = PlantConfiguration()
            for field in spoof.get_fields_and_field_types():
                setattr(spoof, field, getattr(real, field))
            spoof.omega0 = 0.5 + 1e-3 * k
            spoof.config_hash = f"{k:016x}"
            publisher.publish(spoof)
            k += 1
            spin_for(node, 1.0 / CONFIG_FLOOD_HZ)
        faulted = not diagnostics.ok()
        rogue.destroy_node()
        stopped = time.monotonic()
        accepted = []
        sub_verdicts = node.create_subscription(ReferenceVerdict, absolute(VERDICT), accepted.append, 100)
        request_pub = node.create_publisher(PointStamped, absolute(REFERENCE_REQUEST), 10)

        def serving() -> bool:
            msg = PointStamped()
            msg.header.frame_id = "cdpr_base"
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.point.x = 0.0123
            request_pub.publish(msg)
            spin_for(node, 0.02)
            return diagnostics.ok() and any(v.accepted and v.request.point.x == 0.0123 for v in accepted)
        ok_a = spin_until(node, serving, 30.0)
        recovery_a = time.monotonic() - stopped
        rows.append("")
        rows.append(f"3. configuration flood {CONFIG_FLOOD_HZ:g} Hz x {CONFIG_FLOOD_S:g} s      target: serving the "
                    "real configuration <= 2 s after it stops")
        rows.append(f"   a) rogue node, {k} distinct configurations: monitor faulted during it: {faulted}; serving "
                    f"again {recovery_a:.2f} s after it stopped{'' if ok_a else ' (NOT within 30 s)'}")

        # -- 3b. the plant itself retuned at 50 Hz ---------------------------------------------------------
        client = node.create_client(SetParameters, "/cdpr/plant/set_parameters")
        spin_until(node, client.service_is_ready, 10.0)

        def set_omega0(value: float):
            request = SetParameters.Request(parameters=[Parameter(name="omega0", value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
            return client.call_async(request)
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < CONFIG_FLOOD_S:
            set_omega0(0.45 + 1e-4 * (k % 1000))
            k += 1
            spin_for(node, 1.0 / CONFIG_FLOOD_HZ)
        future = set_omega0(0.5)
        spin_until(node, future.done, 10.0)
        restored = time.monotonic()
        accepted.clear()
        ok_b = spin_until(node, serving, 60.0)
        recovery_b = time.monotonic() - restored
        computations = monitor_log_text = (Path(log_dir) / "monitor.out").read_text()
        started = computations.count("loading or computing the domain")
        finished = len([line for line in monitor_log_text.splitlines() if " ready in " in line])
        rows.append(f"   b) plant retuned {k} times: domain computations started {started}, finished {finished} "
                    f"(coalesced, superseded ones abandoned); serving the restored configuration "
                    f"{recovery_b:.2f} s after it was restored{'' if ok_b else ' (NOT within 60 s)'}")
        node.destroy_subscription(sub_verdicts)
        cache_entries = len(list(Path(cache).glob("*.npz")))
        rows.append(f"   domain cache entries after the floods: {cache_entries} (bound: cache_max_entries = 64)")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop(procs)
    print("\n".join(rows))
    print(f"machine load average {os.getloadavg()[0]:.2f}; numpy {np.__version__}")


if __name__ == "__main__":
    main()
