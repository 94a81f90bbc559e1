"""Cable tension feasibility: Γ_k ≥ Γ_min for every cable (MODEL.md: a boundary of its own)."""

from __future__ import annotations

import numpy as np


def tensions_from_torques(torques: np.ndarray, radius: float) -> np.ndarray:
    """T_k = Γ_k / R [N]."""
    return np.asarray(torques) / radius


def tension_margin(torques: np.ndarray, gamma_min: float = 0.0) -> np.ndarray:
    """min_k (Γ_k − Γ_min) over the last axis [N m]; ≥ 0 iff feasible."""
    return np.min(np.asarray(torques) - gamma_min, axis=-1)


def tension_feasible(torques: np.ndarray, gamma_min: float = 0.0) -> np.ndarray | bool:
    """True where every winding torque satisfies Γ_k ≥ Γ_min."""
    res = tension_margin(torques, gamma_min) >= 0.0
    return bool(res) if np.ndim(res) == 0 else res


def slack_cables(torques: np.ndarray, gamma_min: float = 0.0) -> np.ndarray:
    """Indices of the cables with Γ_k < Γ_min (for a single torque vector)."""
    return np.flatnonzero(np.asarray(torques) < gamma_min)
