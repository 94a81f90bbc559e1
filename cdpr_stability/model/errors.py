"""Typed errors of the physics layer."""

from __future__ import annotations


class ModelError(Exception):
    """Base class of every error raised by :mod:`cdpr_stability.model`."""


class ModelParameterError(ModelError, ValueError):
    """A physical or controller parameter is invalid.

    ``field`` names the offending parameter (e.g. ``"m"``, ``"winders"``, ``"omega0"``) so callers
    (CLI, ROS parameter callbacks) can point at it without parsing the message.
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class EquilibriumNotFoundError(ModelError, RuntimeError):
    """Newton's method did not converge to a closed-loop equilibrium."""

    def __init__(self, message: str, *, last_state=None, residual_norm: float = float("nan")) -> None:
        super().__init__(message)
        self.last_state = last_state
        self.residual_norm = residual_norm
