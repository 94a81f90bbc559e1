"""Interior certification: continuation only finds the boundary; here the interior is sampled.

Samples: every ray of the θ grid at fractions of r_U(θ), plus a Cartesian grid inside U.  At each sample
the equilibrium CONNECTED TO THE CENTRE is obtained by marching the reference from 0 to the sample
along its ray (batched Newton, clipped steps); then max Re λ(∂f/∂x).  Decay rate σ = −max Re λ.
A pocket = a sample with σ ≤ tol_decay, or where the connected branch is lost.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..model import ClosedLoop
from ._batch import batch_jacobian, batch_newton
from .boundary import polyline_radial
from .kinds import ray_direction


@dataclass
class Certification:
    samples: int
    min_decay_rate: float
    pockets: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))    # q_ref of unstable samples
    certified: bool = True
    grid: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"samples": int(self.samples), "min_decay_rate": float(self.min_decay_rate),
                "pockets": np.asarray(self.pockets).tolist(), "certified": bool(self.certified), "grid": self.grid}

    @classmethod
    def from_dict(cls, d: dict) -> "Certification":
        return cls(int(d["samples"]), float(d["min_decay_rate"]), np.asarray(d["pockets"], float).reshape(-1, 2),
                   bool(d["certified"]), dict(d.get("grid", {})))


def connected_equilibria(cl: ClosedLoop, Q: np.ndarray, n_steps: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """x*(q) for each target q by homotopy q(s) = s q, s = 1/n … 1 from the centre (batched Newton)."""
    Q = np.asarray(Q, dtype=float)
    X = np.zeros((Q.shape[0], cl.n_states))
    ok = np.ones(Q.shape[0], dtype=bool)
    for j in range(1, n_steps + 1):
        Xn, conv = batch_newton(cl, X, Q * (j / n_steps), max_step=0.05)
        jump = np.hypot(Xn[:, 0] - X[:, 0], Xn[:, 1] - X[:, 1]) > 0.2
        ok &= conv & ~jump
        X = np.where(ok[:, None], Xn, X)
    return X, ok


def certify_interior(cl: ClosedLoop, boundary_vertices: np.ndarray, *, n_rays: int = 180, n_radial: int = 30,
                     grid_step: float = 0.01, shrink: float = 0.995, tol_decay: float = 0.0,
                     chunk: int = 4000) -> Certification:
    """Sample U (given by its closed star-shaped polyline) and report min decay rate and pockets."""
    V = np.asarray(boundary_vertices, dtype=float)
    th = np.linspace(-np.pi, np.pi, n_rays, endpoint=False)
    rU = polyline_radial(V, th)
    fr = np.linspace(0.0, shrink, n_radial + 1)[1:]
    P1 = (rU[:, None, None] * fr[None, :, None] * ray_direction(th)[:, None, :]).reshape(-1, 2)
    lim = float(np.max(np.abs(V))) + grid_step
    g = np.arange(-lim, lim + grid_step, grid_step)
    G = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    rg = np.hypot(G[:, 0], G[:, 1])
    inside = rg < shrink * polyline_radial(V, np.arctan2(G[:, 1], G[:, 0]))
    P = np.vstack([np.zeros((1, 2)), P1, G[inside]])
    max_re = np.empty(len(P))
    for s in range(0, len(P), chunk):
        Q = P[s:s + chunk]
        X, ok = connected_equilibria(cl, Q)
        ev = np.linalg.eigvals(batch_jacobian(cl, X, Q))
        mr = ev.real.max(axis=1)
        max_re[s:s + chunk] = np.where(ok, mr, np.inf)
    bad = -max_re <= tol_decay
    finite = max_re[np.isfinite(max_re)]
    return Certification(len(P), float(-np.max(finite)) if finite.size else float("nan"), P[bad],
                         not bool(bad.any()), {"n_rays": n_rays, "n_radial": n_radial, "grid_step": grid_step,
                                               "shrink": shrink})
