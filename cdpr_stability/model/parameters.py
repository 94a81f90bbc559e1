"""Physical parameters of the planar 3-cable CDPR (paper Table I), validated and immutable."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace as _dc_replace
from typing import Any, Mapping

import numpy as np

from .errors import ModelParameterError

SQRT3_2 = math.sqrt(3.0) / 2.0

#: The paper's winder triangle: A1, A2, A3 (equilateral, circumradius 1, centroid at the origin).
DEFAULT_WINDERS: tuple[tuple[float, float], ...] = ((SQRT3_2, 0.5), (-SQRT3_2, 0.5), (0.0, -1.0))

# Relative area below which three winders are treated as collinear (the triangle has no interior).
_MIN_RELATIVE_AREA = 1e-9


def _finite_float(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ModelParameterError(name, f"must be a real number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ModelParameterError(name, f"must be finite, got {v!r}")
    return v


def _validate_winders(value: Any) -> tuple[tuple[float, float], ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelParameterError("winders", f"must be a 3x2 array of coordinates, got {value!r}") from exc
    if arr.shape != (3, 2):
        raise ModelParameterError("winders", f"must have shape (3, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelParameterError("winders", "coordinates must be finite")
    e1, e2 = arr[1] - arr[0], arr[2] - arr[0]
    area2 = e1[0] * e2[1] - e1[1] * e2[0]
    scale = max(float(np.max(np.sum((arr - np.roll(arr, 1, axis=0)) ** 2, axis=1))), 1e-300)
    if abs(area2) <= _MIN_RELATIVE_AREA * scale:
        raise ModelParameterError("winders", "winders are coincident or collinear (degenerate triangle)")
    # The controllers are designed by linearising at the origin (the workspace centre); it must be a
    # regular interior point, i.e. strictly inside the triangle.
    for k in range(3):
        a, b_, c = arr[k], arr[(k + 1) % 3], arr[(k + 2) % 3]
        edge = c - b_
        side_o = edge[0] * (0.0 - b_[1]) - edge[1] * (0.0 - b_[0])
        side_a = edge[0] * (a[1] - b_[1]) - edge[1] * (a[0] - b_[0])
        if side_o * side_a <= 0.0:
            raise ModelParameterError("winders", "the origin (design point) must lie strictly inside the winder triangle")
    return tuple((float(p[0]), float(p[1])) for p in arr)


@dataclass(frozen=True)
class CDPRParams:
    """Physical parameters (SI units). Defaults are the paper's Table I.

    m        platform mass [kg]                      (> 0)
    inertia  winder inertia I [kg m^2]               (> 0)
    radius   winder radius R [m]                     (> 0)
    b        viscous friction [N/(m/s)]              (>= 0)
    xi       desired closed-loop damping ξ [-]       (> 0)
    c_moy    mean winding torque C_moy [N m]         (finite)
    winders  A1, A2, A3 as ((x, y), ...) [m]; non-degenerate triangle with the origin strictly inside.
    """

    m: float = 1.0
    inertia: float = 50e-6
    radius: float = 0.05
    b: float = 0.7
    xi: float = 0.7
    c_moy: float = 0.05
    winders: tuple[tuple[float, float], ...] = field(default=DEFAULT_WINDERS)

    def __post_init__(self) -> None:
        for name in ("m", "inertia", "radius", "b", "xi", "c_moy"):
            object.__setattr__(self, name, _finite_float(name, getattr(self, name)))
        for name in ("m", "inertia", "radius", "xi"):
            if getattr(self, name) <= 0.0:
                raise ModelParameterError(name, f"must be > 0, got {getattr(self, name)!r}")
        if self.b < 0.0:
            raise ModelParameterError("b", f"must be >= 0, got {self.b!r}")
        object.__setattr__(self, "winders", _validate_winders(self.winders))

    @property
    def winders_array(self) -> np.ndarray:
        """Winder positions as a read-only (3, 2) float array."""
        arr = np.array(self.winders, dtype=float)
        arr.flags.writeable = False
        return arr

    def replace(self, **overrides: Any) -> "CDPRParams":
        """Copy with some fields changed; the copy is validated (raises :class:`ModelParameterError`)."""
        names = {f.name for f in fields(self)}
        for key in overrides:
            if key not in names:
                raise ModelParameterError(key, "unknown parameter")
        return _dc_replace(self, **overrides)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON/YAML-friendly dict (winders as a list of [x, y])."""
        d = asdict(self)
        d["winders"] = [list(p) for p in self.winders]
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "CDPRParams":
        """Inverse of :meth:`to_dict`; missing keys take the defaults, unknown keys are rejected."""
        names = {f.name for f in fields(cls)}
        for key in data:
            if key not in names:
                raise ModelParameterError(str(key), "unknown parameter")
        return cls(**dict(data))

    def physical_tuple(self) -> tuple[float, float, float, float, float, float]:
        """(m, inertia, radius, b, xi, c_moy): the order used by the continuation parameter vector."""
        return (self.m, self.inertia, self.radius, self.b, self.xi, self.c_moy)


def validate_omega0(omega0: Any) -> float:
    """ω0 [rad/s] must be finite and > 0 (raises :class:`ModelParameterError` with field ``omega0``)."""
    w = _finite_float("omega0", omega0)
    if w <= 0.0:
        raise ModelParameterError("omega0", f"must be > 0, got {w!r}")
    return w
