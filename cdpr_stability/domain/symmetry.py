"""Dihedral (D3) symmetry of the closed loop, used to compute one fundamental sector and unfold it.

For a winder layout that is an equilateral triangle centred at the origin (the paper's), the plant and
the controller (synthesised from J0 at the centre, P = −pinv(J0ᵀ)) are equivariant under the six
elements of D3 acting on every 2-vector of the state (position, velocity, integral) and on q_r:
f(T x, T q_r) = T f(x, q_r).  Stability, tensions (permuted cables) and the workspace (permuted edges)
are then invariant, and every set the domain computes is D3-symmetric.

Fundamental sector: φ ∈ [α, α + π/3], α = polar angle of winder A1 (a mirror line), α + π/3 the
direction of the midpoint of edge A1A2 (the next mirror line).  Unfolding: mirror about α + π/3, then
rotate by ±2π/3.

Used only for an exact :class:`ClosedLoop` (not a subclass, whose modifications cannot be proved
symmetric by sampling) with a symmetric layout, and only after a numerical equivariance check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ClosedLoop


def _rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def mirror(a: float) -> np.ndarray:
    """Reflection about the line through the origin at angle a."""
    c, s = np.cos(2 * a), np.sin(2 * a)
    return np.array([[c, s], [s, -c]])


@dataclass(frozen=True)
class Symmetry:
    """D3 acting on the reference plane; ``alpha`` = angle of the sector's first mirror line."""

    alpha: float

    @property
    def sector(self) -> tuple[float, float]:
        return self.alpha, self.alpha + np.pi / 3

    @property
    def mirror_end(self) -> np.ndarray:
        return mirror(self.alpha + np.pi / 3)

    @property
    def elements(self) -> list[np.ndarray]:
        """The six group elements (3 rotations, 3 reflections)."""
        R = [_rot(k * 2 * np.pi / 3) for k in range(3)]
        return R + [r @ mirror(self.alpha) for r in R]

    def unfold_arc(self, P: np.ndarray) -> np.ndarray:
        """Closed polyline (6m, 2k) from an arc P (m+1, 2k) of 2-vector blocks ordered from φ = α to
        φ = α + π/3: the arc, its mirror image (reversed), then the 120° and 240° rotations."""
        m = len(P) - 1
        M = self.mirror_end
        arc = apply_blocks(P, np.eye(2))
        mir = apply_blocks(P[::-1][1:m], M)           # P_{m-1} … P_1 mirrored
        block = np.vstack([arc[:m + 1], mir]) if m >= 1 else arc
        out = [apply_blocks(block, _rot(k * 2 * np.pi / 3)) for k in range(3)]
        return np.vstack(out)

    def orbit(self, P: np.ndarray) -> np.ndarray:
        """Images of the rows of P (…, 2k) under the six elements, shape (6, …, 2k)."""
        return np.stack([apply_blocks(P, T) for T in self.elements])


def apply_blocks(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Apply the 2×2 map T to every consecutive 2-block of the last axis of P."""
    P = np.asarray(P, dtype=float)
    sh = P.shape
    return (P.reshape(sh[:-1] + (sh[-1] // 2, 2)) @ T.T).reshape(sh)


def detect_symmetry(cl: ClosedLoop, *, tol: float = 1e-10, samples: int = 16, seed: int = 0) -> Symmetry | None:
    """The D3 symmetry of ``cl`` if its layout is an equilateral triangle centred at the origin and the
    vector field is numerically equivariant; ``None`` otherwise (then everything is computed in full)."""
    if type(cl) is not ClosedLoop:
        return None
    W = np.asarray(cl.winders, dtype=float)
    rad = np.hypot(W[:, 0], W[:, 1])
    if np.ptp(rad) > tol * rad.max():
        return None
    ang = np.sort(np.mod(np.arctan2(W[:, 1], W[:, 0]) - np.arctan2(W[0, 1], W[0, 0]), 2 * np.pi))
    if np.max(np.abs(ang - np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3]))) > tol:
        return None
    sym = Symmetry(float(np.arctan2(W[0, 1], W[0, 0])))
    rng = np.random.default_rng(seed)
    n = cl.n_states
    scale = 0.3 * rad.min()
    X = rng.uniform(-scale, scale, size=(samples, n))
    Q = rng.uniform(-scale, scale, size=(samples, 2))
    F = cl.rhs(X, Q)
    for T in sym.elements[1:]:
        FT = cl.rhs(apply_blocks(X, T), Q @ T.T)
        if np.max(np.abs(FT - apply_blocks(F, T))) > 1e-9 * (1.0 + np.max(np.abs(F))):
            return None
    return sym
