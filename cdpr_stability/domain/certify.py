"""Interior certification: continuation only finds the boundary; here the interior is sampled.

Samples: the ray of every boundary vertex, from the centre to 0.995 r_U, plus a Cartesian grid inside
U.  At each sample the equilibrium CONNECTED TO THE CENTRE is needed: all rays are continued outward
together (batched Newton with a secant predictor and clipped steps) with the rays' step rule
(:func:`._batch.step_rule`: a step never covers more than half the distance at which an eigenvalue's
real part, by its last slope, would reach the axis, so an unstable sliver that a fixed radial grid
steps over is walked into), through checkpoints at fixed fractions of r_U, and each grid point is solved
by Newton from the nearest checkpoint.  Jacobians by complex step through ``ClosedLoop.rhs`` and
eigenvalues (``np.linalg.eigvals`` on the stack) at every march point and grid point.  Decay rate
σ = −max Re λ.  A pocket = a sample with σ ≤ tol_decay, or where the connected branch is lost.

The whole disc of directions is always sampled (no symmetry reduction: the certification is the check
that does not trust the boundary computation).  :func:`certify_pointwise` is the same certification
sample by sample (scalar Newton homotopy, one eigenvalue problem per sample): the baseline of
``bench/bench_domain.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import ClosedLoop, EquilibriumNotFoundError
from ._batch import (H_MIN, RETRY_CUT, STEP_FRACTION, batch_jacobian, batch_newton, batch_real_parts,
                     centre_det_sign, sorted_real_parts, step_rule)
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


#: Newton iterations of a march step (a root converges in 3-5; a slower row is failing: its step is cut)
NEWTON_ITER = 8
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


def march_vertex_rays(cl: ClosedLoop, theta: np.ndarray, r_end: np.ndarray, fractions: np.ndarray
                      ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(points, max Re λ per ray, the q where it is reached, X at the checkpoints (R, F, n), on the branch
    there (R, F)): every ray θ_i marched from the centre to r_end_i · fractions[-1] with the step rule of
    the rays (:func:`._batch.step_rule` on −Re λ_k: at most STEP_FRACTION of the distance at which a real
    part would reach 0 by its last slope, at most doubling, at most one checkpoint interval), landing on
    every checkpoint r_end_i · fractions_j; Newton from the last point with a secant predictor (same
    branch: a jump below 20 intervals, det ∂f/∂x of the centre's sign; a failing step is cut by RETRY_CUT
    down to H_MIN·r_end before the branch counts as lost).  The eigenvalues at every march point: an
    unstable sliver between two fixed fractions (2 mm deep over ~1° at PD ω0 = 2.03) is seen wherever
    the slope of a real part announces it.  A ray stops at its first unstable point; max Re λ = inf (at
    the q where it was lost) on a ray whose branch is lost."""
    theta = np.asarray(theta, float)
    r_end = np.asarray(r_end, float)
    fr = np.asarray(fractions, float)
    N, n, F = theta.size, cl.n_states, fr.size
    e = ray_direction(theta)
    sign0 = centre_det_sign(cl)
    h_max = r_end * fr[0]
    h_min = H_MIN * r_end
    X, V = np.zeros((N, n)), np.zeros((N, n))
    Xc, okc = np.zeros((N, F, n)), np.zeros((N, F), dtype=bool)
    r = np.zeros(N)
    nxt = np.zeros(N, dtype=int)             # the next checkpoint of each ray
    h = 0.5 * h_max
    M = np.tile(-batch_real_parts(cl, np.zeros((1, n)), np.zeros((1, 2)))[0], (N, 1))
    worst = np.full(N, -np.inf)
    worst_q = np.zeros((N, 2))
    alive = r_end > 0
    points = 0
    while alive.any():
        ii = np.flatnonzero(alive)
        stop = r_end[ii] * fr[nxt[ii]]
        # land on the checkpoint when the step would leave less than a quarter step before it (a sliver
        # of a step makes the margins' slopes rounding noise)
        rr = np.where(r[ii] + 1.25 * h[ii] >= stop, stop, r[ii] + h[ii])
        hh = rr - r[ii]
        Q = rr[:, None] * e[ii]
        Xn, ok = batch_newton(cl, X[ii] + V[ii] * hh[:, None], Q, max_step=0.05, max_iter=NEWTON_ITER)
        ok &= np.hypot(Xn[:, 0] - X[ii, 0], Xn[:, 1] - X[ii, 1]) < 20 * h_max[ii]
        re = np.zeros((ii.size, n))
        if ok.any():
            # det ∂f/∂x = Π λ: the branch test from the eigenvalues the certification needs anyway
            o = np.flatnonzero(ok)
            re[o], _im, det = sorted_real_parts(np.linalg.eigvals(batch_jacobian(cl, Xn[o], Q[o])))
            ok[o[np.sign(det) != sign0]] = False
        retry = ~ok & (hh > h_min[ii] * (1 + 1e-9))
        h[ii[retry]] = np.maximum(hh[retry] * RETRY_CUT, h_min[ii[retry]])
        lost = ~ok & ~retry
        worst[ii[lost]] = np.inf
        worst_q[ii[lost]] = Q[lost]
        alive[ii[lost]] = False
        g = np.flatnonzero(ok)
        if not g.size:
            continue
        k = ii[g]
        re = re[g]
        points += g.size
        up = re[:, 0] > worst[k]
        worst[k[up]], worst_q[k[up]] = re[up, 0], Q[g[up]]
        rule = step_rule(M[k], -re, hh[g], STEP_FRACTION)
        h[k] = np.maximum(np.minimum.reduce([rule, 2.0 * np.maximum(hh[g], h[k]), h_max[k]]), h_min[k])
        V[k] = (Xn[g] - X[k]) / hh[g, None]
        X[k], r[k], M[k] = Xn[g], rr[g], -re
        at = rr[g] >= stop[g]
        ka = k[at]
        Xc[ka, nxt[ka]], okc[ka, nxt[ka]] = Xn[g[at]], True
        nxt[ka] += 1
        alive[k[(re[:, 0] >= 0) | (nxt[k] >= F)]] = False
    return points, worst, worst_q, Xc, okc


def _vertex_directions(V: np.ndarray, at_least: int, at_most: int) -> np.ndarray:
    """The boundary vertices' polar angles, sorted (one per bin of 2π / ``at_most``),
    with a uniform set of ``at_least`` directions added when there are fewer vertices than that."""
    th = np.sort(np.arctan2(V[:, 1], V[:, 0]))
    if th.size > at_most:
        # one vertex per angular bin of 2π / at_most (centred on the rays' uniform grid): a dense stretch
        # (a refined corner, a traced curve's fine steps) is thinned, the rest kept
        _, first = np.unique(np.rint((th + np.pi) / (2 * np.pi) * at_most).astype(int) % at_most, return_index=True)
        th = th[first]
    if th.size < at_least:
        th = np.unique(np.concatenate([th, np.linspace(-np.pi, np.pi, at_least, endpoint=False)]))
    return th


def grid_inside(V: np.ndarray, r_of, grid_step: float, shrink: float) -> np.ndarray:
    """The points (M, 2) of the Cartesian grid of step ``grid_step`` with |q| < shrink · r_of(arg q),
    on a square that covers the polyline V."""
    lim = float(np.max(np.abs(V))) + grid_step
    g = np.arange(-lim, lim + grid_step, grid_step)
    G = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    return G[np.hypot(G[:, 0], G[:, 1]) < shrink * r_of(np.arctan2(G[:, 1], G[:, 0]))]


#: at most this many boundary-vertex directions are marched (the rays domain's own 0.5° grid)
MAX_VERTEX_RAYS = 720


def certify_interior(cl: ClosedLoop, boundary_vertices: np.ndarray, *, n_rays: int = 180, n_radial: int = 30,
                     grid_step: float = 0.01, shrink: float = 0.995, tol_decay: float = 0.0,
                     chunk: int = 20000) -> Certification:
    """Sample U (given by its closed star-shaped polyline) and report min decay rate and pockets: the ray
    of every boundary vertex (at least ``n_rays`` directions, at most :data:`MAX_VERTEX_RAYS`) marched
    with the step rule to ``shrink`` · r_U (:func:`march_vertex_rays`, checkpoints at ``n_radial``
    fractions), and a Cartesian grid inside U, each grid point by Newton from the nearest checkpoint."""
    from .boundary import polyline_radial

    V = np.asarray(boundary_vertices, dtype=float)
    n = cl.n_states
    th = _vertex_directions(V, n_rays, MAX_VERTEX_RAYS)
    rU = polyline_radial(V, th)
    fr = np.linspace(0.0, shrink, n_radial + 1)[1:]
    points, worst, worst_q, Xr, okr = march_vertex_rays(cl, th, rU, fr)
    G = grid_inside(V, lambda t: polyline_radial(V, t), grid_step, shrink)
    # grid points: Newton from the nearest checkpoint (nearest direction, nearest radial fraction)
    if len(G):
        tg = np.arctan2(G[:, 1], G[:, 0])
        k = np.searchsorted(th, tg) % len(th)
        km = (k - 1) % len(th)
        gap = lambda a: np.abs((tg - th[a] + np.pi) % (2 * np.pi) - np.pi)  # noqa: E731
        i = np.where(gap(k) < gap(km), k, km)
        f = np.hypot(G[:, 0], G[:, 1]) / np.maximum(rU[i], 1e-300)
        j = np.clip(np.rint(f / fr[0]).astype(int) - 1, 0, n_radial - 1)
        near = (f < 0.5 * fr[0])
        X0 = np.where(near[:, None], 0.0, Xr[i, j])
        Xg, okg = batch_newton(cl, X0, G, max_step=0.05)
        okg &= okr[i, j] | near
        okg &= np.hypot(Xg[:, 0] - X0[:, 0], Xg[:, 1] - X0[:, 1]) < 0.05 + 1e-9
        if not okg.all():
            # where the equilibrium moves much faster than the reference (near a winder: dq/dq_r ≫ 1) the
            # jump from the checkpoint is too far; those points get a finer homotopy from the centre of
            # their own (a point that still fails stays a pocket)
            bad = np.flatnonzero(~okg)
            Xg[bad], okg[bad] = connected_equilibria(cl, G[bad], n_steps=RETRY_STEPS)
    else:
        Xg, okg = np.zeros((0, n)), np.zeros(0, dtype=bool)
    max_g = np.empty(len(G))
    for s in range(0, len(G), chunk):
        ev = np.linalg.eigvals(batch_jacobian(cl, Xg[s:s + chunk], G[s:s + chunk]))
        max_g[s:s + chunk] = ev.real.max(axis=1)
    max_g = np.where(okg, max_g, np.inf)
    centre = float(np.max(np.linalg.eigvals(batch_jacobian(cl, np.zeros((1, n)), np.zeros((1, 2)))).real))
    return _result(np.vstack([np.zeros((1, 2)), worst_q, G]), np.concatenate([[centre], worst, max_g]), tol_decay,
                   {"n_rays": int(len(th)), "n_radial": n_radial, "grid_step": grid_step, "shrink": shrink,
                    "ray_points": int(points)},
                   extra_samples=points - len(th))


def _result(P, max_re, tol_decay, grid, extra_samples: int = 0) -> Certification:
    bad = -max_re <= tol_decay
    finite = max_re[np.isfinite(max_re)]
    return Certification(len(P) + extra_samples, float(-np.max(finite)) if finite.size else float("nan"), P[bad],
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
