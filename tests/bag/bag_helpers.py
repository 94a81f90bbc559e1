"""Shared helpers of the bag tests: an independent reader (rosbags) and subprocess plumbing."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def read_with_rosbags(bag_dir: Path):
    """(connections, [(topic, msgtype, log_time, decoded message)]) read by rosbags only.

    Types are registered from the schemas stored in the bag, so this also checks that
    our ros2msg schema text is complete.
    """
    typestore = get_typestore(Stores.EMPTY)
    out = []
    with Reader(bag_dir) as reader:
        connections = list(reader.connections)
        for conn in connections:
            assert conn.msgdef.data, f"no schema stored for {conn.topic}"
            typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, timestamp, raw in reader.messages():
            out.append((conn.topic, conn.msgtype, timestamp, typestore.deserialize_cdr(raw, conn.msgtype)))
        meta = SimpleNamespace(
            message_count=reader.message_count, ros_distro=reader.ros_distro, duration=reader.duration
        )
    return connections, out, meta


def python_env(ros_env: dict[str, str]) -> dict[str, str]:
    """The test's loopback ROS env, with this checkout first on the import path."""
    env = dict(ros_env)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def run_python(args, env, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *map(str, args)], env=env, cwd=str(REPO), **kwargs)
