"""QoS profiles as rosbag2 (metadata version 9) serialises them (no rclpy).

A profile is a plain dict::

    {"history": "keep_last", "depth": 10, "reliability": "reliable",
     "durability": "volatile", "deadline": {"sec": 0, "nsec": 0},
     "lifespan": {...}, "liveliness": "automatic",
     "liveliness_lease_duration": {...}, "avoid_ros_namespace_conventions": False}

``metadata.yaml`` (version 9) holds the list of profiles as a YAML sequence; the MCAP
channel metadata ``offered_qos_profiles`` holds the same list dumped to a YAML string
(rosbag2's ``serialize_rclcpp_qos_vector``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import yaml

__all__ = ["QosDict", "dump_qos_profiles", "parse_qos_profiles", "playback_qos_profile", "qos_profile", "time_dict"]

QosDict = dict[str, Any]

_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"}
_KEYS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)


def time_dict(nanoseconds: int) -> dict[str, int]:
    """``{"sec", "nsec"}`` of a duration in nanoseconds (rmw_time_t layout)."""
    ns = max(0, int(nanoseconds))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _policy(value: Any, names: Mapping[int, str]) -> str:
    if isinstance(value, str):
        return value.lower()
    if hasattr(value, "value"):  # an enum (e.g. rclpy's QoS*Policy)
        value = value.value
    return names.get(int(value), "unknown")


def qos_profile(
    *,
    history: Any = "keep_last",
    depth: int = 10,
    reliability: Any = "reliable",
    durability: Any = "volatile",
    deadline_ns: int = 0,
    lifespan_ns: int = 0,
    liveliness: Any = "automatic",
    liveliness_lease_duration_ns: int = 0,
    avoid_ros_namespace_conventions: bool = False,
) -> QosDict:
    """One profile dict; policies may be names, rmw integers or enums with ``.value``."""
    return {
        "history": _policy(history, _HISTORY),
        "depth": int(depth),
        "reliability": _policy(reliability, _RELIABILITY),
        "durability": _policy(durability, _DURABILITY),
        "deadline": time_dict(deadline_ns),
        "lifespan": time_dict(lifespan_ns),
        "liveliness": _policy(liveliness, _LIVELINESS),
        "liveliness_lease_duration": time_dict(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def _normalize(profile: Mapping[str, Any]) -> QosDict:
    missing = [k for k in _KEYS if k not in profile]
    if missing:
        raise ValueError(f"QoS profile lacks {missing}: {dict(profile)!r}")

    def _time(value: Mapping[str, Any]) -> dict[str, int]:
        return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}

    return {
        "history": _policy(profile["history"], _HISTORY),
        "depth": int(profile["depth"]),
        "reliability": _policy(profile["reliability"], _RELIABILITY),
        "durability": _policy(profile["durability"], _DURABILITY),
        "deadline": _time(profile["deadline"]),
        "lifespan": _time(profile["lifespan"]),
        "liveliness": _policy(profile["liveliness"], _LIVELINESS),
        "liveliness_lease_duration": _time(profile["liveliness_lease_duration"]),
        "avoid_ros_namespace_conventions": bool(profile["avoid_ros_namespace_conventions"]),
    }


def parse_qos_profiles(profiles: str | Sequence[Mapping[str, Any]] | None) -> list[QosDict]:
    """A YAML string (as in MCAP channel metadata) or a list of dicts -> normalised list."""
    if profiles is None:
        return []
    if isinstance(profiles, str):
        if not profiles.strip():
            return []
        loaded = yaml.safe_load(profiles)
        if loaded is None:
            return []
        if not isinstance(loaded, list):
            raise ValueError(f"offered_qos_profiles YAML is not a list: {profiles!r}")
        profiles = loaded
    return [_normalize(p) for p in profiles]


def dump_qos_profiles(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The YAML string rosbag2 stores in the MCAP channel metadata (``""`` for none)."""
    items = parse_qos_profiles(list(profiles))
    if not items:
        return ""
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False)


def playback_qos_profile(profiles: str | Sequence[Mapping[str, Any]] | None, depth: int = 10) -> QosDict:
    """The profile a replay publisher should offer (rosbag2's ``adapt_offer_to_recorded_offers``).

    If every recorded publisher offered the same compatibility-relevant policies
    (reliability, durability, deadline, liveliness, lease duration), offer that profile
    with ``keep_last(depth)`` history; otherwise (or with no record) the default profile
    (reliable, volatile, keep_last 10). Latched topics thus replay latched.
    """
    items = parse_qos_profiles(profiles)
    if not items:
        return qos_profile(depth=depth)
    keys = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")
    first = items[0]
    if all(all(p[k] == first[k] for k in keys) for p in items[1:]):
        out = dict(first)
        out["history"], out["depth"] = "keep_last", int(depth)
        return out
    return qos_profile(depth=depth)
