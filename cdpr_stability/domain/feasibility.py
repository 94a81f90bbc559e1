"""Tension feasibility and workspace boundaries in the reference plane, per direction by bisection.

T(q_r) = min_k Γ_k(x*(q_r), q_r) − Γ_min ≥ 0   and   W(q_r) = min_k edge_k(q*(q_r)) > 0,
x* the equilibrium connected to the centre.  Both are minima of three smooth functions, so their zero
sets have corners where the active cable / edge switches; a curve continuation would have to switch
between three smooth curves at each corner, whereas a radial bisection per direction is exact at the
corners, trivially vectorised (all directions march together, batched Newton) and costs ~0.1 s.
Hence bisection, not continuation, for these two boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ClosedLoop
from ..model.geometry import edge_distances
from ._batch import batch_newton, newton_jacobian
from .kinds import ray_direction


@dataclass
class RadialScan:
    """Per direction θ_i: r where each constraint is first violated (inf: not before ``r_end``),
    and ``r_end`` where the centre-connected branch stops being followed (fold, cap)."""

    theta: np.ndarray
    r_tension: np.ndarray
    r_workspace: np.ndarray
    r_end: np.ndarray


def _constraints(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray, gamma_min: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.min(cl.winding_torques(X, Q), axis=1) - gamma_min
    w = np.min(edge_distances(X[:, 0:2], cl.winders), axis=1)
    return t, w


def scan_feasibility(cl: ClosedLoop, theta: np.ndarray, *, r_cap: np.ndarray | float = 1.0, dr: float = 0.004,
                     gamma_min: float = 0.0, tol: float = 1e-10) -> RadialScan:
    """March r = 0, dr, 2dr, … ≤ r_cap(θ) on all rays at once (Newton from the previous point, clipped
    steps so it stays on the connected branch); bracket the first sign change of T and W; bisect."""
    theta = np.asarray(theta, dtype=float)
    N = theta.size
    e = ray_direction(theta)
    r_cap = np.broadcast_to(np.asarray(r_cap, dtype=float), (N,)).copy()
    X = np.zeros((N, cl.n_states))
    r_prev = np.zeros(N)
    alive = np.ones(N, dtype=bool)
    r_end = r_cap.copy()
    brackets = {"t": [np.full(N, np.nan), np.full(N, np.nan)], "w": [np.full(N, np.nan), np.full(N, np.nan)]}
    X_lo = {"t": np.zeros_like(X), "w": np.zeros_like(X)}
    open_ = {"t": np.ones(N, dtype=bool), "w": np.ones(N, dtype=bool)}
    sign0 = np.sign(np.linalg.det(cl.jacobian_state(np.zeros(cl.n_states), np.zeros(2))))
    step = np.full(N, float(dr))
    end_tol = 1e-9 * max(float(np.max(r_cap)), 1e-12)
    while alive.any():
        idx = np.flatnonzero(alive)
        r = np.minimum(r_prev[idx] + step[idx], r_cap[idx])
        Xn, ok = batch_newton(cl, X[idx], r[:, None] * e[idx], max_step=dr * 5)
        ok &= np.hypot(Xn[:, 0] - X[idx, 0], Xn[:, 1] - X[idx, 1]) < 20 * dr
        # same branch: det ∂f/∂x keeps the sign it has at the centre (it changes at the fold where the
        # connected branch ends, and is opposite on the sibling branch beyond it)
        if ok.any():
            ok[ok] &= np.sign(np.linalg.det(newton_jacobian(cl, Xn[ok], r[ok, None] * e[idx[ok]]))) == sign0
        t, w = _constraints(cl, Xn, r[:, None] * e[idx], gamma_min)
        for key, val in (("t", t), ("w", w)):
            hit = open_[key][idx] & ok & (val <= 0)
            ii = idx[hit]
            brackets[key][0][ii] = r_prev[ii]
            brackets[key][1][ii] = r[hit]
            X_lo[key][ii] = X[ii]
            open_[key][ii] = False
        # Newton failed: the branch ends (fold) between r_prev and r.  Halve the step until it is below
        # end_tol, so that the constraints are checked right up to the branch's end.
        fail = idx[~ok]
        step[fail] *= 0.5
        dead = fail[step[fail] < end_tol]
        r_end[dead] = r_prev[dead]
        alive[dead] = False
        good = idx[ok]
        X[good], r_prev[good] = Xn[ok], r[ok]
        alive[idx[ok & (r >= r_cap[idx])]] = False
        alive &= open_["t"] | open_["w"]
    out = {}
    for key in ("t", "w"):
        lo, hi = brackets[key]
        res = np.full(N, np.inf)
        m = np.isfinite(lo)
        if m.any():
            ii = np.flatnonzero(m)
            a, b, Xa = lo[ii].copy(), hi[ii].copy(), X_lo[key][ii].copy()
            while np.max(b - a) > tol:
                c = 0.5 * (a + b)
                Xc, ok = batch_newton(cl, Xa, c[:, None] * e[ii], max_step=dr)
                t, w = _constraints(cl, Xc, c[:, None] * e[ii], gamma_min)
                val = t if key == "t" else w
                feas = ok & (val > 0)
                a = np.where(feas, c, a)
                Xa = np.where(feas[:, None], Xc, Xa)
                b = np.where(feas, b, c)
            res[ii] = 0.5 * (a + b)
        out[key] = res
    return RadialScan(theta, out["t"], out["w"], r_end)
