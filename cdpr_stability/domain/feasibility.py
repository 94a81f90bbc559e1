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
from ._batch import batch_newton, centre_det_sign, newton_jacobian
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


#: End search: the bracket (last point on the branch, first point off it) is cut into this many equal
#: parts per round, all tried at once (one batched Newton), so it shrinks 8x per round, not 2x.
END_SPLIT = 8
#: Newton iterations per point: a root converges in 3-5 from the previous point; a row that needs more is
#: off the branch (beyond a fold) and would hold the whole batch
NEWTON_ITER = 8


def scan_feasibility(cl: ClosedLoop, theta: np.ndarray, *, r_cap: np.ndarray | float = 1.0, dr: float = 0.004,
                     gamma_min: float = 0.0, tol: float = 1e-10) -> RadialScan:
    """March r = 0, dr, 2dr, … ≤ r_cap(θ) on all rays at once (Newton from the previous point, clipped
    steps so it stays on the connected branch); bracket the first sign change of T and W; bisect.

    Where Newton fails (the branch ends at a fold in (r_prev, r_fail]), the end is searched by
    :data:`END_SPLIT`-section: the points r_prev + j (r_fail − r_prev)/K, j = 1 … K−1, are solved together
    from x(r_prev); the branch is followed to the last of the leading successes and the bracket shrinks to
    the next part, until it is below 1e-9·max r_cap (the constraints are checked at every point on the way,
    so right up to the branch's end)."""
    theta = np.asarray(theta, dtype=float)
    N = theta.size
    e = ray_direction(theta)
    r_cap = np.broadcast_to(np.asarray(r_cap, dtype=float), (N,)).copy()
    X = np.zeros((N, cl.n_states))
    # dx/dr from the last two march points: the marching rows' Newton starts from the secant predictor
    # x + V dr (an O(dr²) error: fewer iterations than from x(r_prev)); the end searches do not use it
    # (near a fold it can overshoot to the sibling branch), and a marching row it fails is solved again
    # from x(r_prev) in the next round (``plain``), so a predictor's failure never counts as the branch's end
    V = np.zeros_like(X)
    plain = np.zeros(N, dtype=bool)
    r_prev = np.zeros(N)
    r_fail = np.full(N, np.inf)       # the branch is known to end before this radius (inf: not yet)
    alive = np.ones(N, dtype=bool)
    r_end = r_cap.copy()
    brackets = {"t": [np.full(N, np.nan), np.full(N, np.nan)], "w": [np.full(N, np.nan), np.full(N, np.nan)]}
    X_lo = {"t": np.zeros_like(X), "w": np.zeros_like(X)}
    open_ = {"t": np.ones(N, dtype=bool), "w": np.ones(N, dtype=bool)}
    sign0 = centre_det_sign(cl)
    end_tol = 1e-9 * max(float(np.max(r_cap)), 1e-12)
    frac = np.arange(1, END_SPLIT) / END_SPLIT
    while alive.any():
        idx = np.flatnonzero(alive)
        search = np.isfinite(r_fail[idx])
        groups = [(ii, C) for ii, C in ((idx[~search], 1), (idx[search], END_SPLIT - 1)) if ii.size]
        rcs = []
        for ii, C in groups:
            if C == 1:
                rcs.append(np.minimum(r_prev[ii] + dr, r_cap[ii])[:, None])
            else:
                rcs.append(r_prev[ii, None] + (r_fail[ii] - r_prev[ii])[:, None] * frac[None, :])
        # one batched Newton for the marching rays and the end searches together
        rows = np.concatenate([np.repeat(ii, C) for ii, C in groups])
        rflat = np.concatenate([rc.reshape(-1) for rc in rcs])
        Qc = rflat[:, None] * e[rows]
        predicted = np.concatenate([np.full(ii.size * C, C == 1) for ii, C in groups]) & ~plain[rows]
        X0 = np.where(predicted[:, None], X[rows] + V[rows] * (rflat - r_prev[rows])[:, None], X[rows])
        Xn, ok = batch_newton(cl, X0, Qc, max_step=dr * 5, max_iter=NEWTON_ITER)
        ok &= np.hypot(Xn[:, 0] - X[rows, 0], Xn[:, 1] - X[rows, 1]) < 20 * dr
        # same branch: det ∂f/∂x keeps the sign it has at the centre (it changes at the fold where the
        # connected branch ends, and is opposite on the sibling branch beyond it)
        if ok.any():
            ok[ok] &= np.sign(np.linalg.det(newton_jacobian(cl, Xn[ok], Qc[ok]))) == sign0
        t_all, w_all = _constraints(cl, Xn, Qc, gamma_min)
        at = 0
        for (ii, C), rc in zip(groups, rcs):
            sl = slice(at, at + ii.size * C)
            at += ii.size * C
            Xc, okc = Xn[sl].reshape(ii.size, C, -1), ok[sl].reshape(ii.size, C)
            on = np.cumprod(okc, axis=1).astype(bool)            # the leading successes: on the branch
            for key, val in (("t", t_all[sl]), ("w", w_all[sl])):
                hit = on & (val.reshape(ii.size, C) <= 0) & open_[key][ii, None]
                has = hit.any(axis=1)
                if has.any():
                    k = np.flatnonzero(has)
                    j = np.argmax(hit[k], axis=1)
                    jj = np.maximum(j - 1, 0)
                    rr = ii[k]
                    brackets[key][0][rr] = np.where(j > 0, rc[k, jj], r_prev[rr])
                    brackets[key][1][rr] = rc[k, j]
                    X_lo[key][rr] = np.where((j > 0)[:, None], Xc[k, jj], X[rr])
                    open_[key][rr] = False
            nk = on.sum(axis=1)
            k = np.flatnonzero(nk > 0)
            rk = rc[k, nk[k] - 1]
            plain[ii[k]] = False
            V[ii[k]] = (Xc[k, nk[k] - 1] - X[ii[k]]) / (rk - r_prev[ii[k]])[:, None]
            X[ii[k]], r_prev[ii[k]] = Xc[k, nk[k] - 1], rk
            k = np.flatnonzero(nk < C)
            if C == 1:
                # a failure from the predictor: the same step again from x(r_prev), not yet an end
                retry = predicted[sl][k]
                plain[ii[k[retry]]] = True
                k = k[~retry]
            r_fail[ii[k]] = rc[k, nk[k]]
        reached = idx[np.isinf(r_fail[idx]) & (r_prev[idx] >= r_cap[idx])]
        alive[reached] = False
        dead = idx[r_fail[idx] - r_prev[idx] < end_tol]
        r_end[dead] = r_prev[dead]
        alive[dead] = False
        alive &= open_["t"] | open_["w"]
    # both bisections in one batched Newton per round (rows are independent: the same iterates as two
    # separate loops); each key stops when its own widest bracket is below tol, as it would alone
    bis = {}
    for key in ("t", "w"):
        ii = np.flatnonzero(np.isfinite(brackets[key][0]))
        if ii.size:
            bis[key] = [ii, brackets[key][0][ii].copy(), brackets[key][1][ii].copy(), X_lo[key][ii].copy()]
    while True:
        keys = [key for key, (ii, a, b, Xa) in bis.items() if np.max(b - a) > tol]
        if not keys:
            break
        ii = np.concatenate([bis[key][0] for key in keys])
        c = np.concatenate([0.5 * (bis[key][1] + bis[key][2]) for key in keys])
        Qb = c[:, None] * e[ii]
        Xc, ok = batch_newton(cl, np.concatenate([bis[key][3] for key in keys]), Qb, max_step=dr, max_iter=NEWTON_ITER)
        t, w = _constraints(cl, Xc, Qb, gamma_min)
        at = 0
        for key in keys:
            _ii, a, b, Xa = bis[key]
            sl = slice(at, at + a.size)
            at += a.size
            feas = ok[sl] & ((t if key == "t" else w)[sl] > 0)
            bis[key][1] = np.where(feas, c[sl], a)
            bis[key][3] = np.where(feas[:, None], Xc[sl], Xa)
            bis[key][2] = np.where(feas, b, c[sl])
    out = {}
    for key in ("t", "w"):
        out[key] = np.full(N, np.inf)
        if key in bis:
            ii, a, b, _Xa = bis[key]
            out[key][ii] = 0.5 * (a + b)
    return RadialScan(theta, out["t"], out["w"], r_end)
