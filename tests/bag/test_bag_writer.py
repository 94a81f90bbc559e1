"""BagWriter round trips, read back with the independent rosbags reader."""

from __future__ import annotations

import random
import subprocess
import sys
import time

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from bag_helpers import python_env, read_with_rosbags
from cdpr_stability.bag import BagWriteError, BagWriter, dump_qos_profiles, parse_qos_profiles, qos_profile

T0 = 1_700_000_000_000_000_000


def pose(i: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = f"frame{i}"
    msg.header.stamp.sec = i
    msg.header.stamp.nanosec = 7 * i
    msg.pose.position.x = 0.25 * i
    msg.pose.position.y = -1.5 * i
    msg.pose.orientation.z = 0.5
    msg.pose.orientation.w = 0.75
    return msg


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_round_trip_values_equal(tmp_path, compression):
    bag = tmp_path / "bag"
    latched = qos_profile(durability="transient_local", depth=1)
    with BagWriter(bag, compression=compression, flush_period_s=None, fsync=False) as writer:
        writer.add_topic("/chatter", "std_msgs/msg/String", [qos_profile()])
        writer.add_topic("/pose", "geometry_msgs/msg/PoseStamped", dump_qos_profiles([latched]))
        for i in range(200):
            writer.write("/chatter", serialize_message(String(data=f"hello {i} é")), T0 + 2 * i * 1000)
            writer.write("/pose", serialize_message(pose(i)), T0 + (2 * i + 1) * 1000, publish_time_ns=T0 + i)

    connections, messages, meta = read_with_rosbags(bag)
    assert {c.topic: c.msgtype for c in connections} == {
        "/chatter": "std_msgs/msg/String",
        "/pose": "geometry_msgs/msg/PoseStamped",
    }
    assert meta.message_count == 400 and meta.ros_distro == "jazzy"
    assert [m[2] for m in messages] == [T0 + k * 1000 for k in range(400)]
    strings = [m[3].data for m in messages if m[0] == "/chatter"]
    assert strings == [f"hello {i} é" for i in range(200)]
    poses = [m[3] for m in messages if m[0] == "/pose"]
    for i, p in enumerate(poses):
        assert p.header.frame_id == f"frame{i}"
        assert (p.header.stamp.sec, p.header.stamp.nanosec) == (i, 7 * i)
        assert (p.pose.position.x, p.pose.position.y, p.pose.orientation.w) == (0.25 * i, -1.5 * i, 0.75)

    # QoS survives in both places rosbags compares (metadata.yaml and channel metadata)
    qos = {c.topic: c.ext.offered_qos_profiles for c in connections}
    assert qos["/pose"][0].durability.name == "TRANSIENT_LOCAL" and qos["/pose"][0].depth == 1
    assert qos["/chatter"][0].durability.name == "VOLATILE" and qos["/chatter"][0].depth == 10

    # the MCAP file itself: profile, encodings, chunk compression, summary, channel metadata
    (mcap_file,) = bag.glob("*.mcap")
    assert mcap_file.name == "bag_0.mcap"
    with mcap_file.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 400
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        expected = {"zstd": "zstd", "lz4": "lz4", "none": ""}[compression]
        assert {ci.compression for ci in summary.chunk_indexes} == {expected}
        for channel in summary.channels.values():
            assert parse_qos_profiles(channel.metadata["offered_qos_profiles"])
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        assert sum(1 for _ in reader.iter_messages()) == 400
        assert any(m.name == "rosbag2" for m in reader.iter_metadata())


def test_metadata_yaml_is_rosbag2_version_9(tmp_path):
    bag = tmp_path / "run"
    with BagWriter(bag, flush_period_s=None, fsync=False) as writer:
        writer.add_topic("/a", "std_msgs/msg/String", [qos_profile(reliability="best_effort")])
        writer.add_topic("/unused", "std_msgs/msg/String", [])
        for i in range(5):
            writer.write("/a", serialize_message(String(data=str(i))), T0 + i * 10)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["message_count"] == 5
    assert info["starting_time"] == {"nanoseconds_since_epoch": T0}
    assert info["duration"] == {"nanoseconds": 40}
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["files"] == [
        {"path": "run_0.mcap", "starting_time": {"nanoseconds_since_epoch": T0}, "duration": {"nanoseconds": 40},
         "message_count": 5}
    ]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/a"]["message_count"] == 5 and topics["/unused"]["message_count"] == 0
    meta = topics["/a"]["topic_metadata"]
    assert meta["serialization_format"] == "cdr"
    assert meta["type_description_hash"].startswith("RIHS01_")
    assert meta["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert set(meta["offered_qos_profiles"][0]) == {
        "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
        "liveliness_lease_duration", "avoid_ros_namespace_conventions",
    }


def test_split_by_size_gives_several_readable_files(tmp_path):
    bag = tmp_path / "split"
    rng = random.Random(1)
    payloads = ["".join(rng.choice("abcdefghijklmnopqrstuvwxyz0123456789") for _ in range(2000)) for _ in range(300)]
    with BagWriter(bag, max_bag_size=64 * 1024, chunk_size=16 * 1024, flush_period_s=None, fsync=False) as writer:
        writer.add_topic("/big", "std_msgs/msg/String", [qos_profile()])
        writer.add_topic("/pose", "geometry_msgs/msg/PoseStamped", [qos_profile()])
        for i, text in enumerate(payloads):
            writer.write("/big", serialize_message(String(data=text)), T0 + 2 * i)
            writer.write("/pose", serialize_message(pose(i)), T0 + 2 * i + 1)
        files = writer.files
    assert len(files) >= 3
    assert [f.name for f in files] == [f"split_{k}.mcap" for k in range(len(files))]
    for f in files:
        assert f.stat().st_size <= 64 * 1024 + 20 * 1024  # max size plus at most about one chunk
        with f.open("rb") as stream:  # each file is a complete MCAP with its own schemas
            summary = make_reader(stream, validate_crcs=True).get_summary()
            assert summary is not None and len(summary.schemas) == 2
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == [f.name for f in files]
    assert sum(f["message_count"] for f in info["files"]) == 600

    _, messages, meta = read_with_rosbags(bag)
    assert meta.message_count == 600
    assert [m[3].data for m in messages if m[0] == "/big"] == payloads
    assert [m[3].pose.position.x for m in messages if m[0] == "/pose"] == [0.25 * i for i in range(300)]


def test_periodic_flush_keeps_the_open_bag_readable(tmp_path):
    bag = tmp_path / "open"
    writer = BagWriter(bag, flush_period_s=0.05)
    try:
        writer.add_topic("/chatter", "std_msgs/msg/String", [qos_profile()])
        for i in range(20):
            writer.write("/chatter", serialize_message(String(data=str(i))), T0 + i)
        time.sleep(0.3)  # idle: the background thread must flush anyway
        _, messages, _ = read_with_rosbags(bag)  # the bag is still open for writing
        assert [m[3].data for m in messages] == [str(i) for i in range(20)]
    finally:
        writer.close()
    _, messages, _ = read_with_rosbags(bag)
    assert len(messages) == 20


def test_misuse_is_reported(tmp_path):
    bag = tmp_path / "b"
    with BagWriter(bag, flush_period_s=None, fsync=False) as writer:
        with pytest.raises(KeyError):
            writer.write("/nope", b"\x00\x01\x00\x00", T0)
        writer.add_topic("/a", "std_msgs/msg/String")
        writer.add_topic("/a", "std_msgs/msg/String")  # idempotent
        with pytest.raises(ValueError):
            writer.add_topic("/a", "geometry_msgs/msg/PoseStamped")
    with pytest.raises(BagWriteError):
        writer.write("/a", serialize_message(String()), T0)
    with pytest.raises(BagWriteError, match="not empty"):
        BagWriter(bag)  # never overwrite a bag
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "c", compression="gzip")


def test_unwritable_directory_is_a_clear_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(BagWriteError, match="cannot create bag"):
        BagWriter(blocker / "bag")


FULL_DISK_WRITER = r"""
import resource, signal, sys, time
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from cdpr_stability.bag import BagWriteError, BagWriter, qos_profile
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)        # EFBIG instead of being killed
writer = BagWriter(sys.argv[1], flush_period_s=None, compression="none", chunk_size=4096)
writer.add_topic("/chatter", "std_msgs/msg/String", [qos_profile()])
for i in range(50):
    writer.write("/chatter", serialize_message(String(data="x" * 100 + str(i))), 1000 + i)
writer.flush()
resource.setrlimit(resource.RLIMIT_FSIZE, (writer.files[0].stat().st_size + 1000,) * 2)  # "disk full"
try:
    for i in range(50, 5000):
        writer.write("/chatter", serialize_message(String(data="x" * 100 + str(i))), 1000 + i)
except BagWriteError as exc:
    print("ERROR", exc, flush=True)
    try:
        writer.close()
    except BagWriteError:
        pass
    sys.exit(0)
sys.exit("no error raised")
"""


def test_disk_full_keeps_the_last_flushed_bag_readable(tmp_path, ros_env):
    bag = tmp_path / "full"
    proc = subprocess.run(
        [sys.executable, "-c", FULL_DISK_WRITER, str(bag)],
        env=python_env(ros_env), capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "ERROR cannot write bag" in proc.stdout
    assert "File too large" in proc.stdout
    _, messages, _ = read_with_rosbags(bag)
    # everything flushed before the "disk" filled up, plus the chunks committed since
    data = [m[3].data for m in messages]
    assert len(data) >= 50
    assert data == ["x" * 100 + str(i) for i in range(len(data))]
    assert not list(bag.glob(".metadata.yaml.tmp"))
