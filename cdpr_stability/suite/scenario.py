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

A scenario file comes from outside: its size, the number of segments, the rate, every duration
and the total number of requests (durations × rate, counted before anything is generated) are
bounded (``MAX_*`` below), so that a hostile or mistyped file costs little time and memory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdpr_stability.rosenv import load_yaml_text, read_text_file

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

MAX_FILE_BYTES = 1 << 20  # 1 MiB; the demo scenario is 2 KB
MAX_SEGMENTS = 10_000
MAX_REQUESTS = 100_000  # samples of the whole scenario (a few MB)
MAX_RATE_HZ = 1000.0
MAX_DURATION_S = 1e6  # simulated seconds, the whole scenario (11.6 days)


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


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (an error message stays one short line)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool):
        raise ScenarioError(f"{where}: expected a number, got {_show(value)}")
    if isinstance(value, int):
        try:
            return float(value)
        except OverflowError:
            raise ScenarioError(f"{where}: number too large, got {_show(value)}") from None
    if isinstance(value, float):
        return value
    if isinstance(value, str) and value.strip().lower() in {"nan", "inf", "+inf", "-inf", ".nan", ".inf", "-.inf"}:
        return float(value.strip().lower().replace(".", ""))
    if isinstance(value, str) and len(value) <= 64:
        try:  # YAML 1.1 reads 1e9 (no dot) as a string; YAML 1.2 and rcl read it as a number
            return float(value)
        except ValueError:
            pass
    raise ScenarioError(f"{where}: expected a number, got {_show(value)}")


def _finite(value: Any, where: str, low: float = -math.inf, high: float = math.inf, *,
            low_open: bool = False) -> float:
    number = _number(value, where)
    ok = math.isfinite(number) and (number > low if low_open else number >= low) and number <= high
    if not ok:
        bounds = [f"{'>' if low_open else '>='} {low:g}"] if math.isfinite(low) else []
        bounds += [f"<= {high:g}"] if math.isfinite(high) else []
        raise ScenarioError(f"{where}: must be a finite number {' and '.join(bounds)}".rstrip() +
                            f", got {_show(value)}")
    return number


def _duration(value: Any, where: str) -> float:
    return _finite(value, where, 0.0, MAX_DURATION_S)


def _positive(value: Any, where: str, high: float = math.inf) -> float:
    return _finite(value, where, 0.0, high, low_open=True)


def _point(value: Any, where: str, *, finite: bool = False) -> tuple[float, float]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise ScenarioError(f"{where}: expected a point [x, y], got {_show(value)}")
    point = (_number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]"))
    if finite and not all(math.isfinite(c) for c in point):
        raise ScenarioError(f"{where}: must be finite, got {_show(value)}")
    return point


def _count(duration: float, rate_hz: float) -> int:
    """How many samples :func:`_times` gives (durations and rate are bounded: no overflow)."""
    return max(1, math.ceil(duration * rate_hz - 1e-9))


def _times(duration: float, rate_hz: float) -> list[float]:
    """Sample offsets 0, 1/rate, ... strictly before ``duration`` (at least one)."""
    return [k / rate_hz for k in range(_count(duration, rate_hz))]


def _segment_duration(kind: str, options: Mapping[str, Any], where: str) -> float:
    return _duration(options.get("hold", 0.0) if kind == "step" else options["duration"],
                     f"{where}: {'hold' if kind == 'step' else 'duration'}")


def _check_size(raw_segments: Sequence[Any], rate_hz: float, source: str) -> None:
    """Count the requests (durations × rate) and the total time before generating anything."""
    total_time, total_requests = 0.0, 0
    for index, raw in enumerate(raw_segments):
        if not (isinstance(raw, Mapping) and len(raw) == 1):
            continue  # reported with its position by the main pass
        kind, options = next(iter(raw.items()))
        if kind not in _KEYS or not isinstance(options, Mapping) or not _KEYS[kind][0] <= set(options):
            continue
        duration = _segment_duration(kind, options, f"{source}: segment {index + 1} ({kind})")
        total_time += duration
        if kind != "hold":
            total_requests += _count(duration, rate_hz) + (kind == "ramp" and duration > 0.0)
        if total_time > MAX_DURATION_S:
            raise ScenarioError(f"{source}: the scenario lasts more than {MAX_DURATION_S:g} s "
                                f"(at segment {index + 1})")
        if total_requests > MAX_REQUESTS:
            raise ScenarioError(f"{source}: more than {MAX_REQUESTS} requests at {rate_hz:g} Hz "
                                f"(at segment {index + 1}): lower rate_hz or the durations")


def parse_scenario(data: Any, *, source: str = "scenario") -> Scenario:
    """Validate a loaded YAML document and sample it. Raises :class:`ScenarioError`."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: expected a mapping with 'segments', got {type(data).__name__}")
    unknown = set(map(str, data)) - _TOP_KEYS
    if unknown:
        raise ScenarioError(f"{source}: unknown top-level keys {_show(sorted(unknown))} "
                            f"(allowed: {sorted(_TOP_KEYS)})")
    rate_hz = _positive(data.get("rate_hz", DEFAULT_RATE_HZ), f"{source}: rate_hz", MAX_RATE_HZ)
    frame = data.get("frame", DEFAULT_FRAME)
    if not isinstance(frame, str) or not frame:
        raise ScenarioError(f"{source}: frame must be a non-empty string, got {_show(frame)}")
    raw_segments = data.get("segments")
    if not isinstance(raw_segments, Sequence) or isinstance(raw_segments, str) or not raw_segments:
        raise ScenarioError(f"{source}: 'segments' must be a non-empty list")
    if len(raw_segments) > MAX_SEGMENTS:
        raise ScenarioError(f"{source}: {len(raw_segments)} segments, at most {MAX_SEGMENTS}")
    _check_size(raw_segments, rate_hz, source)

    segments: list[Segment] = []
    samples: list[Sample] = []
    t = 0.0
    current = (0.0, 0.0)  # last finite point requested in the workspace frame
    for index, raw in enumerate(raw_segments):
        where = f"{source}: segment {index + 1}"
        if not isinstance(raw, Mapping) or len(raw) != 1:
            raise ScenarioError(f"{where}: expected a single-key mapping like {{step: {{...}}}}, got {_show(raw)}")
        kind, options = next(iter(raw.items()))
        if kind not in _KEYS:
            raise ScenarioError(f"{where}: unknown segment type {_show(kind)} (one of {', '.join(SEGMENT_KINDS)})")
        where = f"{where} ({kind})"
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise ScenarioError(f"{where}: options must be a mapping, got {_show(options)}")
        required, optional = _KEYS[kind]
        missing = required - set(options)
        if missing:
            raise ScenarioError(f"{where}: missing {sorted(missing)}")
        unknown = set(map(str, options)) - required - optional
        if unknown:
            raise ScenarioError(f"{where}: unknown keys {_show(sorted(unknown))} "
                                f"(allowed: {sorted(required | optional)})")
        seg_frame = options.get("frame", frame)
        if not isinstance(seg_frame, str):
            raise ScenarioError(f"{where}: frame must be a string, got {_show(seg_frame)}")
        stale = options.get("stale", False)
        if not isinstance(stale, bool):
            raise ScenarioError(f"{where}: stale must be true or false, got {_show(stale)}")
        label = str(options.get("label", ""))[:200]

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
            phase = math.radians(_finite(options.get("phase_deg", 0.0), f"{where}: phase_deg"))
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
    text = read_text_file(path, "scenario", MAX_FILE_BYTES, ScenarioError)
    return loads_scenario(text, source=str(path))


def loads_scenario(text: str, *, source: str = "scenario") -> Scenario:
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(f"{source}: scenario larger than {MAX_FILE_BYTES // 1024} KiB")
    data = load_yaml_text(text, source, ScenarioError)
    try:
        return parse_scenario(data, source=source)
    except RecursionError:
        raise ScenarioError(f"{source}: nested too deeply") from None
