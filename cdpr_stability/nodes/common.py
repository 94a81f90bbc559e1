"""What every node of the suite shares: the main() of ros2/examples, descriptors, QoS."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

from cdpr_stability.rosenv import ensure_localhost

WORKSPACE_FRAME = "cdpr_base"


def wants_help(argv: Sequence[str]) -> bool:
    """True if ``--help``/``-h`` is given before any ``--ros-args`` section."""
    user_args = list(argv[1:])
    if "--ros-args" in user_args:
        user_args = user_args[: user_args.index("--ros-args")]
    return "-h" in user_args or "--help" in user_args


def run_node(make_node: Callable[[], object], usage: str, argv: Sequence[str] | None = None) -> int:
    """``rclpy.init()``, spin, clean exit on Ctrl-C or external shutdown (exit code 0).

    ``usage`` is printed for ``--help``. The discovery range defaults to LOCALHOST before
    rclpy reads it, so a node started by hand never talks beyond loopback.
    """
    argv = sys.argv if argv is None else list(argv)
    if wants_help(argv):
        print(usage)
        return 0
    ensure_localhost()
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=argv)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # SIGTERM invalidates the context while a callback is publishing: that is a clean stop.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
