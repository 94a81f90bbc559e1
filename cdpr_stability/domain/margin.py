"""Signed distance to the usable-domain boundary, vectorised; inside test by the radial function.

d(q) = ± min_k dist(q, segment_k), + inside (|q| < r_U(θ_q)), − outside.  A cKDTree over the vertices
gives the k nearest vertices (O(log N)); the exact distance is taken to the 2k segments adjacent to them.
The vertices are dense (spacing ≪ any distance of interest), so the nearest segment is adjacent to
one of the k = 6 nearest vertices.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .kinds import BoundaryKind


class MarginIndex:
    """Precomputed structure for :meth:`query` over one closed star-shaped polyline with kinds."""

    def __init__(self, vertices: np.ndarray, kinds: np.ndarray, k: int = 6) -> None:
        self.V = np.ascontiguousarray(vertices, dtype=float)
        self.kinds = np.asarray(kinds, dtype=np.int64)
        self.N = len(self.V)
        self.k = min(k, self.N)
        self.tree = cKDTree(self.V)
        self.E = np.roll(self.V, -1, axis=0) - self.V
        self.E2 = np.maximum(np.sum(self.E * self.E, axis=1), 1e-300)
        ang = np.arctan2(self.V[:, 1], self.V[:, 0])
        order = np.argsort(ang)
        self._a = np.concatenate([ang[order], [ang[order][0] + 2 * np.pi]])
        self._P = np.vstack([self.V[order], self.V[order][:1]])

    def inside(self, Q: np.ndarray) -> np.ndarray:
        """|q| < r_U(θ_q) with r_U the polyline's exact radial function (O(log N) per point)."""
        t = np.arctan2(Q[:, 1], Q[:, 0])
        t = (t - self._a[0]) % (2 * np.pi) + self._a[0]
        k = np.clip(np.searchsorted(self._a, t, side="right") - 1, 0, self.N - 1)
        A, B = self._P[k], self._P[k + 1]
        E = B - A
        # q inside iff it is on the origin's side of the segment's line: sign((B−A)×(q−A)) = sign((B−A)×(0−A))
        cq = E[:, 0] * (Q[:, 1] - A[:, 1]) - E[:, 1] * (Q[:, 0] - A[:, 0])
        c0 = E[:, 0] * (-A[:, 1]) - E[:, 1] * (-A[:, 0])
        return cq * c0 > 0

    def query(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(signed distance (M,), kind codes (M,), nearest boundary points (M, 2)) for references Q (M, 2)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        _, idx = self.tree.query(Q, k=self.k)
        idx = idx.reshape(len(Q), -1)
        seg = np.concatenate([idx, (idx - 1) % self.N], axis=1)          # segments starting at / ending at
        A = self.V[seg]
        E = self.E[seg]
        s = np.clip(np.einsum("mkd,mkd->mk", Q[:, None, :] - A, E) / self.E2[seg], 0.0, 1.0)
        P = A + s[..., None] * E
        d2 = np.sum((Q[:, None, :] - P) ** 2, axis=-1)
        j = np.argmin(d2, axis=1)
        rows = np.arange(len(Q))
        near = P[rows, j]
        sj, segj = s[rows, j], seg[rows, j]
        kind = np.where(sj < 0.5, self.kinds[segj], self.kinds[(segj + 1) % self.N])
        dist = np.sqrt(d2[rows, j])
        sign = np.where(self.inside(Q), 1.0, -1.0)
        return sign * dist, kind, near


def classify_outside(cl, q: np.ndarray, gamma_min: float, stable_kind: int, *, dr: float = 0.004) -> str:
    """Reason a reference q outside the usable domain is refused, with the precedence
    outside_workspace > tension_infeasible > outside_stable:<kind>.

    The equilibrium connected to the centre is followed along the ray of q up to |q| (batched Newton on
    one row, clipped steps).  outside_workspace: its position leaves the winder triangle on the way (or
    the branch ends before |q| and q itself is outside the triangle); tension_infeasible: some
    Γ_k < Γ_min on the way; otherwise outside_stable:<kind of the stability boundary on that ray>.
    """
    from ..model.geometry import edge_distances
    from ._batch import batch_newton

    q = np.asarray(q, dtype=float).reshape(2)
    r_q = float(np.hypot(*q))
    e = q / r_q if r_q > 0 else np.array([1.0, 0.0])
    x = np.zeros((1, cl.n_states))
    r, tension_bad, lost = 0.0, False, False
    while r < r_q:
        r_new = min(r + dr, r_q)
        xn, ok = batch_newton(cl, x, (r_new * e)[None], max_step=5 * dr)
        if not ok[0] or np.hypot(*(xn[0, :2] - x[0, :2])) > 20 * dr:
            lost = True
            break
        x, r = xn, r_new
        if float(np.min(edge_distances(x[0, :2], cl.winders))) <= 0.0:
            return "outside_workspace"
        if float(np.min(cl.winding_torques(x[0], r * e))) < gamma_min:
            tension_bad = True
    if lost and float(np.min(edge_distances(q, cl.winders))) <= 0.0:
        return "outside_workspace"
    if tension_bad:
        return "tension_infeasible"
    return f"outside_stable:{BoundaryKind(stable_kind).name.lower()}"
