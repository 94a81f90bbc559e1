"""What every node of the suite shares: its main() (init, spin, clean exit), input checks, frames.

:func:`run_node` is the whole life of a node process. What comes from outside is checked first
and refused in one line on stderr naming the node (exit 2, no traceback): ``ROS_DOMAIN_ID``,
every ``--params-file`` (missing, binary, oversized, not a params file, malformed YAML), then the
node's own declarations (a string where a double is declared, a value out of its range, a
parameter the node does not have, a value the node refuses). A failure the node declares as such
(e.g. the recorder's disk errors) is one line and exit 1. The first SIGINT / SIGTERM / external
shutdown stops the node cleanly (exit 0); further SIGINTs during the clean-up (a terminal Ctrl-C
under ``ros2 launch`` delivers two) are ignored, so the clean-up runs to its end.
"""

from __future__ import annotations

import os
import re
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cdpr_stability.rosenv import (DISCOVERY_VARIABLE, PARAMETERS_KEY, InputError, ensure_localhost,
                                   environment_domain_id, load_params_file, params_files, ros_arguments)

WORKSPACE_FRAME = "cdpr_base"
EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
# ``python -m cdpr_stability.nodes.X --check-parameters --ros-args ...``: build the node with its
# parameters, report what is wrong, exit (0 or 2) without spinning; `cdpr-stability up` runs this
# for every node before starting any.
CHECK_OPTION = "--check-parameters"

_checking = False
_inputs: dict[str, Any] = {}  # what run_node read: argv, params files, node name


def refuse_unknown_parameters(node) -> None:
    """Raise :class:`InputError` now if a parameter given for ``node`` is not declared by it; for a node
    whose constructor goes on to create files (run_node checks again, after the constructor)."""
    if _inputs:
        _check_overrides(node, _inputs["name"], _inputs["argv"], _inputs["files"], quiet=True)


def checking_parameters() -> bool:
    """True while :func:`run_node` builds a node only to check its parameters (no files, no output)."""
    return _checking


def user_arguments(argv: Sequence[str]) -> list[str]:
    """The arguments before any ``--ros-args`` section."""
    user_args = list(argv[1:])
    return user_args[: user_args.index("--ros-args")] if "--ros-args" in user_args else user_args


def wants_help(argv: Sequence[str]) -> bool:
    """True if ``--help``/``-h`` is given before any ``--ros-args`` section."""
    user_args = user_arguments(argv)
    return "-h" in user_args or "--help" in user_args


def say(name: str, message: str) -> None:
    """One line on stderr, prefixed with the node's name."""
    print(f"{name}: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def run_node(make_node: Callable[[], Any], usage: str, argv: Sequence[str] | None = None, *,
             name: str | None = None, spin: Callable[[Any], None] | None = None,
             finish: Callable[[Any, int], int] | None = None,
             failures: tuple[type[BaseException], ...] = ()) -> int:
    """``rclpy.init()``, build the node, spin, clean up; returns the exit code (see the module doc).

    ``usage`` is printed for ``--help``. ``spin(node)`` replaces ``rclpy.spin``; ``finish(node, code)``
    runs first in the clean-up (SIGINT ignored) and returns the final code; exceptions of type
    ``failures`` are exit 1 with their message. The discovery range defaults to LOCALHOST before
    rclpy reads it, so a node started by hand never talks beyond loopback.
    """
    global _checking
    argv = sys.argv if argv is None else list(argv)
    name = name or Path(argv[0]).stem if argv else "node"
    if wants_help(argv):
        print(usage)
        return EXIT_OK
    _checking = CHECK_OPTION in user_arguments(argv)
    ensure_localhost()
    if _checking:
        os.environ[DISCOVERY_VARIABLE] = "OFF"  # a check talks to nobody
    try:
        environment_domain_id()
        files = {path: load_params_file(path) for path in params_files(argv)}
        _inputs.update(argv=argv, files=files, name=name)
    except InputError as error:
        say(name, error)
        return EXIT_BAD_INPUT
    interrupts = _count_interrupts()
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    try:
        rclpy.init(args=argv + ["--ros-args", "--log-level", "fatal"] if _checking else argv)
    except RCLError as error:
        say(name, _rcl_message(error))
        return EXIT_BAD_INPUT
    node, code, building = None, EXIT_OK, True
    try:
        node = make_node()
        _check_overrides(node, name, argv, files)
        building = False
        if not _checking and not interrupts:   # a Ctrl-C before rclpy's handler took over: already stopped
            (spin or rclpy.spin)(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exit_:
        code = exit_.code if isinstance(exit_.code, int) else EXIT_FAILURE
    except (ParameterException, ValueError) as error:
        if not _stopped(rclpy, interrupts):
            say(name, error if isinstance(error, InputError) else _parameter_message(error, argv))
            # while building the node it is its input; once running, a failure of the node itself
            code = EXIT_BAD_INPUT if building else EXIT_FAILURE
    except failures as error:
        code = EXIT_FAILURE
        if node is None or finish is None:
            say(name, error)
    except RCLError:
        # SIGTERM invalidates the context while a callback is publishing: that is a clean stop.
        if not _stopped(rclpy, interrupts):
            raise
    finally:
        _ignore_sigint()  # a second Ctrl-C must not cut the clean-up short
        try:
            if node is not None and finish is not None and not _checking:
                code = finish(node, code)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            # rclpy's shutdown puts the previous handler back, the interpreter's exit the default one
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


# ------------------------------------------------------------------------------ signals
def _count_interrupts() -> list[int]:
    """A SIGINT handler that only counts (installed before rclpy's, which chains to it): the first
    SIGINT stops the node through rclpy's shutdown, none raises KeyboardInterrupt in the clean-up."""
    received: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, _frame: received.append(signum))
    return received


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, lambda _signum, _frame: None)


def _stopped(rclpy, interrupts: list[int]) -> bool:
    """True if the node was asked to stop (a signal, an external shutdown) while the error happened."""
    return bool(interrupts) or not rclpy.ok()


# ------------------------------------------------------------------------- input errors
_RCL_LOCATION = re.compile(r",? at (/\S+|\S+\.c):\d+")


def _rcl_message(error: BaseException) -> str:
    """An rcl error as one line without the C source locations."""
    text = " ".join(_RCL_LOCATION.sub("", str(error)).split())
    return text.replace("failed to initialize rcl: ", "")


_TYPE_ERROR = re.compile(r"Trying to set parameter '(?P<name>[^']*)' to '(?P<value>.*)' of type '(?P<got>\w+)', "
                         r"expecting type '(?:Type\.)?(?P<want>\w+)'")
_VALUE_ERROR = re.compile(r"Invalid parameter value \((?P<value>.*)\) for parameter\. Reason: (?P<reason>.*): "
                          r"(?P<name>[^:]*)$", re.S)


def _parameter_message(error: BaseException, argv: Sequence[str]) -> str:
    """A parameter error as ``parameter 'x': what is wrong (where it came from)``."""
    text = " ".join(str(error).split())
    origin = ", ".join(params_files(argv)) or "the command line"
    match = _TYPE_ERROR.search(text)
    if match:
        value = match["value"] if len(match["value"]) <= 40 else match["value"][:37] + "..."
        return (f"invalid parameter {match['name']!r}: expected a {match['want'].lower()}, got "
                f"{match['got'].lower()} {value!r} (from {origin})")
    match = _VALUE_ERROR.search(text)
    if match:
        return f"invalid parameter {match['name']!r}: {match['value']} refused: {match['reason']} (from {origin})"
    if text.startswith("parameter "):  # a node's own check, "parameter x must be ..."
        return f"invalid {text} (from {origin})"
    return f"invalid parameter: {text} (from {origin})" if "parameter" in text.lower() else text


_IMPLICIT = {"use_sim_time", "start_type_description_service"}  # every rclpy node has them


def _check_overrides(node, name: str, argv: Sequence[str], files: dict[str, dict[str, dict[str, Any]]], *,
                     quiet: bool = False) -> None:
    """Refuse a parameter given for this node that it does not declare (rclpy ignores it silently).

    A parameter of a wildcard section (``/**``) may be meant for another node: reported, not refused.
    """
    declared = set(node._parameters)  # noqa: SLF001 - rclpy has no public "is declared" for all names
    unknown = sorted(set(node._parameter_overrides) - declared)  # noqa: SLF001
    if not unknown:
        return
    fqn = node.get_fully_qualified_name()
    specific = {p for p in _command_line_parameters(argv)}
    for sections in files.values():
        for key, values in sections.items():
            if "*" not in key and key.rstrip("/") == fqn:
                specific |= set(values)
    refused = [p for p in unknown if p in specific]
    if refused:
        raise InputError(f"unknown parameter{'s' if len(refused) > 1 else ''} {', '.join(map(repr, refused))} "
                         f"(from {', '.join(files) or 'the command line'}); this node has: "
                         f"{', '.join(sorted(declared - _IMPLICIT))}")
    for parameter in [] if quiet else unknown:
        say(name, f"ignoring parameter {parameter!r} of a wildcard section: not a parameter of {fqn}")


def _command_line_parameters(argv: Sequence[str]) -> set[str]:
    tokens = ros_arguments(argv)
    names = set()
    for i, token in enumerate(tokens[:-1]):
        if token in ("-p", "--param") and ":=" in tokens[i + 1]:
            names.add(tokens[i + 1].split(":=", 1)[0].rsplit(":", 1)[-1])
    return names


__all__ = ["CHECK_OPTION", "EXIT_BAD_INPUT", "EXIT_FAILURE", "EXIT_OK", "PARAMETERS_KEY", "WORKSPACE_FRAME",
           "checking_parameters", "refuse_unknown_parameters", "run_node", "say", "user_arguments", "wants_help"]
