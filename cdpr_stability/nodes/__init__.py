"""Thin rclpy adapters: plant, monitor, recorder, scenario_player, replay (each ``main()`` is run_node).

A Ctrl-C that reaches a node program while it is still importing its modules (rclpy, numpy: a second or
so, e.g. ``cdpr-stability up --duration 1``) ends it quietly with exit 0, as it would once spinning;
:func:`cdpr_stability.nodes.common.run_node` installs the running node's handling when it starts.
"""

import os
import signal
import sys
import threading

_NODE_PROGRAMS = {"plant", "monitor", "recorder", "scenario_player", "replay"}


def _started_as_a_node_program() -> bool:
    """``python -m cdpr_stability.nodes.X`` (argv[0] is '-m' while its package is imported) or a node's
    console script / ros2 run wrapper (argv[0] named after the node)."""
    first = sys.argv[0] if sys.argv else ""
    return first == "-m" or os.path.basename(first) in _NODE_PROGRAMS


def _exit_quietly(_signum, _frame) -> None:
    # os._exit, not SystemExit: an exception raised by the handler inside an import can be re-raised as
    # another one by the machinery it interrupts (a class body's __set_name__ wraps it in RuntimeError: a
    # traceback and exit 1, seen in CI); before run_node nothing is open that would need cleaning up
    os._exit(0)


if (_started_as_a_node_program() and threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
    signal.signal(signal.SIGINT, _exit_quietly)
