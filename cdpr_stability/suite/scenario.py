"""Reference scenarios: a YAML list of segments sampled into timed reference requests (no rclpy).

Format (times in *scenario* seconds, i.e. simulated seconds of the plant; the player divides
them by the plant's ``time_scale`` to get wall-clock times)::

    name: demo                 # optional
    rate_hz: 5.0               # samples per scenario second (default 5)
    frame: cdpr_base           # default frame of the requests
    segments:
      - hold: {duration: 5}                                  # wait: no request, the reference stays
      - step: {to: [0.05, 0.0], hold: 10}                    # request `to` at t, t+1/rate, ... < t+hold
      - ramp: {from: [0.05, 0.0], to: [0.1, 0.0], duration: 10}   # `from` defaults to the last point
      - circle: {center: [0, 0], radius: 0.06, period: 20, duration: 20, phase_deg: 0}
      - step: {to: [.nan, 0.0]}                              # hold 0: a single request
      - step: {to: [0.05, 0.0], frame: world}                # deliberately wrong frame
      - step: {to: [0.05, 0.0], stale: true}                 # stamped in the past

Every point-producing segment (``step``, ``ramp``, ``circle``) accepts ``frame`` and ``stale``
(and an optional ``label``). Coordinates may be numbers, ``.nan``/``.inf`` or the strings
``"nan"``, ``"inf"``, ``"-inf"``. A segment with ``hold``/``duration`` 0 yields exactly one
sample. A malformed scenario raises :class:`ScenarioError` naming the offending segment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

DEFAULT_FRAME = "cdpr_base"
DEFAULT_RATE_HZ = 5.0
SEGMENT_KINDS = ("hold", "step", "ramp", "circle")

_COMMON_POINT_KEYS = {"frame", "stale", "label"}
_KEYS = {
    "hold": ({"duration"}, {"label"}),
    "step": ({"to"}, {"hold"} | _COMMON_POINT_KEYS),
    "ramp": ({"to", "duration"}, {"from"} | _COMMON_POINT_KEYS),
    "circle": ({"radius", "period", "duration"}, {"center", "phase_deg"} | _COMMON_POINT_KEYS),
}
_TOP_KEYS = {"name", "rate_hz", "frame", "segments", "description"}


class ScenarioError(ValueError):
    """The scenario file or text is malformed (the message says where and why)."""


@dataclass(frozen=True)
class Sample:
    """One reference request: at scenario time ``t`` request (x, y) in ``frame``."""

    t: float
    x: float
    y: float
    frame: str = DEFAULT_FRAME
    stale: bool = False
    segment: int = 0
    kind: str = "step"
    label: str = ""


@dataclass(frozen=True)
class Segment:
    kind: str
    start: float  # scenario time at which it begins
    duration: float
    options: Mapping[str, Any]


@dataclass(frozen=True)
class Scenario:
    name: str
    rate_hz: float
    frame: str
    segments: tuple[Segment, ...]
    samples: tuple[Sample, ...]

    @property
    def duration(self) -> float:
        """Total scenario time (end of the last segment)."""
        if not self.segments:
            return 0.0
        last = self.segments[-1]
        return last.start + last.duration


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool):
        raise ScenarioError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str) and value.strip().lower() in {"nan", "inf", "+inf", "-inf", ".nan", ".inf", "-.inf"}:
        return float(value.strip().lower().replace(".", ""))
    raise ScenarioError(f"{where}: expected a number, got {value!r}")


def _duration(value: Any, where: str) -> float:
    number = _number(value, where)
    if not (math.isfinite(number) and number >= 0.0):
        raise ScenarioError(f"{where}: must be a finite number >= 0, got {value!r}")
    return number


def _positive(value: Any, where: str) -> float:
    number = _number(value, where)
    if not (math.isfinite(number) and number > 0.0):
        raise ScenarioError(f"{where}: must be a finite number > 0, got {value!r}")
    return number


def _point(value: Any, where: str, *, finite: bool = False) -> tuple[float, float]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise ScenarioError(f"{where}: expected a point [x, y], got {value!r}")
    point = (_number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]"))
    if finite and not all(math.isfinite(c) for c in point):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    return point


def _times(duration: float, rate_hz: float) -> list[float]:
    """Sample offsets 0, 1/rate, ... strictly before ``duration`` (at least one)."""
    count = max(1, math.ceil(duration * rate_hz - 1e-9))
    return [k / rate_hz for k in range(count)]


def parse_scenario(data: Any, *, source: str = "scenario") -> Scenario:
    """Validate a loaded YAML document and sample it. Raises :class:`ScenarioError`."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: expected a mapping with 'segments', got {type(data).__name__}")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise ScenarioError(f"{source}: unknown top-level keys {sorted(unknown)} (allowed: {sorted(_TOP_KEYS)})")
    rate_hz = _positive(data.get("rate_hz", DEFAULT_RATE_HZ), f"{source}: rate_hz")
    frame = data.get("frame", DEFAULT_FRAME)
    if not isinstance(frame, str) or not frame:
        raise ScenarioError(f"{source}: frame must be a non-empty string, got {frame!r}")
    raw_segments = data.get("segments")
    if not isinstance(raw_segments, Sequence) or isinstance(raw_segments, str) or not raw_segments:
        raise ScenarioError(f"{source}: 'segments' must be a non-empty list")

    segments: list[Segment] = []
    samples: list[Sample] = []
    t = 0.0
    current = (0.0, 0.0)  # last finite point requested in the workspace frame
    for index, raw in enumerate(raw_segments):
        where = f"{source}: segment {index + 1}"
        if not isinstance(raw, Mapping) or len(raw) != 1:
            raise ScenarioError(f"{where}: expected a single-key mapping like {{step: {{...}}}}, got {raw!r}")
        kind, options = next(iter(raw.items()))
        if kind not in _KEYS:
            raise ScenarioError(f"{where}: unknown segment type {kind!r} (one of {', '.join(SEGMENT_KINDS)})")
        where = f"{where} ({kind})"
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise ScenarioError(f"{where}: options must be a mapping, got {options!r}")
        required, optional = _KEYS[kind]
        missing = required - set(options)
        if missing:
            raise ScenarioError(f"{where}: missing {sorted(missing)}")
        unknown = set(options) - required - optional
        if unknown:
            raise ScenarioError(f"{where}: unknown keys {sorted(unknown)} (allowed: {sorted(required | optional)})")
        seg_frame = options.get("frame", frame)
        if not isinstance(seg_frame, str):
            raise ScenarioError(f"{where}: frame must be a string, got {seg_frame!r}")
        stale = options.get("stale", False)
        if not isinstance(stale, bool):
            raise ScenarioError(f"{where}: stale must be true or false, got {stale!r}")
        label = str(options.get("label", ""))

        def emit(offset: float, point: tuple[float, float]) -> None:
            samples.append(Sample(t=t + offset, x=point[0], y=point[1], frame=seg_frame, stale=stale,
                                  segment=index, kind=kind, label=label))

        if kind == "hold":
            duration = _duration(options["duration"], f"{where}: duration")
        elif kind == "step":
            target = _point(options["to"], f"{where}: to")
            duration = _duration(options.get("hold", 0.0), f"{where}: hold")
            for offset in _times(duration, rate_hz):
                emit(offset, target)
            end = target
        elif kind == "ramp":
            start = _point(options["from"], f"{where}: from", finite=True) if "from" in options else current
            target = _point(options["to"], f"{where}: to", finite=True)
            duration = _duration(options["duration"], f"{where}: duration")
            offsets = _times(duration, rate_hz)
            if duration > 0.0:
                offsets.append(duration)  # a ramp ends exactly on its target
            for offset in offsets:
                s = offset / duration if duration > 0.0 else 1.0
                emit(offset, (start[0] + s * (target[0] - start[0]), start[1] + s * (target[1] - start[1])))
            end = target
        else:  # circle
            center = _point(options.get("center", [0.0, 0.0]), f"{where}: center", finite=True)
            radius = _positive(options["radius"], f"{where}: radius")
            period = _positive(options["period"], f"{where}: period")
            duration = _duration(options["duration"], f"{where}: duration")
            phase = math.radians(_number(options.get("phase_deg", 0.0), f"{where}: phase_deg"))
            for offset in _times(duration, rate_hz):
                angle = phase + 2.0 * math.pi * offset / period
                emit(offset, (center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle)))
            end = samples[-1].x, samples[-1].y
        if kind != "hold" and seg_frame == frame and not stale and all(math.isfinite(c) for c in end):
            current = end
        segments.append(Segment(kind=kind, start=t, duration=duration, options=dict(options)))
        t += duration

    name = data.get("name", Path(source).stem if source != "scenario" else "scenario")
    return Scenario(name=str(name), rate_hz=rate_hz, frame=frame, segments=tuple(segments), samples=tuple(samples))


def load_scenario(path: str | Path) -> Scenario:
    """Read and sample a scenario YAML file. Raises :class:`ScenarioError` (also for I/O / YAML errors)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError(f"cannot read scenario {str(path)!r}: {error.strerror or error}") from error
    return loads_scenario(text, source=str(path))


def loads_scenario(text: str, *, source: str = "scenario") -> Scenario:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"{source}: invalid YAML: {error}") from error
    return parse_scenario(data, source=source)
