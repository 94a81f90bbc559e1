"""Loopback-only DDS environment for every process the project starts.

No rclpy import here: this module is used by the CLI launcher, the tests and the node
entry points before rclpy is loaded, so that DDS never leaves the loopback interface.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, MutableMapping

DISCOVERY_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
LOCALHOST = "LOCALHOST"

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


def child_environment(
    domain_id: int,
    log_dir: str | None = None,
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """Environment for a child process: LOCALHOST discovery, its own domain and log dir.

    The bootstrap marker is dropped so the child re-runs the bootstrapper and builds its
    own ``LD_LIBRARY_PATH`` (passing "both or neither", see the ROS-on-pip notes).
    """
    if not 0 <= domain_id <= 101:
        raise ValueError(f"ROS_DOMAIN_ID must be in [0, 101] for LOCALHOST discovery, got {domain_id}")
    env = dict(os.environ if base is None else base)
    env.pop(_BOOTSTRAP_MARKER, None)
    env[DISCOVERY_VARIABLE] = LOCALHOST
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_LOG_DIR"] = log_dir or tempfile.mkdtemp(prefix="cdpr_ros_log_")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env
