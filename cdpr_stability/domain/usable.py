"""Usable domain U = S ∩ T ∩ W (stable ∩ tension-feasible ∩ workspace) in the reference plane.

S is traced by continuation (:mod:`.boundary`); it must be star-shaped about the centre (checked: every
ray crosses the closed polyline once, :func:`.boundary.ray_crossings`), otherwise
:class:`NonStarShapedDomainError` is raised — a radial description would then be wrong, and the
monitor refuses every reference while it has no domain (fail-safe).  T and W are found as the FIRST
violation along each ray of the connected branch (no march where neither can bind before S ends:
:func:`clipping_impossible`, closed form on the traced curve's equilibria).  U is described by the radial function
  r_U(θ) = min(r_S(θ), r_T(θ), r_W(θ)),  kind(θ) = argmin,
on a θ grid = uniform grid ∪ polar angles of the stability-boundary vertices (cusps and the
continuation's own vertices kept exactly) ∪ the corners where the binding constraint switches.

Corners (kinks): between two grid angles whose binding constraints differ, the corner is solved for
directly: unknowns (x, q_r[, κ]), equations f = 0 and both constraints = 0 (the stability constraint is
the engine's fold / Hopf test function g, :class:`~cdpr_stability.continuation.FoldCurveSystem` /
:class:`~cdpr_stability.continuation.HopfCurveSystem`; tension Γ_k = Γ_min; workspace edge_j(q) = 0),
Newton to 1e-12.  The corner becomes a vertex, so the polyline's corner is exact.

With the D3 symmetry (:mod:`.symmetry`) the scan and the corners are computed in the fundamental
sector and unfolded (T and W are invariant too: the group permutes cables and edges).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ClosedLoop
from ..model.geometry import edge_distances
from .boundary import StabilityBoundary, polyline_radial
from .problems import EngineCurve, curve_system
from .certify import connected_equilibria
from .feasibility import RadialScan, scan_feasibility
from .kinds import BoundaryKind, ray_direction


class NonStarShapedDomainError(ValueError):
    """The stability boundary is not star-shaped about the centre: the radial representation of the
    usable domain would be wrong, so no domain is produced (the monitor then refuses all references)."""


@dataclass
class UsableDomain:
    theta: np.ndarray        # (N,) increasing in [-π, π)
    r: np.ndarray            # r_U(θ)
    kinds: np.ndarray        # (N,) BoundaryKind binding at the vertex (at a corner: the one after it)
    r_stable: np.ndarray
    r_tension: np.ndarray
    r_workspace: np.ndarray
    stable_kinds: np.ndarray
    corners: np.ndarray      # (K, 2) corners where the binding constraint switches (exact)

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


# ----------------------------------------------------------------------------- constraints
def _constraint_rows(cl: ClosedLoop, which: list[tuple[str, int]], gamma_min: float):
    """Scalar constraints c(x, q) = 0 and their (linear) gradients: ('T', k): Γ_k − Γ_min; ('W', j): edge_j."""
    n = cl.n_states
    rows = []
    for typ, k in which:
        if typ == "T":
            def c(x, q, k=k):
                return float(cl.winding_torques(x, q)[k] - gamma_min)
        else:
            def c(x, q, k=k):
                return float(edge_distances(x[0:2], cl.winders)[k])
        rows.append(c)

    def grad(c, x, q):
        # the constraints are affine in (x, q): one-sided differences are exact to rounding
        z = np.concatenate([x, q])
        c0 = c(x, q)
        g = np.empty(n + 2)
        for i in range(n + 2):
            e = np.zeros(n + 2)
            e[i] = 1e-6
            zz = z + e
            g[i] = (c(zz[:n], zz[n:]) - c0) / 1e-6
        return g
    return rows, grad


def solve_corner(cl: ClosedLoop, b: StabilityBoundary | None, which: list[tuple[str, int]], q0: np.ndarray,
                 gamma_min: float, *, tol: float = 1e-12, max_dq: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """Corner where the constraints ``which`` (plus the stability constraint if ``b`` is given) all vanish
    on the equilibrium manifold f(x, q_r) = 0, by Newton from q0 (the equilibrium connected to the
    centre at q0 is the start state).  Newton steps are damped so that q_r moves by at most ``max_dq`` per
    iteration (the constraint curves can meet more than once: stay near q0).  Returns (q_r, x) or None if
    Newton does not converge nearby."""
    n = cl.n_states
    X0, ok = connected_equilibria(cl, np.asarray(q0, float)[None] * 0.999, n_steps=12)
    if not ok[0]:
        return None
    x0 = X0[0]
    rows, grad = _constraint_rows(cl, which, gamma_min)
    scale_q = max(float(np.hypot(*q0)), 1e-12)
    if b is not None:
        ec = EngineCurve(cl, scale_q, polar=False)
        sys, z = curve_system(ec, b.curve_kind, cl, x0, q0)
        S = np.concatenate([ec.s, [ec.rho0, ec.rho0], np.ones(z.size - n - 2)])   # dz_phys/dz

        def unpack(z):
            return z[:n] * ec.s, z[n:n + 2] * ec.rho0

        def FJ(z):
            F, J = sys.residual_jacobian(z)
            x, q = unpack(z)
            extra_F = [c(x, q) for c in rows]
            extra_J = [np.concatenate([grad(c, x, q) * S[:n + 2], np.zeros(z.size - n - 2)]) for c in rows]
            return np.concatenate([F, extra_F]), np.vstack([J, np.array(extra_J)])
    else:
        z = np.concatenate([x0, q0])

        def unpack(z):
            return z[:n], z[n:n + 2]

        def FJ(z):
            x, q = unpack(z)
            A, B = cl.jacobians(x, q)
            F = np.concatenate([cl.rhs(x, q), [c(x, q) for c in rows]])
            J = np.vstack([np.hstack([A, B]), np.array([grad(c, x, q) for c in rows])])
            return F, J
    for _ in range(40):
        F, J = FJ(z)
        try:
            dz = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            return None
        if max_dq is not None:
            x_, q_ = unpack(dz)
            nq = float(np.hypot(*q_))
            if nq > max_dq:
                dz = dz * (max_dq / nq)
        z = z + dz
        if not np.all(np.isfinite(z)):
            return None
        if np.max(np.abs(dz)) < tol * (1 + np.max(np.abs(z))):
            break
    x, q = unpack(z)
    if np.max(np.abs(cl.rhs(x, q))) > 1e-9 or np.hypot(*(q - q0)) > 0.2 * scale_q:
        return None
    return q, x


def _active(cl: ClosedLoop, kind: int, theta: float, r: float, gamma_min: float) -> list[tuple[str, int]]:
    """Which cable / edge is binding at (θ, r) (for TENSION / WORKSPACE); [] for the stability kinds."""
    if kind not in (BoundaryKind.TENSION, BoundaryKind.WORKSPACE):
        return []
    q = r * ray_direction(theta)
    X, ok = connected_equilibria(cl, q[None] * 0.999, n_steps=12)
    if kind == BoundaryKind.TENSION:
        return [("T", int(np.argmin(cl.winding_torques(X[0], q))))]
    return [("W", int(np.argmin(edge_distances(X[0, 0:2], cl.winders))))]


# ----------------------------------------------------------------------------- usable domain
def _radial_min(cl, b, theta, gamma_min, dr):
    r_s = polyline_radial(b.q_ref, theta)
    if clipping_impossible(cl, b, gamma_min):
        inf = np.full(theta.size, np.inf)
        scan = RadialScan(theta, inf, inf.copy(), r_s.copy())
    else:
        scan = scan_feasibility(cl, theta, r_cap=r_s, dr=dr, gamma_min=gamma_min)
    r_t = np.where(scan.r_tension <= r_s, scan.r_tension, np.inf)
    r_w = np.where(scan.r_workspace <= r_s, scan.r_workspace, np.inf)
    stack = np.stack([r_s, r_t, r_w])
    arg = np.argmin(stack, axis=0)
    sk = stable_kind_on_grid(b, theta)
    kinds = np.where(arg == 0, sk, np.where(arg == 1, int(BoundaryKind.TENSION), int(BoundaryKind.WORKSPACE)))
    return r_s, r_t, r_w, kinds.astype(int), sk, scan


def _group(k: int) -> int:
    return 0 if k in (BoundaryKind.FOLD, BoundaryKind.HOPF, BoundaryKind.BRANCH_POINT) else int(k)


def _corners(cl, b, theta, r, kinds, gamma_min):
    """Exact corners between consecutive grid angles whose binding constraints differ."""
    out = []
    N = len(theta)
    for i in range(N - 1):
        k1, k2 = int(kinds[i]), int(kinds[i + 1])
        if _group(k1) == _group(k2):
            continue
        which, stab = [], False
        for k, th, rr in ((k1, theta[i], r[i]), (k2, theta[i + 1], r[i + 1])):
            if _group(k) == 0:
                stab = True
            else:
                which += _active(cl, k, th, rr, gamma_min)
        if len(which) + int(stab) != 2:
            continue
        tm = 0.5 * (theta[i] + theta[i + 1])
        rm = float(polyline_radial(b.q_ref, np.array([tm]))[0]) if stab else 0.5 * (r[i] + r[i + 1])
        q0 = rm * ray_direction(tm)
        width = rm * (theta[i + 1] - theta[i])
        res = solve_corner(cl, b if stab else None, which, q0, gamma_min, max_dq=0.5 * width)
        if res is None:
            continue
        q, _x = res
        tq = float(np.arctan2(q[1], q[0]))
        if theta[i] < tq < theta[i + 1]:
            out.append((tq, float(np.hypot(*q)), k2, q, which))
    return out


#: The workspace test on the boundary's equilibria keeps this margin [relative to the triangle's size] on
#: top of twice the largest step between consecutive ones (the chords' equilibria lie between them)
CLIP_MARGIN = 1e-3


def torque_sum_is_constant(cl: ClosedLoop) -> bool:
    """Whether Σ_k Γ_k(x, q_r) is one positive constant (three cables).  Γ is affine in (x, q_r), so it is
    checked exactly (to rounding) at the centre and at each unit vector of (x, q_r): for the designed
    controllers Γ = C_moy·1 + P(…) with P = −pinv(J0ᵀ), whose range is orthogonal to 1 (Σ Γ_k = 3 C_moy)."""
    n = cl.n_states
    if cl.winders.shape[0] != 3:
        return False
    Z = np.vstack([np.zeros(n + 2), np.eye(n + 2)])
    total = np.sum(cl.winding_torques(Z[:, :n], Z[:, n:]), axis=1)
    return bool(total[0] > 0 and np.all(np.abs(total - total[0]) <= 1e-12 * abs(total[0])))


def clipping_impossible(cl: ClosedLoop, b: StabilityBoundary, gamma_min: float) -> bool:
    """Whether neither the tension floor nor the workspace can bind anywhere inside the traced boundary
    (then U = S and no ray needs marching), decided in closed form on the boundary's equilibria:

    * at an equilibrium (q̇ = 0) the cables balance, Σ_k Γ_k u_k(x) = 0; inside the triangle Δ the three
      directions u_k positively span the plane, so Γ = λ n(x) with n(x) > 0 the null vector, and with
      Σ_k Γ_k a positive constant (:func:`torque_sum_is_constant`) λ > 0: Γ_k > 0 ⇔ x ∈ int Δ, so a floor
      Γ_min ≤ 0 binds only where the workspace W(x) = min_j edge_j(x) ≤ 0 does;
    * W > CLIP_MARGIN·size + 2 max_k |x_{k+1} − x_k| at every vertex equilibrium x_k (the chords' equilibria
      lie within a step of them): x(∂S) ⊂ int Δ.  The equilibrium is single-valued in q_r along the
      connected branch and continuous on S, so x(S) is the disc bounded by x(∂S), inside the convex Δ:
      no ray meets W ≤ 0 before r_S.
    False (the rays are marched, :func:`.feasibility.scan_feasibility`) whenever either does not hold."""
    if gamma_min > 0 or not torque_sum_is_constant(cl):
        return False
    X = np.asarray(b.q_eq, dtype=float)
    size = float(np.max(np.hypot(*np.asarray(cl.winders, float).T)))
    step = float(np.max(np.hypot(*(np.roll(X, -1, axis=0) - X).T))) if len(X) > 1 else np.inf
    return bool(np.min(edge_distances(X, cl.winders)) > CLIP_MARGIN * size + 2.0 * step)


def compute_usable(cl: ClosedLoop, b: StabilityBoundary, *, n_theta: int = 720, gamma_min: float = 0.0,
                   dr: float = 0.004, refine_corners: bool = True) -> tuple[UsableDomain, RadialScan]:
    """r_U on θ = uniform(n_theta) ∪ boundary vertex angles ∪ exact corners (see the module docstring).
    ``gamma_min`` is a winding torque [N m] (tension × R).  Where :func:`clipping_impossible` (no tension
    floor, the boundary's equilibria well inside the triangle) U = S on that grid without a march: the
    scan returned then has r_tension = r_workspace = inf and r_end = r_S."""
    if not b.star_shaped:
        raise NonStarShapedDomainError(
            f"the {b.curve_kind} boundary of the stable set is not star-shaped about the centre "
            f"(a ray from the centre crosses it more than once); the radial representation of the usable "
            f"domain would be wrong, so none is produced")
    vb = np.arctan2(b.q_ref[:, 1], b.q_ref[:, 0])
    sym = b.symmetry
    uni = np.linspace(-np.pi, np.pi, n_theta, endpoint=False)
    if sym is not None:
        lo, hi = sym.sector
        wrap = lambda t: (t - lo + 1e-12) % (2 * np.pi) + lo - 1e-12
        cand = np.concatenate([wrap(uni), wrap(vb), [lo, hi]])
        theta = np.unique(cand[(cand >= lo - 1e-12) & (cand <= hi + 1e-12)])
        theta = np.unique(np.clip(theta, lo, hi))
    else:
        theta = np.unique(np.concatenate([uni, vb]))
    r_s, r_t, r_w, kinds, sk, scan = _radial_min(cl, b, theta, gamma_min, dr)
    r = np.min(np.stack([r_s, r_t, r_w]), axis=0)
    corners = []
    if refine_corners:
        ths = theta if sym is not None else np.concatenate([theta, [theta[0] + 2 * np.pi]])
        rs = r if sym is not None else np.concatenate([r, r[:1]])
        ks = kinds if sym is not None else np.concatenate([kinds, kinds[:1]])
        corners = _corners(cl, b, ths, rs, ks, gamma_min)
    if corners:
        tc = np.array([c[0] for c in corners])
        tc = (tc + np.pi) % (2 * np.pi) - np.pi if sym is None else tc
        rc = np.array([c[1] for c in corners])
        kc = np.array([c[2] for c in corners], dtype=int)
        # at a corner both constraints hold: r_S, r_T / r_W there are the corner radius where binding
        rs_c = polyline_radial(b.q_ref, tc)
        scan_c = np.full(len(tc), np.inf)
        theta = np.concatenate([theta, tc])
        r = np.concatenate([r, rc])
        kinds = np.concatenate([kinds, kc])
        r_s = np.concatenate([r_s, rs_c])
        is_t = np.array([any(w[0] == "T" for w in c[4]) for c in corners])
        is_w = np.array([any(w[0] == "W" for w in c[4]) for c in corners])
        r_t = np.concatenate([r_t, np.where(is_t, rc, scan_c)])
        r_w = np.concatenate([r_w, np.where(is_w, rc, scan_c)])
        sk = np.concatenate([sk, stable_kind_on_grid(b, tc)])
        o = np.argsort(theta, kind="stable")
        theta, r, kinds, r_s, r_t, r_w, sk = (a[o] for a in (theta, r, kinds, r_s, r_t, r_w, sk))
    cpts = np.array([c[3] for c in corners]).reshape(-1, 2)
    if sym is not None:
        theta, r, kinds, r_s, r_t, r_w, sk = _unfold(sym, theta, r, kinds, r_s, r_t, r_w, sk)
        cpts = np.unique(np.round(sym.orbit(cpts).reshape(-1, 2), 15), axis=0) if len(cpts) else cpts
    # no repeated directions (zero-length segments): sector ends, vertex angles on the uniform grid
    d = np.diff(np.concatenate([theta, [theta[0] + 2 * np.pi]]))
    keep = d > 1e-12
    theta, r, kinds, r_s, r_t, r_w, sk = (a[keep] for a in (theta, r, kinds, r_s, r_t, r_w, sk))
    return UsableDomain(theta, r, kinds.astype(int), r_s, r_t, r_w, sk, cpts), scan


def _unfold(sym, theta, *arrays):
    """Sector samples (θ ∈ [α, α + π/3], increasing, both ends included) → full circle: the mirror image
    about α + π/3 (ends not repeated), then the rotations by 2π/3 and 4π/3.  Vertex values (radii,
    kinds) are invariant under the group."""
    lo, hi = sym.sector
    block_t = np.concatenate([theta, 2 * hi - theta[::-1][1:-1]])
    blocks = [np.concatenate([a, a[::-1][1:-1]]) for a in arrays]
    T = np.concatenate([block_t + rot * 2 * np.pi / 3 for rot in range(3)])
    T = (T + np.pi) % (2 * np.pi) - np.pi
    o = np.argsort(T, kind="stable")
    return (T[o],) + tuple(np.concatenate([a] * 3)[o] for a in blocks)
