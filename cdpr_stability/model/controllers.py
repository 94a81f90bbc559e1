"""Controller synthesis (MODEL.md, "Linearisation at the centre" and "Controllers").

Design model at the centre q = 0:  M0 q̈ + C0 q̇ + K0 q = −J0ᵀ Γ_p,  P = −pinv(J0ᵀ).

* PD  (target q̈ + a1 q̇ + a0 (q − q_r) = 0, a1 = 2ξω0, a0 = ω0²):
  Γ_p = P[(C0 − a1 M0) q̇ + (K0 − a0 M0) q + a0 M0 q_r]
* PID (İ = q − q_r, poles (s + γ)(s² + 2ξω0 s + ω0²), γ = ξω0, a2 = γ + 2ξω0, a1 = ω0² + 2ξω0γ,
  a0 = γω0²):  Γ_p = P[(C0 − a2 M0) q̇ + (K0 − a1 M0) q + a1 M0 q_r − a0 M0 I]

Γ = Γ_p + Γ_c with Γ_c = C_moy·[1,1,1] (+ a bias, exactly zero for the paper's triangle, see
:func:`synthesise_gains`).  The synthesis is written with plain transposes and ``inv`` (never ``pinv``,
whose SVD conjugates) so that it is holomorphic in every parameter: complex-step derivatives of the
closed loop with respect to ω0, m, I, R, b, ξ, C_moy go through it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .parameters import CDPRParams, validate_omega0


class ControllerKind(str, enum.Enum):
    """Which control law closes the loop."""

    PD = "pd"
    PID = "pid"

    @property
    def n_states(self) -> int:
        """4 for PD (x, y, ẋ, ẏ); 6 for PID (adds the integral I_x, I_y)."""
        return 4 if self is ControllerKind.PD else 6


class Gains(NamedTuple):
    """Gain matrices, Γ = gamma_c + Kd q̇ + Kp q + Kr q_r (+ Ki I). Arrays may be complex."""

    M0: np.ndarray  # (2, 2)
    C0: np.ndarray  # (2, 2)
    K0: np.ndarray  # (2, 2)
    J0: np.ndarray  # (3, 2)
    P: np.ndarray  # (3, 2)  −pinv(J0ᵀ)
    gamma_c: np.ndarray  # (3,)  torque at the centre equilibrium
    Kd: np.ndarray  # (3, 2)
    Kp: np.ndarray  # (3, 2)
    Kr: np.ndarray  # (3, 2)
    Ki: np.ndarray | None  # (3, 2) for PID
    coefficients: tuple  # (a1, a0) for PD, (a2, a1, a0) for PID


def synthesise_gains(kind: ControllerKind, omega0, m, inertia, radius, b, xi, c_moy, winders) -> Gains:
    """Gain synthesis for arbitrary (possibly complex) scalar parameters.

    General formulas evaluated at the origin for the given winders (u_k = −A_k/|A_k|):
      J0 = [u_kᵀ/R],  M0 = m I₂ + I J0ᵀJ0,  C0 = b I₂,  P = −J0 (J0ᵀJ0)⁻¹,
      Γ_c = C_moy·1 + P (C_moy J0ᵀ·1),
      K0 = Σ_k Γ_c,k (I₂ − u_k u_kᵀ) / (R d_k).
    For the default triangle J0ᵀ·1 = 0, so Γ_c = C_moy·1 and M0 = (m + 1.5 I/R²) I₂,
    K0 = 1.5 (C_moy/R) I₂ exactly as in MODEL.md.  For other layouts the bias term keeps the origin an
    equilibrium of the closed loop (otherwise equal torques would not balance there), and K0 uses the
    actual centre torques so that the designed poles are still exact at the centre.
    """
    kind = ControllerKind(kind)
    w = np.asarray(winders, dtype=float)
    d0 = np.sqrt(np.sum(w * w, axis=1))
    u0 = -w / d0[:, None]
    J0 = u0 / radius
    JtJ = J0.T @ J0
    eye = np.eye(2)
    P = -J0 @ np.linalg.inv(JtJ)
    M0 = m * eye + inertia * JtJ
    C0 = b * eye
    gamma_c = c_moy * np.ones(3) + P @ (c_moy * (J0.T @ np.ones(3)))
    proj = eye[None, :, :] - u0[:, :, None] * u0[:, None, :]
    K0 = np.einsum("k,kij->ij", gamma_c / (radius * d0), proj)
    if kind is ControllerKind.PD:
        a1 = 2.0 * xi * omega0
        a0 = omega0 * omega0
        return Gains(M0, C0, K0, J0, P, gamma_c, P @ (C0 - a1 * M0), P @ (K0 - a0 * M0), P @ (a0 * M0), None, (a1, a0))
    gamma = xi * omega0
    a2 = gamma + 2.0 * xi * omega0
    a1 = omega0 * omega0 + 2.0 * xi * omega0 * gamma
    a0 = gamma * omega0 * omega0
    return Gains(
        M0, C0, K0, J0, P, gamma_c,
        P @ (C0 - a2 * M0), P @ (K0 - a1 * M0), P @ (a1 * M0), -a0 * (P @ M0), (a2, a1, a0),
    )


def _readonly(a: np.ndarray | None) -> np.ndarray | None:
    if a is not None:
        a.flags.writeable = False
    return a


@dataclass(frozen=True)
class ControllerDesign:
    """Immutable gains for (params, kind, ω0). Build with :meth:`synthesise`."""

    params: CDPRParams
    kind: ControllerKind
    omega0: float
    gains: Gains

    @classmethod
    def synthesise(cls, params: CDPRParams, kind: ControllerKind | str, omega0: float) -> "ControllerDesign":
        """Validate ω0 and synthesise the gains (see :func:`synthesise_gains`)."""
        kind = ControllerKind(kind)
        omega0 = validate_omega0(omega0)
        g = synthesise_gains(kind, omega0, *params.physical_tuple(), params.winders_array)
        g = Gains(*(_readonly(np.asarray(x, dtype=float)) if isinstance(x, np.ndarray) else x for x in g))
        return cls(params, kind, omega0, g)

    @property
    def n_states(self) -> int:
        return self.kind.n_states

    def designed_poles(self) -> np.ndarray:
        """Designed closed-loop poles at the centre, each with multiplicity 2 (one per axis).

        PD: −ξω0 ± jω0√(1−ξ²);  PID: those and −γ = −ξω0.
        """
        xi, w = self.params.xi, self.omega0
        root = w * np.sqrt(complex(xi * xi - 1.0))  # imaginary for ξ < 1 (the paper's case)
        pair = [-xi * w + root, -xi * w - root]
        poles = pair * 2
        if self.kind is ControllerKind.PID:
            poles += [complex(-xi * w)] * 2
        return np.array(poles)


def design_controller(params: CDPRParams, kind: ControllerKind | str, omega0: float) -> ControllerDesign:
    """Shorthand for :meth:`ControllerDesign.synthesise`."""
    return ControllerDesign.synthesise(params, kind, omega0)
