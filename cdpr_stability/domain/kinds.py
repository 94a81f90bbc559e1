"""Boundary kinds (values match the ROS message constants) and small shared helpers."""

from __future__ import annotations

import enum

import numpy as np


class BoundaryKind(enum.IntEnum):
    """Why a boundary vertex bounds the usable domain."""

    NONE = 0
    FOLD = 1          # a real eigenvalue of the centre-connected equilibrium crosses 0 at a fold (LP)
    HOPF = 2          # a complex pair crosses the imaginary axis (H)
    BRANCH_POINT = 3  # a real eigenvalue crosses 0 at a symmetry-breaking branch point (BP)
    TENSION = 4       # min_k Γ_k = Γ_min at the equilibrium
    WORKSPACE = 5     # the equilibrium position reaches the winder triangle's boundary


#: the name of each kind in verdict texts, summaries, markers and figures (indexed by the int code too)
KIND_NAMES: dict[int, str] = {BoundaryKind.NONE: "none", BoundaryKind.FOLD: "fold", BoundaryKind.HOPF: "Hopf",
                              BoundaryKind.BRANCH_POINT: "branch point", BoundaryKind.TENSION: "tension",
                              BoundaryKind.WORKSPACE: "workspace"}


def ray_direction(phi: float | np.ndarray) -> np.ndarray:
    """e(φ) = (cos φ, sin φ); q_r = r e(φ)."""
    phi = np.asarray(phi, dtype=float)
    return np.stack([np.cos(phi), np.sin(phi)], axis=-1)
