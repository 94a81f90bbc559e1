"""MCAP / rosbag2 I/O (pure Python, no rclpy): schemas, QoS, crash-safe writer, reader, replay."""

from .qos import dump_qos_profiles, parse_qos_profiles, playback_qos_profile, qos_profile
from .reader import BagMessage, BagReader, TopicInfo, read_messages, replay
from .schema import SchemaNotFoundError, schema_text, type_description_hash
from .writer import BagWriteError, BagWriter

__all__ = [
    "BagMessage",
    "BagReader",
    "BagWriteError",
    "BagWriter",
    "SchemaNotFoundError",
    "TopicInfo",
    "dump_qos_profiles",
    "parse_qos_profiles",
    "playback_qos_profile",
    "qos_profile",
    "read_messages",
    "replay",
    "schema_text",
    "type_description_hash",
]
