"""Usable domain U = S ∩ T ∩ W (stable ∩ tension-feasible ∩ workspace) in the reference plane.

All three sets are star-shaped about the centre (verified: a ray crosses the stability polyline once —
:func:`.boundary.ray_crossings`; T and W are found as the FIRST violation along each ray of the
connected branch), so U is described by the radial function
  r_U(θ) = min(r_S(θ), r_T(θ), r_W(θ)),  kind(θ) = argmin,
on a θ grid = uniform grid ∪ polar angles of the stability-boundary vertices (so cusps and the
continuation's own vertices are kept exactly).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ClosedLoop
from .boundary import StabilityBoundary, polyline_radial
from .feasibility import RadialScan, scan_feasibility
from .kinds import BoundaryKind, ray_direction


@dataclass
class UsableDomain:
    theta: np.ndarray        # (N,) increasing in [-π, π)
    r: np.ndarray            # r_U(θ)
    kinds: np.ndarray        # (N,) BoundaryKind
    r_stable: np.ndarray
    r_tension: np.ndarray
    r_workspace: np.ndarray
    stable_kinds: np.ndarray

    @property
    def vertices(self) -> np.ndarray:
        return self.r[:, None] * ray_direction(self.theta)


def polygon_area(V: np.ndarray) -> float:
    """Shoelace: ½ Σ (x_k y_{k+1} − x_{k+1} y_k)."""
    x, y = V[:, 0], V[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def stable_kind_on_grid(b: StabilityBoundary, theta: np.ndarray) -> np.ndarray:
    """Kind of the stability boundary at each θ: that of the segment's start vertex, except exactly at a
    BRANCH_POINT vertex angle."""
    ang = np.arctan2(b.q_ref[:, 1], b.q_ref[:, 0])
    order = np.argsort(ang)
    a, kd = ang[order], b.kinds[order]
    k = np.clip(np.searchsorted(a, theta, side="right") - 1, 0, len(a) - 1)
    out = kd[k].copy()
    out[out == BoundaryKind.BRANCH_POINT] = kd[(k + 1) % len(a)][out == BoundaryKind.BRANCH_POINT]
    for i in np.flatnonzero(kd == BoundaryKind.BRANCH_POINT):
        out[np.isclose(theta, a[i], atol=1e-12, rtol=0)] = BoundaryKind.BRANCH_POINT
    return out


def compute_usable(cl: ClosedLoop, b: StabilityBoundary, *, n_theta: int = 720, gamma_min: float = 0.0,
                   dr: float = 0.004) -> tuple[UsableDomain, RadialScan]:
    """r_U on θ = uniform(n_theta) ∪ boundary vertex angles."""
    vb = np.arctan2(b.q_ref[:, 1], b.q_ref[:, 0])
    theta = np.unique(np.concatenate([np.linspace(-np.pi, np.pi, n_theta, endpoint=False), vb]))
    r_s = polyline_radial(b.q_ref, theta)
    scan = scan_feasibility(cl, theta, r_cap=1.02 * r_s, dr=dr, gamma_min=gamma_min)
    r_t = np.where(scan.r_tension <= r_s, scan.r_tension, np.inf)
    r_w = np.where(scan.r_workspace <= r_s, scan.r_workspace, np.inf)
    stack = np.stack([r_s, r_t, r_w])
    arg = np.argmin(stack, axis=0)
    sk = stable_kind_on_grid(b, theta)
    kinds = np.where(arg == 0, sk, np.where(arg == 1, int(BoundaryKind.TENSION), int(BoundaryKind.WORKSPACE)))
    return UsableDomain(theta, stack.min(axis=0), kinds.astype(int), r_s, r_t, r_w, sk), scan
