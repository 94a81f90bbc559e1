"""Open-loop plant (MODEL.md, "Plant"):  M(q) q̈ + I Jᵀ(J̇ q̇) + b q̇ = −J(q)ᵀ Γ,  M(q) = m I₂ + I JᵀJ.

Γ_k ≥ 0 is a winding torque that pulls the platform toward A_k (the paper's ``+JᵀΓ`` is a misprint).
Complex-step safe and broadcasting over leading dimensions.
"""

from __future__ import annotations

import numpy as np

from .parameters import CDPRParams


def _solve_mass(m, inertia, J: np.ndarray, h: np.ndarray) -> np.ndarray:
    """q̈ = M⁻¹ h with M = m I₂ + I JᵀJ, by the explicit 2×2 inverse (cheap, holomorphic)."""
    m11 = m + inertia * np.sum(J[..., 0] * J[..., 0], axis=-1)
    m12 = inertia * np.sum(J[..., 0] * J[..., 1], axis=-1)
    m22 = m + inertia * np.sum(J[..., 1] * J[..., 1], axis=-1)
    det = m11 * m22 - m12 * m12
    return np.stack(((m22 * h[..., 0] - m12 * h[..., 1]) / det, (m11 * h[..., 1] - m12 * h[..., 0]) / det), axis=-1)


def plant_acceleration_raw(q, qdot, torques, m, inertia, radius, b, winders) -> np.ndarray:
    """q̈ = M(q)⁻¹ (−I Jᵀ(J̇ q̇) − b q̇ − J(q)ᵀ Γ) for scalar (possibly complex) parameters."""
    q = np.asarray(q)
    qdot = np.asarray(qdot)
    diff = q[..., None, :] - winders
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    J = diff / (d * radius)[..., None]
    uv = np.sum(J * qdot[..., None, :], axis=-1) * radius
    c = (np.sum(qdot * qdot, axis=-1)[..., None] - uv * uv) / (radius * d)
    h = -np.sum(J * (inertia * c + torques)[..., None], axis=-2) - b * qdot
    return _solve_mass(m, inertia, J, h)


def plant_acceleration(params: CDPRParams, q, qdot, torques) -> np.ndarray:
    """Plant acceleration q̈ for winding torques Γ (N m), see the module docstring."""
    return plant_acceleration_raw(q, qdot, np.asarray(torques), params.m, params.inertia, params.radius, params.b,
                                  params.winders_array)


def mass_matrix(params: CDPRParams, q) -> np.ndarray:
    """M(q) = m I₂ + I J(q)ᵀ J(q)."""
    q = np.asarray(q, dtype=float)
    diff = q[..., None, :] - params.winders_array
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    J = diff / (d * params.radius)[..., None]
    return params.m * np.eye(2) + params.inertia * np.einsum("...ki,...kj->...ij", J, J)
