"""Loopback-only DDS environment for every process the project starts.

No rclpy import here: this module is used by the CLI launcher, the tests and the node
entry points before rclpy is loaded, so that DDS never leaves the loopback interface.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, MutableMapping

DISCOVERY_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
DOMAIN_VARIABLE = "ROS_DOMAIN_ID"
LOCALHOST = "LOCALHOST"
# Fast DDS on loopback: domains above 101 map to ports in the ephemeral range (or beyond 65535 past 232).
MAX_DOMAIN_ID = 101

# The bootstrapper re-executes the interpreter with LD_LIBRARY_PATH set and marks it; a
# child that inherits the marker without the library path fails to import rclpy.
_BOOTSTRAP_MARKER = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"


def ensure_localhost(environ: MutableMapping[str, str] | None = None) -> None:
    """Default the discovery range to LOCALHOST (in place) unless the user chose one.

    Called by every entry point before ``rclpy.init()``.
    """
    env = os.environ if environ is None else environ
    if not env.get(DISCOVERY_VARIABLE):
        env[DISCOVERY_VARIABLE] = LOCALHOST


class RosEnvironmentError(ValueError):
    """An environment variable the ROS entry points read is unusable (the message is one line)."""


def check_domain_id(value: object, source: str = DOMAIN_VARIABLE) -> int:
    """``value`` as a domain id in [0, MAX_DOMAIN_ID]; :class:`RosEnvironmentError` otherwise."""
    text = str(value).strip()
    try:
        domain_id = int(text)
    except ValueError:
        domain_id = None
    if domain_id is None or not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise RosEnvironmentError(f"{source}={str(value)[:40]!r}: must be an integer in [0, {MAX_DOMAIN_ID}] "
                                  "(LOCALHOST discovery)")
    return domain_id


def environment_domain_id(environ: Mapping[str, str] | None = None) -> int | None:
    """The exported ROS_DOMAIN_ID, validated (``None`` when unset or empty).

    Every entry point (the nodes' ``main`` and the CLI commands that start nodes) calls this
    before rclpy reads the variable, so that a bad value is one line and exit 2, not a
    traceback from rcl or Fast DDS.
    """
    env = os.environ if environ is None else environ
    value = env.get(DOMAIN_VARIABLE, "")
    return None if not value.strip() else check_domain_id(value)


def child_environment(
    domain_id: int,
    log_dir: str | None = None,
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """Environment for a child process: LOCALHOST discovery, its own domain and log dir.

    The bootstrap marker is dropped so the child re-runs the bootstrapper and builds its
    own ``LD_LIBRARY_PATH`` (passing "both or neither", see the ROS-on-pip notes).
    """
    check_domain_id(domain_id)
    env = dict(os.environ if base is None else base)
    env.pop(_BOOTSTRAP_MARKER, None)
    env[DISCOVERY_VARIABLE] = LOCALHOST
    env[DOMAIN_VARIABLE] = str(domain_id)
    env["ROS_LOG_DIR"] = log_dir or tempfile.mkdtemp(prefix="cdpr_ros_log_")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env
