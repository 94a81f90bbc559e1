"""Reading the committed sample bags with ``rosbags`` only (independent of this project's bag code)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "bags" / "samples"
BAGS = {"pid_demo": ("pid", 0.5), "pd_demo": ("pd", 0.8)}
PARAMS_FILE = SAMPLES / "params.yaml"
REGENERATE = "re-record the sample bags as bags/samples/README.md says"


@dataclass
class Recorded:
    """One decoded message: topic, type, log time [ns] and the rosbags message object."""

    topic: str
    msgtype: str
    log_time_ns: int
    msg: object


@dataclass
class SampleBag:
    path: Path
    connections: list
    messages: list[Recorded] = field(default_factory=list)
    metadata_count: int = 0

    def on(self, topic: str) -> list[Recorded]:
        return [m for m in self.messages if m.topic == topic]

    def counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for m in self.messages:
            counts[m.topic] = counts.get(m.topic, 0) + 1
        return counts


def read_sample(name: str) -> SampleBag:
    """Every message of ``bags/samples/<name>``, deserialised with types built from the bag's own schemas."""
    path = SAMPLES / name
    typestore = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        bag = SampleBag(path=path, connections=list(reader.connections), metadata_count=reader.message_count)
        for connection in bag.connections:
            assert connection.msgdef.data, f"{name}: no ros2msg schema stored for {connection.topic}"
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        for connection, timestamp, raw in reader.messages():
            bag.messages.append(Recorded(connection.topic, connection.msgtype, timestamp,
                                         typestore.deserialize_cdr(raw, connection.msgtype)))
    return bag


def stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def same_float(a: float, b: float, tol: float = 1e-9) -> bool:
    """Equal within ``tol`` (NaN equals NaN)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol
