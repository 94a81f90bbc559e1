"""Interior certification: continuation only finds the boundary; here the interior is sampled.

Samples: ``n_rays`` rays at fractions of r_U(θ), plus a Cartesian grid inside U.  At each sample the
equilibrium CONNECTED TO THE CENTRE is needed: all rays are continued outward together (batched
Newton with a secant predictor and clipped steps, one radial step per fraction), and each grid point
is solved by Newton from the equilibrium of the nearest ray sample.  Then all Jacobians (complex step
through ``ClosedLoop.rhs``, broadcast) and all eigenvalues (``np.linalg.eigvals`` on the stack) at once.
Decay rate σ = −max Re λ.  A pocket = a sample with σ ≤ tol_decay, or where the connected branch is lost.

The whole disc of directions is always sampled (no symmetry reduction: the certification is the check
that does not trust the boundary computation).  :func:`certify_pointwise` is the same certification
sample by sample (scalar Newton homotopy, one eigenvalue problem per sample): the baseline of
``bench/bench_domain.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import ClosedLoop, EquilibriumNotFoundError
from ._batch import batch_jacobian, batch_newton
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


#: homotopy steps of the second try for the samples the fast pass could not follow
RETRY_STEPS = 60


def connected_equilibria(cl: ClosedLoop, Q: np.ndarray, n_steps: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """x*(q) for each target q by homotopy q(s) = s q, s = 1/n … 1 from the centre (batched Newton,
    secant predictor)."""
    Q = np.asarray(Q, dtype=float)
    X = np.zeros((Q.shape[0], cl.n_states))
    Xp = X.copy()
    ok = np.ones(Q.shape[0], dtype=bool)
    for j in range(1, n_steps + 1):
        pred = X + (X - Xp) if j > 1 else X
        Xn, conv = batch_newton(cl, pred, Q * (j / n_steps), max_step=0.05)
        jump = np.hypot(Xn[:, 0] - X[:, 0], Xn[:, 1] - X[:, 1]) > 0.2
        ok &= conv & ~jump
        Xp, X = X, np.where(ok[:, None], Xn, X)
    return X, ok


def sample_points(V: np.ndarray, r_of, *, n_rays: int, n_radial: int, grid_step: float, shrink: float):
    """(ray samples (n_rays, n_radial, 2), grid samples inside (M, 2), θ of the rays, r_U on the rays)."""
    th = np.linspace(-np.pi, np.pi, n_rays, endpoint=False)
    rU = r_of(th)
    fr = np.linspace(0.0, shrink, n_radial + 1)[1:]
    P1 = rU[:, None, None] * fr[None, :, None] * ray_direction(th)[:, None, :]
    lim = float(np.max(np.abs(V))) + grid_step
    g = np.arange(-lim, lim + grid_step, grid_step)
    G = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    rg = np.hypot(G[:, 0], G[:, 1])
    inside = rg < shrink * r_of(np.arctan2(G[:, 1], G[:, 0]))
    return P1, G[inside], th, rU, fr


def certify_interior(cl: ClosedLoop, boundary_vertices: np.ndarray, *, n_rays: int = 180, n_radial: int = 30,
                     grid_step: float = 0.01, shrink: float = 0.995, tol_decay: float = 0.0,
                     chunk: int = 20000) -> Certification:
    """Sample U (given by its closed star-shaped polyline) and report min decay rate and pockets."""
    from .boundary import polyline_radial

    V = np.asarray(boundary_vertices, dtype=float)
    P1, G, th, rU, fr = sample_points(V, lambda t: polyline_radial(V, t), n_rays=n_rays, n_radial=n_radial,
                                      grid_step=grid_step, shrink=shrink)
    n = cl.n_states
    R = len(th)
    Xr = np.zeros((R, n_radial, n))
    okr = np.ones((R, n_radial), dtype=bool)
    X, Xp = np.zeros((R, n)), np.zeros((R, n))
    alive = np.ones(R, dtype=bool)
    step = rU * (fr[1] - fr[0]) if n_radial > 1 else rU
    for j in range(n_radial):
        pred = X + (X - Xp) if j > 0 else X
        Xn, conv = batch_newton(cl, pred, P1[:, j], max_step=0.05)
        jump = np.hypot(Xn[:, 0] - X[:, 0], Xn[:, 1] - X[:, 1]) > 20 * step + 1e-9
        alive &= conv & ~jump
        Xp, X = X, np.where(alive[:, None], Xn, X)
        Xr[:, j], okr[:, j] = X, alive
    # grid points: Newton from the nearest ray sample (same direction index, nearest radial fraction)
    if len(G):
        tg = np.arctan2(G[:, 1], G[:, 0])
        i = np.rint((tg + np.pi) / (2 * np.pi) * n_rays).astype(int) % n_rays
        f = np.hypot(G[:, 0], G[:, 1]) / np.maximum(rU[i], 1e-300)
        j = np.clip(np.rint(f / fr[0]).astype(int) - 1, 0, n_radial - 1)
        near = (f < 0.5 * fr[0])
        X0 = np.where(near[:, None], 0.0, Xr[i, j])
        Xg, okg = batch_newton(cl, X0, G, max_step=0.05)
        okg &= okr[i, j] | near
        okg &= np.hypot(Xg[:, 0] - X0[:, 0], Xg[:, 1] - X0[:, 1]) < 0.05 + 1e-9
    else:
        Xg, okg = np.zeros((0, n)), np.zeros(0, dtype=bool)
    P = np.vstack([np.zeros((1, 2)), P1.reshape(-1, 2), G])
    X = np.vstack([np.zeros((1, n)), Xr.reshape(-1, n), Xg])
    ok = np.concatenate([[True], okr.reshape(-1), okg])
    if not ok.all():
        # where the equilibrium moves much faster than the reference (near a winder: dq/dq_r ≫ 1) the
        # samples' steps above jump too far; those samples get a finer homotopy from the centre of
        # their own (a sample that still fails stays a pocket)
        bad = np.flatnonzero(~ok)
        Xb, okb = connected_equilibria(cl, P[bad], n_steps=RETRY_STEPS)
        X[bad], ok[bad] = Xb, okb
    max_re = np.empty(len(P))
    for s in range(0, len(P), chunk):
        ev = np.linalg.eigvals(batch_jacobian(cl, X[s:s + chunk], P[s:s + chunk]))
        max_re[s:s + chunk] = ev.real.max(axis=1)
    max_re = np.where(ok, max_re, np.inf)
    return _result(P, max_re, tol_decay, {"n_rays": n_rays, "n_radial": n_radial, "grid_step": grid_step,
                                          "shrink": shrink})


def _result(P, max_re, tol_decay, grid) -> Certification:
    bad = -max_re <= tol_decay
    finite = max_re[np.isfinite(max_re)]
    return Certification(len(P), float(-np.max(finite)) if finite.size else float("nan"), P[bad],
                         not bool(bad.any()), grid)


def certify_pointwise(cl: ClosedLoop, P: np.ndarray, n_steps: int = 10, tol_decay: float = 0.0) -> Certification:
    """Baseline: each sample on its own (scalar Newton homotopy from the centre, then its eigenvalues)."""
    max_re = np.empty(len(P))
    for k, q in enumerate(np.asarray(P, dtype=float)):
        x = np.zeros(cl.n_states)
        try:
            for j in range(1, n_steps + 1):
                x = cl.solve_equilibrium(q * (j / n_steps), guess=x)
            max_re[k] = float(np.max(cl.eigenvalues(x, q).real))
        except EquilibriumNotFoundError:
            max_re[k] = np.inf
    return _result(P, max_re, tol_decay, {"pointwise": True})
