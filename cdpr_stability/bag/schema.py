"""ros2msg schema text and type description hashes for message types (no rclpy).

The MCAP ``ros2`` profile stores, per schema, the root ``.msg`` text followed by each
(transitive, deduplicated) dependency as::

    ================================================================================
    MSG: pkg/Type
    <text of pkg/msg/Type.msg>

``.msg`` files are read from the ament prefixes (``<prefix>/share/<pkg>/msg/<Type>.msg``),
taken from ``AMENT_PREFIX_PATH`` or, when it is unset, ``sys.prefix`` (with ROS from pip
wheels the venv is the ament prefix). The RIHS01 type description hash is read from the
``<Type>.json`` type description that rosidl installs next to the ``.msg`` file.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path

__all__ = [
    "BUILTIN_TYPES",
    "SchemaNotFoundError",
    "ament_prefixes",
    "find_msg_file",
    "message_dependencies",
    "normalize_type_name",
    "schema_text",
    "type_description_hash",
]

SEPARATOR = "=" * 80

BUILTIN_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
        # ROS 1 builtins occasionally seen in old definitions
        "time",
        "duration",
    }
)

_NAME_PART = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
# type token: base type, optional string bound (string<=N), optional array suffix ([], [N], [<=N])
_TYPE_TOKEN = re.compile(r"^(?P<base>[A-Za-z][A-Za-z0-9_/]*)(?:<=\d+)?(?:\[(?:<=)?\d*\])?$")


class SchemaNotFoundError(LookupError):
    """The ``.msg`` file of a type (or of one of its dependencies) is not in any ament prefix."""


def ament_prefixes(environ: dict[str, str] | None = None) -> tuple[Path, ...]:
    """Ament prefixes to search: ``AMENT_PREFIX_PATH`` entries, then ``sys.prefix``."""
    env = os.environ if environ is None else environ
    prefixes = [Path(p) for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if Path(sys.prefix) not in prefixes:
        prefixes.append(Path(sys.prefix))
    return tuple(prefixes)


def normalize_type_name(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> ``("pkg", "Type")``."""
    parts = type_name.strip().split("/")
    if len(parts) == 3 and parts[1] == "msg":
        parts = [parts[0], parts[2]]
    if len(parts) != 2 or not all(_NAME_PART.match(p) for p in parts):
        raise ValueError(f"not a message type name (expected pkg/msg/Type or pkg/Type): {type_name!r}")
    return parts[0], parts[1]


def find_msg_file(type_name: str, prefixes: Sequence[Path | str] | None = None, suffix: str = ".msg") -> Path:
    """Path of ``<prefix>/share/<pkg>/msg/<Type><suffix>`` in the first prefix that has it."""
    pkg, name = normalize_type_name(type_name)
    search = ament_prefixes() if prefixes is None else tuple(Path(p) for p in prefixes)
    for prefix in search:
        candidate = Path(prefix) / "share" / pkg / "msg" / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    raise SchemaNotFoundError(
        f"{pkg}/msg/{name}{suffix} not found in ament prefixes {[str(p) for p in search]}"
    )


def _strip_comment(line: str) -> str:
    """Remove a ``#`` comment, keeping ``#`` inside quoted string constants."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line


def message_dependencies(text: str, package: str) -> list[str]:
    """Direct non-builtin field types of a ``.msg`` text, as ``pkg/Type``, in field order.

    Handles comments, constants (``TYPE NAME=VALUE``), default values, bounded strings
    (``string<=N``), arrays (``T[]``, ``T[N]``, ``T[<=N]``) and same-package short names.
    """
    deps: list[str] = []
    for raw in text.splitlines():
        line = _strip_comment(raw).strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2:
            raise ValueError(f"cannot parse .msg line {raw!r}")
        type_token = tokens[0]
        match = _TYPE_TOKEN.match(type_token)
        if not match:
            raise ValueError(f"cannot parse field type {type_token!r} in line {raw!r}")
        base = match.group("base")
        if base in BUILTIN_TYPES:
            continue
        if "/" in base:
            dep_pkg, dep_name = normalize_type_name(base)
        elif base == "Header" and package != "std_msgs":
            dep_pkg, dep_name = "std_msgs", "Header"
        else:
            dep_pkg, dep_name = package, base
        dep = f"{dep_pkg}/{dep_name}"
        if dep not in deps:
            deps.append(dep)
    return deps


@lru_cache(maxsize=256)
def _schema_text_cached(type_name: str, prefixes: tuple[Path, ...]) -> str:
    pkg, name = normalize_type_name(type_name)
    root_text = find_msg_file(type_name, prefixes).read_text(encoding="utf-8")
    sections: list[str] = [root_text]
    seen = {f"{pkg}/{name}"}
    # depth-first, in field order
    stack = list(reversed(message_dependencies(root_text, pkg)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        dep_pkg, _ = normalize_type_name(dep)
        dep_text = find_msg_file(dep, prefixes).read_text(encoding="utf-8")
        sections.append(f"{SEPARATOR}\nMSG: {dep}\n{dep_text}")
        stack.extend(reversed([d for d in message_dependencies(dep_text, dep_pkg) if d not in seen]))
    return "".join(s if s.endswith("\n") else s + "\n" for s in sections)


def schema_text(type_name: str, prefixes: Iterable[Path | str] | None = None) -> str:
    """The ros2msg schema text of ``type_name`` (root ``.msg`` text plus its dependencies)."""
    search = ament_prefixes() if prefixes is None else tuple(Path(p) for p in prefixes)
    return _schema_text_cached(type_name, search)


def type_description_hash(type_name: str, prefixes: Iterable[Path | str] | None = None) -> str:
    """RIHS01 hash of ``type_name`` from rosidl's ``<Type>.json``; ``""`` if not available."""
    pkg, name = normalize_type_name(type_name)
    full = f"{pkg}/msg/{name}"
    search = ament_prefixes() if prefixes is None else tuple(Path(p) for p in prefixes)
    try:
        path = find_msg_file(type_name, search, suffix=".json")
        data = json.loads(path.read_text(encoding="utf-8"))
    except (SchemaNotFoundError, OSError, ValueError):
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""
