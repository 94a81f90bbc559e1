"""Our reader (time order across files, topic filter) and the replay timing helper."""

from __future__ import annotations

import threading
import time

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from cdpr_stability.bag import BagMessage, BagReader, BagWriter, qos_profile, read_messages, replay

T0 = 1_700_000_000_000_000_000


def make_bag(path, n=100, **kwargs):
    with BagWriter(path, flush_period_s=None, fsync=False, **kwargs) as writer:
        writer.add_topic("/a", "std_msgs/msg/String", [qos_profile()])
        writer.add_topic("/b", "std_msgs/msg/String", [qos_profile(durability="transient_local", depth=1)])
        for i in range(n):
            writer.write("/a" if i % 3 else "/b", serialize_message(String(data=f"{i:05d}" + "z" * 300)),
                         T0 + i * 1_000_000, publish_time_ns=T0 + i)
    return path


def test_reader_yields_time_ordered_messages_across_split_files(tmp_path):
    bag = make_bag(tmp_path / "bag", n=300, max_bag_size=8 * 1024, compression="none")
    with BagReader(bag) as reader:
        assert len(reader.files) >= 3
        assert reader.topics["/a"].type == "std_msgs/msg/String"
        assert reader.topics["/a"].message_count == 200 and reader.topics["/b"].message_count == 100
        assert reader.topics["/b"].offered_qos_profiles[0]["durability"] == "transient_local"
        assert "MSG:" not in reader.topics["/a"].schema and "string data" in reader.topics["/a"].schema
        messages = list(reader.messages())
    assert [m.log_time_ns for m in messages] == [T0 + i * 1_000_000 for i in range(300)]
    assert [m.publish_time_ns for m in messages] == [T0 + i for i in range(300)]
    assert all(m.type == "std_msgs/msg/String" for m in messages)
    decoded = [deserialize_message(m.data, String).data[:5] for m in messages]
    assert decoded == [f"{i:05d}" for i in range(300)]


def test_reader_filters_topics_and_times_and_reads_single_files(tmp_path):
    bag = make_bag(tmp_path / "bag")
    only_b = list(read_messages(bag, topics=["/b"]))
    assert {m.topic for m in only_b} == {"/b"} and len(only_b) == 34
    with BagReader(bag) as reader:
        window = list(reader.messages(start_ns=T0 + 10_000_000, stop_ns=T0 + 20_000_000))
    assert [m.log_time_ns for m in window] == [T0 + i * 1_000_000 for i in range(10, 20)]
    with BagReader(bag / "bag_0.mcap") as reader:
        assert len(list(reader)) == 100
    with pytest.raises(FileNotFoundError):
        BagReader(tmp_path / "missing")


def _msgs(times_ms):
    return [BagMessage("/t", "std_msgs/msg/String", b"", T0 + int(t * 1e6), 0) for t in times_ms]


def test_replay_reproduces_the_recorded_spacing():
    stamps = []
    start = time.monotonic()
    n = replay(_msgs([0, 100, 150, 300]), lambda m: stamps.append(time.monotonic() - start))
    assert n == 4
    for got, want in zip(stamps, [0.0, 0.1, 0.15, 0.3]):
        assert got == pytest.approx(want, abs=0.03)


def test_replay_rate_and_stop():
    start = time.monotonic()
    assert replay(_msgs([0, 200, 400]), lambda m: None, rate=4.0) == 3
    assert time.monotonic() - start == pytest.approx(0.1, abs=0.05)

    assert replay(_msgs([0, 10_000, 20_000]), lambda m: None, rate=float("inf")) == 3

    stop = threading.Event()
    threading.Timer(0.1, stop.set).start()
    start = time.monotonic()
    assert replay(_msgs([0, 5_000]), lambda m: None, stop=stop) == 1  # interrupted while waiting
    assert time.monotonic() - start < 1.0
    with pytest.raises(ValueError):
        replay([], lambda m: None, rate=0)


def test_replay_with_a_fake_clock_does_not_sleep_for_real():
    now = [0.0]
    slept = []

    def sleep(dt):
        slept.append(round(dt, 6))
        now[0] += dt

    published = []
    replay(_msgs([0, 1000, 3000]), lambda m: published.append(now[0]), rate=2.0, clock=lambda: now[0], sleep=sleep)
    assert slept == [0.5, 1.0]
    assert published == [0.0, 0.5, 1.5]
