"""The usable domain from rays from the centre, for configurations whose stability boundary cannot be
traced as one closed curve inside the winder triangle (no loss of stability before a tension or workspace
limit, a Hopf / fold curve leaving the triangle or running into a winder, an equilibrium branch ending at
a winder where the model is singular).

For each direction φ the centre-connected equilibrium x(r) of f(x, r e(φ)) = 0 is marched outward (batched
Newton from the previous point, same branch = same sign of det ∂f/∂x as at the centre) and

    r*(φ) = inf{ r : max Re λ(∂f/∂x) ≥ 0,  or min_k Γ_k − Γ_min ≤ 0,  or min_j edge_j(q(r)) ≤ 0,
                 or the branch is lost }

is bracketed by the first failing march step and bisected (all rays together) to :data:`R_TOL` relative.
The steps are chosen per ray (:func:`march_rays`): from R_FIRST·size, at most doubling, at most dr, and
never more than :data:`STEP_FRACTION` of the distance at which any margin that must stay positive
(−Re λ_k of every eigenvalue, the torque margin, the edge distance), extrapolated from its last slope,
would reach zero: a crossing is approached geometrically, not stepped over, and a domain much smaller
than dr is marched, not jumped.
The binding constraint at r* labels the vertex: TENSION, WORKSPACE (the equilibrium position on an edge,
or the branch ending at a winder, where the model is singular: d_k → 0), HOPF (the crossing eigenvalue is
complex), BRANCH_POINT (real, the branch goes on) or FOLD (real, the branch ends away from a winder).

The polygon r*(φ) e(φ) is the part of U seen from the centre (star-shaped): each ray's segment [0, r*) is
stable and feasible at every march point, and between them by the step rule (an unstable interval that
no margin's slope announces, shorter than a step, is the rule's blind spot; the interior certification
marches every vertex's ray again, with the same rule).  Between two directions with different kinds the
interval is cut into :data:`KIND_SPLIT` parts, :data:`KIND_REFINE` rounds, so a corner is resolved to
2π / (N · KIND_SPLIT^rounds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ClosedLoop
from ..model.geometry import edge_distances
from ._batch import (H_MIN, Q_STEPS, RETRY_CUT, STEP_FRACTION, batch_max_real, batch_newton, centre_det_sign,
                     newton_jacobian, sorted_real_parts, step_rule)
from .kinds import BoundaryKind, ray_direction
from .margin import triangle_exit_radius
from .rays import ORACLE_RESIDUAL
from .symmetry import detect_symmetry

#: relative bracket of r* after bisection
R_TOL = 1e-9
#: the march's first step, relative to the triangle's size
R_FIRST = 1e-5
#: rounds of refinement in φ between two directions of different kinds, each cutting the interval into
#: KIND_SPLIT parts: a switch is resolved to 2π / (N · KIND_SPLIT^KIND_REFINE) (1/64 of the grid's step)
KIND_REFINE = 2
KIND_SPLIT = 8
#: Newton's residual target (2-norm) in the march: below :data:`.rays.ORACLE_RESIDUAL`, which a point
#: must meet to count as an equilibrium
NEWTON_TOL = 1e-13
#: Newton iterations of a march step: from the secant predictor a root converges in 3-5; a row that needs
#: more is failing (beyond a fold, off the branch) and would hold the whole batch, so it stops and its
#: step is cut and retried (or, in the bisection, counts as beyond r*)
NEWTON_ITER = 8
#: relative distance past r_hi where the binding constraint is judged (:func:`classify_ends`)
PROBE = 1e-6
#: a branch lost closer than this to a winder (relative to the triangle's size) ends at the winder: there
#: Newton's convergence depends on rounding (∂f/∂x is singular at d_k = 0; PD ω0 = 1.2 at 63°: the same
#: ray is followed to 4e-8 of A1 alone and lost at 2.3e-3 of it in a batch), and a fold that close to a
#: winder is within the same distance of the workspace's end anyway
WINDER_BAND = 1e-2
#: an equilibrium closer than this to an edge (relative to the triangle's size) is on it
EDGE_TOL = 1e-6
#: |Im λ| above which the crossing eigenvalue is complex (Hopf) [rad/s]
IM_TOL = 1e-6


@dataclass
class RayDomain:
    """Radial data of the ray-built usable domain (θ increasing in [−π, π))."""

    theta: np.ndarray
    r: np.ndarray             # r*(θ)
    kinds: np.ndarray         # what binds at r*
    r_stable: np.ndarray      # first loss of stability or end of the branch (inf: neither before r*)
    r_tension: np.ndarray     # r* where TENSION binds, else inf
    r_workspace: np.ndarray   # r* where WORKSPACE binds, else inf
    stable_kinds: np.ndarray  # stability kind per direction (the nearest direction's where none binds)
    r_stable_cap: np.ndarray  # first loss of stability or branch end, capped at the triangle (stable polygon)
    #: the ray was marched from the centre and every march point up to the cap (1.001 × the triangle's exit
    #: radius) was good: the tension and the workspace hold on the whole ray, so its rejection radii
    #: r_T^ray = r_W^ray = inf (:func:`.margin.scan_rejection_radii` need not march it again)
    clear: np.ndarray


def workspace_contact(cl: ClosedLoop, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(on an edge, at a winder) per equilibrium row of X (N, ≥ 2), with size = max_k |A_k|:

        min_j edge_j(x) < EDGE_TOL · size,   min_k |x − A_k| < WINDER_BAND · size.

    The model is singular at a winder (d_k → 0: u_k = (q − A_k)/d_k): a branch that ends there, or on an
    edge, ends at the workspace's limit, not at a fold of the interior (:func:`classify_ends`)."""
    W = np.asarray(cl.winders, float)
    size = float(np.max(np.hypot(*W.T)))
    P = np.asarray(X, float)[:, 0:2]
    on_edge = np.min(edge_distances(P, W), axis=1) < EDGE_TOL * size
    to_winder = np.min(np.hypot(P[:, None, 0] - W[None, :, 0], P[:, None, 1] - W[None, :, 1]), axis=1)
    return on_edge, to_winder < WINDER_BAND * size


def _good(cl: ClosedLoop, X, Q, ok, gamma_min, sign0):
    """(stable & feasible & on the branch, ok, max Re λ, its |Im|, min torque margin, min edge distance,
    the step rule's margins (N, n + 2): −Re λ_k sorted, the torque margin, the edge distance; inf where
    the point is not on the branch)."""
    ok = ok.copy()
    n = X.shape[1]
    re_all, im = np.full((len(Q), n), np.inf), np.zeros(len(Q))
    if ok.any():
        # one Jacobian for the branch test and the eigenvalues (det ∂f/∂x = Π λ: its sign is the branch's)
        i = np.flatnonzero(ok)
        re_i, im_i, det = sorted_real_parts(np.linalg.eigvals(newton_jacobian(cl, X[i], Q[i])))
        same = np.sign(det) == sign0
        ok[i[~same]] = False
        re_all[i[same]], im[i[same]] = re_i[same], im_i[same]
    re = re_all[:, 0]
    t = np.min(cl.winding_torques(X, Q), axis=1) - gamma_min
    w = np.min(edge_distances(X[:, 0:2], cl.winders), axis=1)
    margins = np.concatenate([-re_all, t[:, None], w[:, None]], axis=1)
    margins[~ok] = np.inf
    return ok & (re < 0) & (t > 0) & (w > 0), ok, re, im, t, w, margins


def march_rays(cl: ClosedLoop, theta: np.ndarray, gamma_min: float, *, dr: float = 0.004,
               r_start: np.ndarray | None = None, rel_tol: float = R_TOL
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r_lo, r_hi, X_lo) per ray: the last good and first failing radius (bisected to :data:`R_TOL`;
    r_hi = inf: good up to 1.001 × the triangle's exit radius) and the equilibrium at r_lo.

    ``r_start``: the march starts at these radii (first step dr / 8), the equilibria reached from the
    centre by a homotopy (:func:`.certify.connected_equilibria`) and kept only where they are good (else
    from r = 0): the kind-switch refinement's rays start at 0.8 × the smaller neighbour's r*, the segment
    before it lying between two marched rays (and on the certification's vertex rays).

    Each ray has its own step h: the first R_FIRST·size, then the step rule (:func:`._batch.step_rule`,
    :data:`STEP_FRACTION` of the distance at which −Re λ_k, the torque or the edge margin would reach
    zero by their last slope), at most twice the last step, dr, and :data:`Q_STEPS`·dr / |dq/dr| (Newton's
    basin), at least :data:`H_MIN`·size.  A step whose point is on the branch but not good brackets r*;
    a step where Newton fails (no root, a jump, det ∂f/∂x of the other sign) is cut by :data:`RETRY_CUT`
    and retried, and brackets r* only at the smallest step: a failure from too long a step is not the
    branch's end (PD ω0 = 2.03 at 40°: the march stopped 0.5 mm short of the fold)."""
    theta = np.asarray(theta, dtype=float)
    N = theta.size
    e = ray_direction(theta)
    cap = 1.001 * triangle_exit_radius(cl.winders, theta)
    n = cl.n_states
    sign0 = centre_det_sign(cl)
    X = np.zeros((N, n))
    r_lo = np.zeros(N)
    r_hi = np.full(N, np.nan)
    alive = np.ones(N, dtype=bool)
    scale = float(np.max(cap))
    h_min = H_MIN * scale
    h = np.full(N, R_FIRST * scale)      # the next step of each ray
    # the step rule's margins at the last good point (the centre: the designed poles, the centre torques)
    M = _good(cl, X, np.zeros((N, 2)), np.ones(N, dtype=bool), gamma_min, sign0)[6]
    if r_start is not None:
        from .certify import connected_equilibria
        Q0 = np.asarray(r_start, float)[:, None] * e
        X0, ok0 = connected_equilibria(cl, Q0, n_steps=8)
        g0, *_, M0 = _good(cl, X0, Q0, ok0, gamma_min, sign0)
        X[g0], r_lo[g0], M[g0] = X0[g0], np.asarray(r_start, float)[g0], M0[g0]
        h[g0] = dr / 8

    def good_at(X0, X_from, rr, ee, max_step, max_iter):
        Q = rr[:, None] * ee
        Xn, ok = batch_newton(cl, X0, Q, max_step=max_step, max_iter=max_iter, tol=NEWTON_TOL)
        ok &= np.hypot(Xn[:, 0] - X_from[:, 0], Xn[:, 1] - X_from[:, 1]) < 20 * dr
        # batch_newton accepts 1e-9 after its last iteration: just past the fold of a small domain
        # (r ~ 2e-4 m) that admits near-roots of a branch that has ended (r* 0.3 % too large at PD
        # ω0 = 0.054); true roots converge to ~1e-15
        ok &= np.max(np.abs(cl.rhs(Xn, Q)), axis=1) <= ORACLE_RESIDUAL
        g, on, *_, Mn = _good(cl, Xn, Q, ok, gamma_min, sign0)
        return g, on, Xn, Mn

    V = np.zeros_like(X)                 # dx/dr from the last two march points (secant predictor)
    while alive.any():
        ii = np.flatnonzero(alive)
        # to the cap when less than a quarter step would be left before it (a sliver of a step makes
        # the margins' slopes rounding noise)
        rr = np.where(r_lo[ii] + 1.25 * h[ii] >= cap[ii], cap[ii], r_lo[ii] + h[ii])
        hh = rr - r_lo[ii]
        g, on, Xn, Mn = good_at(X[ii] + V[ii] * hh[:, None], X[ii], rr, e[ii], 5 * dr, NEWTON_ITER)
        if not on.all():
            # the predictor can overshoot where the branch turns fast (near a fold): retry from x(r_lo)
            b = np.flatnonzero(~on)
            g[b], on[b], Xn[b], Mn[b] = good_at(X[ii[b]], X[ii[b]], rr[b], e[ii[b]], 5 * dr, NEWTON_ITER)
        k = ii[g]
        if k.size:
            hk = hh[g]
            rule = step_rule(M[k], Mn[g], hk, STEP_FRACTION)
            speed = np.hypot(Xn[g, 0] - X[k, 0], Xn[g, 1] - X[k, 1]) / hk
            with np.errstate(divide="ignore"):
                basin = Q_STEPS * dr / speed
            h[k] = np.maximum(np.minimum.reduce([rule, 2.0 * hk, np.full(k.size, dr), basin]), h_min)
            V[k] = (Xn[g] - X[k]) / hk[:, None]
            M[k] = Mn[g]
            X[k], r_lo[k] = Xn[g], rr[g]
        # a point on the branch that is not good: r* is in (r_lo, rr]; Newton's failure at a step above
        # the smallest: the step is cut and retried
        retry = ~g & ~on & (hh > h_min * (1 + 1e-9))
        h[ii[retry]] = np.maximum(hh[retry] * RETRY_CUT, h_min)
        end = ~g & ~retry
        r_hi[ii[end]] = rr[end]
        alive[ii[end]] = False
        reached = ii[g & (rr >= cap[ii])]
        r_hi[reached] = np.inf
        alive[reached] = False
    m = np.isfinite(r_hi)
    ii = np.flatnonzero(m)
    while ii.size:
        c = 0.5 * (r_lo[ii] + r_hi[ii])
        # Newton from the last good point (never a predictor: beyond a fold it would pick the sibling)
        g, _on, Xn, _M = good_at(X[ii], X[ii], c, e[ii], 5 * dr, NEWTON_ITER)
        X[ii[g]], r_lo[ii[g]] = Xn[g], c[g]
        r_hi[ii[~g]] = c[~g]
        ii = ii[(r_hi[ii] - r_lo[ii]) > rel_tol * np.maximum(r_lo[ii], R_FIRST * scale)]
    return r_lo, r_hi, X


def classify_ends(cl: ClosedLoop, theta: np.ndarray, r_lo: np.ndarray, r_hi: np.ndarray, X_lo: np.ndarray,
                  gamma_min: float) -> tuple[np.ndarray, np.ndarray]:
    """(kinds, lost): the binding constraint at each ray's end (module docstring), judged at r_hi (1 +
    :data:`PROBE`) by Newton from X_lo, and whether the branch is lost there.  A ray that reached the triangle's exit without
    failing (r_hi = inf) is WORKSPACE."""
    N = len(theta)
    e = ray_direction(theta)
    sign0 = centre_det_sign(cl)
    kinds = np.full(N, int(BoundaryKind.WORKSPACE), dtype=int)
    lost_out = np.zeros(N, dtype=bool)
    f = np.isfinite(r_hi)
    if not f.any():
        return kinds, lost_out
    ii = np.flatnonzero(f)
    # judged a little beyond r_hi: at r_hi itself (1e-9 r past r*) a Hopf's crossing eigenvalue is ~1e-12
    # and Newton's absolute tolerance may leave x(r_lo) unchanged, so nothing would look violated
    Q = (r_hi[ii] * (1 + PROBE))[:, None] * e[ii]
    Xh, conv = batch_newton(cl, X_lo[ii], Q, max_step=1e-3)
    conv &= np.hypot(Xh[:, 0] - X_lo[ii, 0], Xh[:, 1] - X_lo[ii, 1]) < 1e-3
    _, ok, re, im, t, w, _m = _good(cl, Xh, Q, conv, gamma_min, sign0)
    k = np.full(ii.size, int(BoundaryKind.FOLD))
    # lost branch (det sign flipped or no root): a fold, unless it ends at a winder / on an edge
    t_lo = np.min(cl.winding_torques(X_lo[ii], r_lo[ii, None] * e[ii]), axis=1) - gamma_min
    on_edge, at_winder = workspace_contact(cl, X_lo[ii])
    near_edge = on_edge | at_winder
    # on the branch at r_hi with nothing violated: the march's Newton failed there (near a winder it
    # is slow to converge), so the branch counts as lost, like a det-sign flip
    gone = ~(ok & ((re >= 0) | (t <= 0) | (w <= 0)))
    k[gone & near_edge] = int(BoundaryKind.WORKSPACE)
    # a real eigenvalue crossed but Newton without the det test stays on a nearby root: a branch point
    lost = gone & ~near_edge
    if lost.any():
        re_lo, _ = batch_max_real(cl, X_lo[ii[lost]], r_lo[ii[lost], None] * e[ii[lost]])
        bp = conv[lost] & (re_lo > -1e-6)
        kk = np.where(bp, int(BoundaryKind.BRANCH_POINT), int(BoundaryKind.FOLD))
        # a lost branch with the tension already at its limit: the tension binds (within the bracket)
        kk = np.where(t_lo[lost] <= 1e-9 * max(abs(gamma_min), 1e-3), int(BoundaryKind.TENSION), kk)
        k[lost] = kk
    # on the branch: the constraint that is violated at r_hi (priority workspace > tension > stability)
    on = ok
    k[on & (re >= 0) & (im > IM_TOL)] = int(BoundaryKind.HOPF)
    k[on & (re >= 0) & (im <= IM_TOL)] = int(BoundaryKind.BRANCH_POINT)
    k[on & (t <= 0)] = int(BoundaryKind.TENSION)
    k[on & (w <= 0)] = int(BoundaryKind.WORKSPACE)
    kinds[ii] = k
    lost_out[ii] = gone
    return kinds, lost_out


def _scan(cl, theta, gamma_min, dr, r_start=None):
    """(r*, kinds, branch lost at r*, clear: marched from r = 0 and good up to the cap)"""
    r_lo, r_hi, X = march_rays(cl, theta, gamma_min, dr=dr, r_start=r_start)
    kinds, lost = classify_ends(cl, theta, r_lo, r_hi, X, gamma_min)
    exit_r = triangle_exit_radius(cl.winders, theta)
    # the reference itself stays in the triangle (a reference outside it is refused as outside_workspace)
    # r_lo, not the bracket's middle: each vertex is itself a verified good point (conservative by 1e-9 r)
    r = np.minimum(np.where(np.isfinite(r_hi), r_lo, exit_r), exit_r)
    at_exit = r >= exit_r
    # a ray started at r_start > 0 has not itself been marched over [0, r_start): not clear
    clear = np.isinf(r_hi) if r_start is None else np.zeros(len(theta), dtype=bool)
    return r, np.where(at_exit, int(BoundaryKind.WORKSPACE), kinds), lost & ~at_exit, clear


def compute_ray_domain(cl: ClosedLoop, *, n_theta: int = 720, gamma_min: float = 0.0, dr: float = 0.004,
                       refine: int = KIND_REFINE, use_symmetry: bool = True) -> RayDomain:
    """r*(θ) on a uniform grid (one D3 sector and its images when the closed loop is symmetric), with the
    angles where the binding kind switches refined ``refine`` times (module docstring)."""
    sym = detect_symmetry(cl) if use_symmetry else None
    if sym is not None:
        lo, hi = sym.sector
        theta = np.linspace(lo, hi, max(n_theta // 6, 8) + 1)
    else:
        theta = np.linspace(-np.pi, np.pi, n_theta, endpoint=False)
    r, kinds, lost, clear = _scan(cl, theta, gamma_min, dr)
    for _ in range(refine):
        if sym is None:
            tn, kn = np.concatenate([theta, [theta[0] + 2 * np.pi]]), np.concatenate([kinds, kinds[:1]])
            rn = np.concatenate([r, r[:1]])
        else:
            tn, kn, rn = theta, kinds, r
        sw = np.flatnonzero(kn[:-1] != kn[1:])
        if not sw.size:
            break
        # KIND_SPLIT − 1 directions in each interval where the kind switches, all marched together (one
        # march a round: its cost is in the number of steps, hardly in the rays) from 0.8 × the smaller
        # neighbour's r*
        frac = np.arange(1, KIND_SPLIT) / KIND_SPLIT
        tm = (tn[sw, None] + (tn[sw + 1] - tn[sw])[:, None] * frac[None, :]).ravel()
        r0 = np.repeat(0.8 * np.minimum(rn[sw], rn[sw + 1]), KIND_SPLIT - 1)
        rm, km, lm, cm = _scan(cl, tm, gamma_min, dr, r_start=r0)
        if sym is None:
            tm = (tm + np.pi) % (2 * np.pi) - np.pi
        theta = np.concatenate([theta, tm])
        r = np.concatenate([r, rm])
        kinds = np.concatenate([kinds, km])
        lost = np.concatenate([lost, lm])
        clear = np.concatenate([clear, cm])
        o = np.argsort(theta, kind="stable")
        theta, r, kinds, lost, clear = theta[o], r[o], kinds[o], lost[o], clear[o]
    stab = np.isin(kinds, (BoundaryKind.FOLD, BoundaryKind.HOPF, BoundaryKind.BRANCH_POINT))
    r_stable = np.where(stab, r, np.inf)
    # a WORKSPACE end where the branch itself ends (at a winder): the stable branch ends there too, which
    # is what the cache verification accepts just outside it (the branch is lost)
    lost_branch = lost & ~stab
    r_stable[lost_branch] = r[lost_branch]
    # stability is known only up to r* on a ray bound by a tension / workspace limit: the stable polygon
    # of this path is the part of S it has verified (a lower bound of S, not S)
    r_cap = r.copy()
    default = int(BoundaryKind.HOPF if cl.n_states == 6 else BoundaryKind.FOLD)
    if stab.any():
        ts, ks = theta[stab], kinds[stab]
        d = np.abs((theta[:, None] - ts[None, :] + np.pi) % (2 * np.pi) - np.pi)
        sk = ks[np.argmin(d, axis=1)]
    else:
        sk = np.full(len(theta), default)
    sk = np.where(sk == BoundaryKind.BRANCH_POINT, default if default == BoundaryKind.HOPF else sk, sk)
    sk = np.where(stab, kinds, sk)
    r_t = np.where(kinds == BoundaryKind.TENSION, r, np.inf)
    r_w = np.where(kinds == BoundaryKind.WORKSPACE, r, np.inf)
    arrays = (r, kinds, r_stable, r_t, r_w, sk.astype(int), r_cap, clear)
    if sym is not None:
        from .usable import _unfold
        theta, *arrays = _unfold(sym, theta, *arrays)
    d = np.diff(np.concatenate([theta, [theta[0] + 2 * np.pi]]))
    keep = d > 1e-12
    theta = theta[keep]
    arrays = [a[keep] for a in arrays]
    return RayDomain(theta, *arrays)


def stability_reaches_workspace(cl: ClosedLoop, n_rays: int = 18) -> str | None:
    """A why-not (str) if on some of ``n_rays`` directions (one D3 sector's worth when symmetric) the
    equilibrium stays stable up to the workspace's limit (the triangle's exit, a winder, an edge): then
    the stability boundary is no closed curve inside the triangle and tracing it is futile (the engine
    follows it outside, ~1 s); None if every ray loses stability first (tensions ignored here: the traced
    path handles a tension floor itself)."""
    sym = detect_symmetry(cl)
    if sym is not None:
        lo, hi = sym.sector
        theta = np.linspace(lo, hi, max(n_rays // 6, 3) + 1)
    else:
        theta = np.linspace(-np.pi, np.pi, n_rays, endpoint=False)
    # a coarse bracket: only the kind at the end matters here (a wrong guess costs time, not the domain:
    # the traced path falls back to the rays, and the rays path is valid everywhere)
    r_lo, r_hi, X = march_rays(cl, theta, -np.inf, dr=0.05, rel_tol=1e-4)
    kinds, _lost = classify_ends(cl, theta, r_lo, r_hi, X, -np.inf)
    ws = np.flatnonzero(kinds == BoundaryKind.WORKSPACE)
    if not ws.size:
        return None
    i = int(ws[0])
    return (f"on the ray φ = {np.degrees(theta[i]):.2f}° the equilibrium stays stable up to the workspace's "
            f"limit (r = {0.5 * (r_lo[i] + min(r_hi[i], 2 * r_lo[i] + 1)):.4g} m)")
