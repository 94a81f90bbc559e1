"""Recorder: sustained messages/s with zero loss (target >= 20 000/s) and memory.

A publisher process sends PlantState messages at increasing rates for a fixed time; the real
recorder process records them; the bag is read back with rosbags and the loss counted. Baselines
in the same run: a bare raw subscriber process that only counts, draining its queue like the
recorder (the rclpy + DDS ceiling), and the BagWriter alone writing the same bytes (the file ceiling). Prints one table.
"""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cdpr_stability.rosenv import child_environment

ROOT = Path(__file__).resolve().parents[1]
SECONDS = 3.0
RATES = (10_000, 20_000, 40_000)

PUBLISHER = """
import sys, time, rclpy
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy
from cdpr_stability_msgs.msg import PlantState
rate, seconds = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("flood")
qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(PlantState, "/cdpr/state", qos)
deadline = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(1.0)
msg = PlantState(controller="pid")
n = int(rate * seconds); start = time.perf_counter(); sent = 0
while sent < n:  # catch up to the schedule in bursts: no per-message clock reads
    due = min(n, int((time.perf_counter() - start) * rate) + 1)
    while sent < due:
        msg.sim_time = float(sent)
        pub.publish(msg)
        sent += 1
elapsed = time.perf_counter() - start
time.sleep(3.0)  # let the receiver drain its queue before it is stopped
print(n, elapsed, flush=True)
"""

COUNTER = """
import sys, rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy
from cdpr_stability_msgs.msg import PlantState
rclpy.init()
node = rclpy.create_node("counter")
count = [0]
def on(_data):
    count[0] += 1
    with sub.handle:
        while sub.handle.take_message(PlantState, True) is not None:
            count[0] += 1
qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
sub = node.create_subscription(PlantState, "/cdpr/state", on, qos, raw=True)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
print(count[0], flush=True)
"""


def peak_rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except FileNotFoundError:
        pass
    return float("nan")


def run(rate: int, receiver: str, workdir: Path) -> tuple[int, int, float, float]:
    """(published, received, achieved rate, receiver peak RSS MB)."""
    env = child_environment(random.randint(1, 100), str(workdir / "log"))
    bag = workdir / f"bag_{receiver}_{rate}"
    if receiver == "recorder":
        argv = [sys.executable, "-m", "cdpr_stability.nodes.recorder", "--ros-args", "-r", "__ns:=/cdpr",
                "-p", f"output_dir:={workdir}", "-p", f"bag_name:={bag.name}", "-p", "topics:=[/cdpr/state]"]
    else:
        argv = [sys.executable, "-c", COUNTER]
    sink = subprocess.Popen(argv, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    time.sleep(1.0)
    pub = subprocess.run([sys.executable, "-c", PUBLISHER, str(rate), str(SECONDS)], env=env, cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    published, elapsed = pub.stdout.split()
    rss = peak_rss_mb(sink.pid)
    sink.send_signal(signal.SIGINT)
    out, _ = sink.communicate(timeout=30)
    if receiver == "recorder":
        from rosbags.rosbag2 import Reader

        with Reader(bag) as reader:
            received = sum(1 for _ in reader.messages())
    else:
        received = int(out.split()[-1])
    return int(published), received, int(published) / float(elapsed), rss


def writer_ceiling(workdir: Path) -> float:
    from rclpy.serialization import serialize_message
    from cdpr_stability_msgs.msg import PlantState

    from cdpr_stability.bag import BagWriter

    data = serialize_message(PlantState(controller="pid"))
    n = 200_000
    with BagWriter(workdir / "writer_only") as writer:
        writer.add_topic("/cdpr/state", "cdpr_stability_msgs/msg/PlantState")
        start = time.perf_counter()
        for i in range(n):
            writer.write("/cdpr/state", data, i)
        elapsed = time.perf_counter() - start
    return n / elapsed


def main() -> None:
    workdir = Path(tempfile.mkdtemp(prefix="cdpr_bench_recorder_"))
    ceiling = writer_ceiling(workdir)
    print(f"BagWriter alone (no DDS): {ceiling:,.0f} msg/s")
    print(f"{'receiver':10} {'target/s':>9} {'achieved/s':>11} {'published':>10} {'received':>9} {'lost':>6} "
          f"{'peak RSS MB':>12} {'vs counter':>10}  (target: zero loss at >= 20 000 msg/s)")
    results = {}
    for rate in RATES:
        for receiver in ("counter", "recorder"):
            published, received, achieved, rss = run(rate, receiver, workdir)
            results[(receiver, rate)] = received
            ratio = received / max(1, results.get(("counter", rate), received))
            print(f"{receiver:10} {rate:9,d} {achieved:11,.0f} {published:10,d} {received:9,d} "
                  f"{published - received:6d} {rss:12.1f} {ratio:10.2f}")


if __name__ == "__main__":
    main()
