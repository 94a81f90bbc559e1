"""Cable geometry of the planar CDPR.

Every function broadcasts over leading dimensions of ``q`` (shape ``(..., 2)``) and is complex-step
safe (no ``abs``/``norm``: lengths are ``sqrt`` of sums of squares), so the continuation layer can
differentiate through it.
"""

from __future__ import annotations

import numpy as np

ArrayLike = np.ndarray


def cable_vectors(q: ArrayLike, winders: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Cable lengths and unit vectors: d_k = |q − A_k|, u_k = (q − A_k)/d_k.

    Returns ``(d, u)`` with shapes ``(..., 3)`` and ``(..., 3, 2)``. u_k points from winder k to the
    platform, so a pulling cable exerts the force −(Γ_k/R) u_k.
    """
    q = np.asarray(q)
    diff = q[..., None, :] - np.asarray(winders)
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    return d, diff / d[..., None]


def cable_lengths(q: ArrayLike, winders: ArrayLike) -> np.ndarray:
    """d_k = |q − A_k| (shape ``(..., 3)``); the winder angle is θ_k = d_k / R."""
    return cable_vectors(q, winders)[0]


def kinematic_jacobian(q: ArrayLike, winders: ArrayLike, radius: float) -> np.ndarray:
    """J(q) = ∂θ/∂q, rows u_kᵀ / R (shape ``(..., 3, 2)``)."""
    return cable_vectors(q, winders)[1] / radius


def jdot_qdot(q: ArrayLike, qdot: ArrayLike, winders: ArrayLike, radius: float) -> np.ndarray:
    """(J̇ q̇)_k = (|q̇|² − (u_k·q̇)²) / (R d_k)  (shape ``(..., 3)``)."""
    d, u = cable_vectors(q, winders)
    qdot = np.asarray(qdot)
    uv = np.sum(u * qdot[..., None, :], axis=-1)
    vv = np.sum(qdot * qdot, axis=-1)[..., None]
    return (vv - uv * uv) / (radius * d)


def edge_distances(q: ArrayLike, winders: ArrayLike) -> np.ndarray:
    """Signed distances from q to the three triangle edges, positive inside (shape ``(..., 3)``).

    Entry k is the distance to the edge opposite winder A_k (the line A_{k+1} A_{k+2}); on that edge
    cable k is the only one able to pull the platform inward, hence its tension limit.
    """
    q = np.asarray(q)
    w = np.asarray(winders, dtype=float)
    out = []
    for k in range(3):
        a, b, c = w[k], w[(k + 1) % 3], w[(k + 2) % 3]
        e = c - b
        length = float(np.hypot(e[0], e[1]))
        normal = np.array([-e[1], e[0]]) / length
        # Orient the normal toward the opposite vertex, i.e. toward the interior.
        if float(np.dot(a - b, normal)) < 0.0:
            normal = -normal
        out.append((q[..., 0] - b[0]) * normal[0] + (q[..., 1] - b[1]) * normal[1])
    return np.stack(out, axis=-1)


def distance_to_boundary(q: ArrayLike, winders: ArrayLike) -> np.ndarray:
    """Signed distance to the winder triangle's boundary: min of :func:`edge_distances` (> 0 inside)."""
    return np.min(edge_distances(q, winders), axis=-1)


def inside_workspace(q: ArrayLike, winders: ArrayLike, margin: float = 0.0) -> np.ndarray | bool:
    """True where q is strictly inside the winder triangle by more than ``margin`` [m]."""
    res = distance_to_boundary(q, winders) > margin
    return bool(res) if np.ndim(res) == 0 else res


def rotation_matrix(angle: float) -> np.ndarray:
    """2-D rotation by ``angle`` [rad] (used for the triangle's dihedral symmetry)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])
