"""Loopback-only DDS environment for every process the project starts, and its outside inputs.

No rclpy import here: this module is used by the CLI launcher, the tests and the node
entry points before rclpy is loaded, so that DDS never leaves the loopback interface, and so
that what comes from outside (``ROS_DOMAIN_ID``, ``--params-file`` files) is checked before rcl
reads it: a one-line :class:`InputError` (exit 2) instead of a traceback from rcl or Fast DDS.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, MutableMapping, Sequence
from pathlib import Path
from typing import Any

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


MAX_PARAMS_FILE_BYTES = 1 << 20  # 1 MiB; config/params.yaml is 2 KB
PARAMETERS_KEY = "ros__parameters"


class InputError(ValueError):
    """Input from outside (a file, an option, the environment) is unusable; the message is one line."""


class RosEnvironmentError(InputError):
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


# ------------------------------------------------------------------------------------ files
def read_text_file(path: str | Path, what: str, max_bytes: int, error: type[Exception] = InputError) -> str:
    """A small UTF-8 text file from outside: at most ``max_bytes`` read, no NUL byte; else ``error``
    with a one-line message (also for I/O errors)."""
    path = Path(path)
    try:
        with path.open("rb") as stream:
            data = stream.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{path}: {what} larger than {max_bytes // 1024} KiB")
    if b"\0" in data:
        raise error(f"{path}: not a text file ({what} expected, found a NUL byte at offset {data.index(0)})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text ({what} expected, bad byte at offset {exc.start})") from None


def load_yaml_text(text: str, source: str, error: type[Exception] = InputError) -> Any:
    """``yaml.safe_load`` with a one-line ``error`` naming ``source:line:column``."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark is not None else source
        problem = " ".join(str(part) for part in (exc.context, exc.problem) if part)
        raise error(f"{where}: invalid YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise error(f"{source}: invalid YAML: {' '.join(str(exc).split())[:200]}") from None
    except RecursionError:
        raise error(f"{source}: invalid YAML: nested too deeply") from None


def load_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """A ROS 2 params file checked for what rcl would choke on: ``{node: {parameter: value}}``.

    Node keys are the sections' full names (``/cdpr/plant``, ``/**``; nested namespace mappings
    are joined), parameter names are dotted for nested mappings. The values' types are left to
    the node's declarations (rcl and PyYAML type some literals differently). Raises
    :class:`InputError` (one line) for a missing, binary, oversized or malformed file.
    """
    source = str(path)
    data = load_yaml_text(read_text_file(path, "ROS params file", MAX_PARAMS_FILE_BYTES), source)
    if not isinstance(data, Mapping) or not data:
        raise InputError(f"{source}: not a ROS params file: expected a mapping of node names to "
                         f"{{{PARAMETERS_KEY}: {{...}}}}, got {type(data).__name__}")
    sections: dict[str, dict[str, Any]] = {}

    def walk(mapping: Mapping, namespace: str, depth: int) -> None:
        for key, value in mapping.items():
            if not isinstance(key, str) or not key:
                raise InputError(f"{source}: not a ROS params file: node name {key!r} under {namespace or '/'!r}")
            if key == PARAMETERS_KEY:
                if not isinstance(value, Mapping):
                    raise InputError(f"{source}: {namespace}: {PARAMETERS_KEY} must be a mapping of parameters, "
                                     f"got {type(value).__name__}")
                sections.setdefault(namespace or "/", {}).update(_parameters(value, source, namespace))
            elif isinstance(value, Mapping) and depth < 16:
                walk(value, f"{namespace}/{key.strip('/')}" if namespace else "/" + key.strip("/"), depth + 1)
            else:
                raise InputError(f"{source}: not a ROS params file: {key!r} under {namespace or '/'!r} is neither "
                                 f"a node nor a namespace (expected a mapping with {PARAMETERS_KEY})")

    walk(data, "", 0)
    return sections


def _parameters(mapping: Mapping, source: str, node: str, prefix: str = "") -> dict[str, Any]:
    values: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            values.update(_parameters(value, source, node, name + "."))
        elif isinstance(value, (list, tuple)) and any(isinstance(v, (list, tuple, Mapping)) for v in value):
            raise InputError(f"{source}: {node}: parameter {name!r}: a list of lists or mappings is not a "
                             "parameter value")
        elif value is None:
            raise InputError(f"{source}: {node}: parameter {name!r} has no value")
        else:
            values[name] = value
    return values


def ros_arguments(argv: Sequence[str]) -> list[str]:
    """The tokens inside ``--ros-args`` sections (each ends at ``--`` or the end)."""
    tokens, inside = [], False
    for token in argv:
        if token == "--ros-args":
            inside = True
        elif token == "--" and inside:
            inside = False
        elif inside:
            tokens.append(token)
    return tokens


def params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` arguments of a command line, in order."""
    tokens = ros_arguments(argv)
    return [tokens[i + 1] for i, token in enumerate(tokens[:-1]) if token == "--params-file"]
