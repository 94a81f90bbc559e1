"""The recorder node end to end: real publisher process, real recorder process, rosbags reads."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest
import yaml

from bag_helpers import HERE, python_env, read_with_rosbags, run_python

N_STRINGS, M_POSES = 60, 40


def start_recorder(env, output_dir, *params: str) -> subprocess.Popen:
    args = ["-m", "cdpr_stability.nodes.recorder", "--ros-args", "-r", "__ns:=/cdpr",
            "-p", f"output_dir:={output_dir}", "-p", "discovery_period_s:=0.2", "-p", "flush_period_s:=0.2"]
    for p in params:
        args += ["-p", p]
    return run_python(args, env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=15.0) -> str:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f"process did not stop on {sig!r}:\n{out}")
    return out


def publish(env, n=N_STRINGS, m=M_POSES):
    proc = run_python([HERE / "publisher_script.py", n, m, "--namespace", "/cdpr"], env,
                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out, _ = proc.communicate(timeout=40)
    assert proc.returncode == 0 and "DONE" in out, out
    return out


@pytest.mark.timeout(90)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_recorder_records_everything_and_closes_cleanly(tmp_path, ros_env, sig):
    """SIGINT/SIGTERM: clean close, exit 0. SIGKILL (0.5 s after the last message, flush
    period 0.2 s): the bag is still complete and readable, only the summary is missing."""
    env = python_env(ros_env)
    recorder = start_recorder(env, tmp_path, "bag_name:=run")
    try:
        publish(env)
        time.sleep(0.5)
    finally:
        out = stop(recorder, sig)
    if sig == signal.SIGKILL:
        assert recorder.returncode == -signal.SIGKILL, out
    else:
        assert recorder.returncode == 0, out
        assert f"wrote {N_STRINGS + M_POSES + 1} messages on 3 topics" in out, out
    bag = tmp_path / "run"

    connections, messages, meta = read_with_rosbags(bag)
    counts = {}
    for topic, *_ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    assert counts.get("/cdpr/chatter") == N_STRINGS, out
    assert counts.get("/cdpr/pose") == M_POSES, out
    assert counts.get("/cdpr/config") == 1, out  # latched, published before the recorder subscribed
    assert [m[3].data for m in messages if m[0] == "/cdpr/chatter"] == [f"message {i}" for i in range(N_STRINGS)]
    poses = [m[3] for m in messages if m[0] == "/cdpr/pose"]
    assert [p.pose.position.x for p in poses] == [float(i) for i in range(M_POSES)]
    assert all(p.header.frame_id == "cdpr_base" for p in poses)
    assert [m[2] for m in messages] == sorted(m[2] for m in messages)
    assert not any(c.topic in ("/rosout", "/parameter_events") for c in connections)

    by_topic = {c.topic: c for c in connections}
    assert by_topic["/cdpr/config"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    assert by_topic["/cdpr/chatter"].ext.offered_qos_profiles[0].reliability.name == "RELIABLE"

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["ros_distro"] == "jazzy" and info["storage_identifier"] == "mcap"
    assert info["message_count"] == N_STRINGS + M_POSES + 1
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/cdpr/pose"]["message_count"] == M_POSES
    assert topics["/cdpr/pose"]["topic_metadata"]["type"] == "geometry_msgs/msg/PoseStamped"
    for entry in topics.values():
        assert entry["topic_metadata"]["offered_qos_profiles"], entry
        assert entry["topic_metadata"]["type_description_hash"].startswith("RIHS01_")


@pytest.mark.timeout(60)
def test_recorder_with_a_topic_list_records_only_those(tmp_path, ros_env):
    env = python_env(ros_env)
    recorder = start_recorder(env, tmp_path, "bag_name:=some", "topics:=[chatter]", "compression:=lz4")
    try:
        # the publisher waits for a subscriber on every topic: give it a stand-in for /cdpr/pose
        helper = run_python(["-c", HELPER_SUBSCRIBER], env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
        try:
            publish(env, n=20, m=5)
        finally:
            stop(helper, signal.SIGINT)
    finally:
        out = stop(recorder)
    assert recorder.returncode == 0, out
    connections, messages, _ = read_with_rosbags(tmp_path / "some")
    assert {c.topic for c in connections} == {"/cdpr/chatter"}
    assert len(messages) == 20


HELPER_SUBSCRIBER = """
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("stand_in")
node.create_subscription(PoseStamped, "/cdpr/pose", lambda m: None, 10)
node.create_subscription(String, "/cdpr/config", lambda m: None,
                         QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


@pytest.mark.timeout(30)
def test_unwritable_output_dir_exits_non_zero_with_a_clear_message(tmp_path, ros_env):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("occupied")
    recorder = start_recorder(python_env(ros_env), blocker / "bags", "bag_name:=x")
    out, _ = recorder.communicate(timeout=20)
    assert recorder.returncode == 1, out
    assert "cannot create bag" in out and str(blocker) in out and "Not a directory" in out, out
    assert "Traceback" not in out


@pytest.mark.timeout(30)
def test_invalid_parameters_are_rejected(tmp_path, ros_env):
    env = python_env(ros_env)
    for bad in ("compression:=gzip", "flush_period_s:=100.0", "max_bag_size_mb:=0"):
        recorder = start_recorder(env, tmp_path, "bag_name:=x", bad)
        out, _ = recorder.communicate(timeout=20)
        assert recorder.returncode == 2, (bad, out)
        assert "invalid parameter" in out, (bad, out)
    assert not (tmp_path / "x").exists()


def test_help_needs_no_ros(ros_env):
    proc = run_python(["-m", "cdpr_stability.nodes.recorder", "--help"], python_env(ros_env),
                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0 and "output_dir" in out


BIG_PUBLISHER = """
import time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("big_publisher")
pub = node.create_publisher(String, "/cdpr/big", 100)
end = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
for i in range(150):
    pub.publish(String(data=f"{i:05d}" + "abcdefghij" * 1000))
    time.sleep(0.02)
print("DONE", flush=True)
"""


def _limit_file_size():  # runs in the child: a "disk" that is full after 300 kB per file
    import resource

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # get EFBIG instead of being killed
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))


@pytest.mark.timeout(60)
def test_disk_full_exits_non_zero_and_keeps_a_readable_bag(tmp_path, ros_env):
    env = python_env(ros_env)
    args = ["-m", "cdpr_stability.nodes.recorder", "--ros-args", "-p", f"output_dir:={tmp_path}",
            "-p", "bag_name:=full", "-p", "compression:=none", "-p", "flush_period_s:=0.1",
            "-p", "discovery_period_s:=0.2"]
    # Fast DDS cannot create its shared-memory segments under the limit and falls back to
    # UDP, which LOCALHOST keeps on the loopback interface.
    recorder = run_python(args, env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          preexec_fn=_limit_file_size)
    publisher = run_python(["-c", BIG_PUBLISHER], env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = recorder.communicate(timeout=30)
    finally:
        stop(publisher)
        if recorder.poll() is None:
            stop(recorder)
    assert recorder.returncode == 1, out
    assert "cannot write bag" in out and "File too large" in out, out
    _, messages, _ = read_with_rosbags(tmp_path / "full")
    indices = [int(m[3].data[:5]) for m in messages]
    assert indices and indices == list(range(len(indices)))
