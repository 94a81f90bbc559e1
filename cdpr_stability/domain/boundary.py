"""Stability boundary in the reference plane by the engine's two-parameter continuation.

The stable set S = {q_r : the equilibrium connected to the centre has max Re λ < 0}.  Its boundary is
traced with :func:`cdpr_stability.continuation.continue_hopf_curve` (PID: a complex pair crosses) or
:func:`~cdpr_stability.continuation.continue_fold_curve` (PD: a real eigenvalue crosses 0), starting
from the first loss of stability on one ray (:func:`.rays.ray_oracle`).  Codim-2 points (CP, BT, ZH,
HH, GH) are the engine's special points.

The closed loop is given to the engine as a problem in normalised coordinates (:class:`.problems.EngineCurve`):
q_r = ρ0·ρ·(cos φ, sin φ) (polar, for a symmetric sector) or q_r = ρ0·(a, b) (Cartesian, for a full
closed curve), ρ0 = the start radius, and states scaled by their sensitivity to q_r at the centre, so
that the engine's arclength is ≈ |Δq_r|/ρ0 whatever the size of the domain (at PD ω0 = 0.1 it is ~30×
smaller than at 0.8).  Eigenvalues are invariant under this similarity; l1 keeps its sign.

With the D3 symmetry (:mod:`.symmetry`) only the fundamental sector φ ∈ [α, α + π/3] is traced
(bounds on φ; the engine locates the end points exactly on the mirror lines) and unfolded; a cusp lying
on a mirror line is the sector's end point and is recognised there by the engine's fold coefficient
(a = 0).  Otherwise the whole closed curve is traced (the engine stops when it closes).

For the PD, on the three symmetric rays toward the triangle's edge midpoints (+y and its 120° images)
the connected branch meets a symmetry-breaking pitchfork (BP) before any fold.  Off those rays the
pitchfork unfolds (imperfect bifurcation): the connected branch folds at |ε| = (2/3√3)|μ|^{3/2}, so
the fold curve has a cusp (CP) exactly at the BP and both cusp branches bound S.  The cusp vertex is
labelled BRANCH_POINT when the ray is tangent to the cusp there (rank [A, f_r] < n).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..continuation import ContinuationSettings, continue_fold_curve, continue_hopf_curve
from ..model import ClosedLoop
from .kinds import BoundaryKind, ray_direction
from .problems import EngineCurve, curve_system
from .rays import ray_oracle
from .symmetry import Symmetry, apply_blocks, detect_symmetry, mirror


class BoundaryError(RuntimeError):
    """The stability boundary could not be traced as one closed curve."""


@dataclass
class Codim2Point:
    """A codim-2 point met on a boundary curve: kind in {'CP', 'BT', 'ZH', 'HH', 'GH'}."""

    kind: str
    q_ref: np.ndarray
    state: np.ndarray
    index: int                       # vertex index in the boundary polyline
    data: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "q_ref": self.q_ref.tolist(), "state": self.state.tolist(),
                "index": int(self.index), "data": {k: float(v) for k, v in self.data.items()}}


# ----------------------------------------------------------------------------- boundary
@dataclass
class StabilityBoundary:
    """Closed boundary of S: q_ref vertices (N, 2), equilibrium image q_eq (N, 2), per-vertex kinds."""

    curve_kind: str                  # 'fold' or 'hopf'
    z: np.ndarray                    # (N, n+2) curve points (x, q_r)
    q_ref: np.ndarray
    q_eq: np.ndarray
    kinds: np.ndarray                # (N,) BoundaryKind values
    codim2: list[Codim2Point]
    closed: bool
    star_shaped: bool
    n_states: int
    closed_loop: ClosedLoop | None = None
    symmetry: Symmetry | None = None
    info: dict = field(default_factory=dict)

    def radial(self, theta: np.ndarray) -> np.ndarray:
        """r_s(θ): intersection of the ray θ with the polyline (exact per straight segment)."""
        return polyline_radial(self.q_ref, theta)

    def point_on_ray(self, phi: float) -> np.ndarray:
        """Exact point of the curve on the ray φ: Newton on the engine's fold/Hopf system with φ fixed,
        unknowns (x, ρ[, κ]), from the polyline's interpolated point.  Returns z = (x, q_r)."""
        cl, n = self.closed_loop, self.n_states
        ec = EngineCurve(cl, float(np.median(np.hypot(*self.q_ref.T))), polar=True)
        ang = np.arctan2(self.q_ref[:, 1], self.q_ref[:, 0])
        d = np.abs((ang - phi + np.pi) % (2 * np.pi) - np.pi)
        k = int(np.argmin(d))
        r = float(self.radial(np.array([phi]))[0])
        x0, q0 = self.z[k, :n].copy(), r * ray_direction(phi)
        sys, z = curve_system(ec, self.curve_kind, cl, x0, q0)
        cols = [i for i in range(z.size) if i != n]
        for _ in range(30):
            F, J = sys.residual_jacobian(z)
            dz = np.linalg.solve(J[:, cols], -F)
            z[cols] += dz
            if np.max(np.abs(dz)) < 1e-14 * (1 + np.max(np.abs(z))):
                break
        q, x = ec.unpack(z[None, :n], z[None, n:n + 2])
        return np.concatenate([x[0], q[0]])


def ray_crossings(V: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Number of times the ray at angle θ (from the origin) crosses the closed polyline V.
    Star-shaped about 0 ⇔ exactly one crossing for every θ.

    Segment k = [V_k, V_{k+1}] is crossed when d × V_k and d × V_{k+1} have opposite signs
    (d = (cos θ, sin θ)) and the crossing is on the ray, not its opposite: r = (V_k × E)/(d × E) > 0,
    E = V_{k+1} − V_k."""
    theta = np.asarray(theta, dtype=float)
    d0, d1 = np.cos(theta), np.sin(theta)
    pos = (d0[:, None] * V[None, :, 1] - d1[:, None] * V[None, :, 0]) > 0      # (T, N): sign of d × V_k
    # d × V_{k+1} is column k+1 of the same table: roll it instead of recomputing it
    ti, ki = np.nonzero(pos != np.roll(pos, -1, axis=1))
    # r only where the sides differ (a few per ray)
    A, E = V, np.roll(V, -1, axis=0) - V
    num = A[:, 0] * E[:, 1] - A[:, 1] * E[:, 0]
    den = d0[ti] * E[ki, 1] - d1[ti] * E[ki, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num[ki] / den
    return np.bincount(ti[r > 0], minlength=theta.size)


def polyline_radial(V: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """r(θ) where the ray from the origin at angle θ meets the closed polyline V (star-shaped about 0).

    Segment k = [V_k, V_{k+1}] containing θ (polar angles sorted); with d = (cos θ, sin θ) the ray meets
    the line V_k + s (V_{k+1} − V_k) where r = (V_k × E)/(d × E), E = V_{k+1} − V_k.
    """
    theta = np.asarray(theta, dtype=float)
    ang = np.arctan2(V[:, 1], V[:, 0])
    order = np.argsort(ang)
    a, P = ang[order], V[order]
    a_ext = np.concatenate([a, [a[0] + 2 * np.pi]])
    P_ext = np.vstack([P, P[:1]])
    t = (theta - a[0]) % (2 * np.pi) + a[0]
    k = np.clip(np.searchsorted(a_ext, t, side="right") - 1, 0, len(a) - 1)
    A, B = P_ext[k], P_ext[k + 1]
    E = B - A
    d = np.stack([np.cos(t), np.sin(t)], axis=-1)
    cross_AE = A[..., 0] * E[..., 1] - A[..., 1] * E[..., 0]
    cross_dE = d[..., 0] * E[..., 1] - d[..., 1] * E[..., 0]
    return cross_AE / cross_dE


#: Engine step (normalised units) giving a polyline chord error ≲ 1e-5·r for the paper cases.
DEFAULT_STEP = {"hopf": 0.15, "fold": 0.06}


#: Wall-clock budget of one curve run: a boundary that does not close in this time is reported as a
#: BoundaryError (the paper cases take ~0.1 s). Not an input of the domain hash: it cannot change a result.
CURVE_TIME_LIMIT_S = 5.0


def _settings(step: float, detect_gh: bool, kind: str, bounds=None, max_points=4000) -> ContinuationSettings:
    detect = None
    if not detect_gh and kind == "hopf":
        detect = frozenset({"BT", "ZH", "HH"})
    return ContinuationSettings(init_step=0.3 * step, max_step=step, min_step=1e-8, max_points=max_points,
                                fun_tol=1e-10, var_tol=1e-10, detect=detect, bounds=dict(bounds or {}),
                                min_tangent_cos=0.95, max_time_s=CURVE_TIME_LIMIT_S)


def _run_engine(ec: EngineCurve, kind: str, x0, q0, st: ContinuationSettings):
    pb = ec.problem(x0, q0)
    start = (np.asarray(x0) / ec.s, ec.p_of(q0))
    fn = continue_hopf_curve if kind == "hopf" else continue_fold_curve
    return fn(pb, start, free=ec.names, settings=st, both_directions=True)


def _bp_ratio(cl: ClosedLoop, x, q) -> float:
    """|wᵀ f_r e_φ| / |wᵀ f_r| at a fold point (0 ⇔ the ray is tangent to the cusp: a branch point)."""
    A, B = cl.jacobians(x, q)
    w = np.linalg.svd(A)[0][:, -1]
    wB = w @ B
    return float(abs(wB @ ray_direction(np.arctan2(q[1], q[0]))) / max(float(np.linalg.norm(wB)), 1e-300))


def _numeric(d: dict) -> dict:
    return {k: float(v) for k, v in d.items() if isinstance(v, (int, float, np.floating, np.integer))
            and not isinstance(v, bool)}


def compute_stability_boundary(cl: ClosedLoop, *, step: float | None = None, phi_start: float | None = None,
                               detect_gh: bool = True, use_symmetry: bool = True) -> StabilityBoundary:
    """Trace the boundary of S (engine fold / Hopf curve), label vertices, collect codim-2 points.

    ``step``: the engine's maximal step in normalised units (≈ |Δq_r| / r_start; default
    :data:`DEFAULT_STEP`).  ``use_symmetry``: trace one D3 sector when the closed loop is symmetric.
    """
    sym = detect_symmetry(cl) if use_symmetry else None
    n = cl.n_states
    if sym is not None:
        lo, hi = sym.sector
        phi0 = 0.5 * (lo + hi) if phi_start is None else phi_start
    else:
        phi0 = 0.0 if phi_start is None else phi_start
    start = ray_oracle(cl, phi0, tol=1e-9)
    if start.kind is BoundaryKind.WORKSPACE:
        # the branch runs into a winder, where the model is singular: no fold / Hopf curve starts there
        raise BoundaryError(f"the equilibrium branch on the ray φ = {np.degrees(phi0):.2f}° ends at a winder "
                            f"(r = {start.r:.4g} m) before any loss of stability")
    if start.kind is BoundaryKind.NONE:
        raise BoundaryError(f"no loss of stability on the ray φ = {np.degrees(phi0):.2f}° up to r = {start.r:.4g} m")
    kind = "hopf" if start.kind is BoundaryKind.HOPF else "fold"
    if step is None:
        step = DEFAULT_STEP[kind]
    rho0 = start.r
    info: dict[str, Any] = {}
    start = _refine_start(cl, kind, start, info)
    res = None
    if sym is not None:
        res = _trace_sector(cl, sym, kind, start, rho0, step, detect_gh, info)
    if res is None:
        res = _trace_full(cl, kind, start, rho0, step, detect_gh, info)
    Q, X, sps = res
    kinds = np.full(len(Q), BoundaryKind.HOPF if kind == "hopf" else BoundaryKind.FOLD, dtype=int)
    codim2: list[Codim2Point] = []
    for lab, q, x, data in sps:
        i = int(np.argmin(np.hypot(*(Q - q).T)))
        data = dict(data, phi=float(np.arctan2(q[1], q[0])), r=float(np.hypot(*q)))
        if lab == "CP":
            ratio = _bp_ratio(cl, x, q)
            data["w_fr_ratio"] = ratio
            if ratio < 1e-2:
                data["branch_point"] = 1.0
                kinds[i] = BoundaryKind.BRANCH_POINT
        codim2.append(Codim2Point(lab, Q[i].copy(), X[i].copy(), i, data))
    codim2.sort(key=lambda c: c.index)
    star = bool(np.all(ray_crossings(Q, np.linspace(-np.pi, np.pi, 1441)[:-1]) == 1))
    Z = np.hstack([X, Q])
    return StabilityBoundary(kind, Z, Q.copy(), X[:, 0:2].copy(), kinds, codim2, True, star, n, cl, sym, info)


def _refine_start(cl: ClosedLoop, kind: str, start, info: dict):
    """The start point moved exactly onto the curve on its ray φ0: Newton on the engine's fold / Hopf
    system with φ fixed, unknowns (x, ρ[, κ]), from the oracle's last stable point.

    The oracle brackets r to 1e-9, but near a fold its state x(r_lo) is only ~√1e-9 from the fold's
    (x − x_f ~ √(r_f − r)), and which side of each bisection a point falls on depends on rounding: the
    curve's vertices would move along it (by ~1e-6 at PD ω0 = 0.8) with any change in the last bits of
    the model or the linear algebra.  From the exact curve point they do not.  Unchanged start (and
    ``info["start_refined"] = 0``) if Newton does not converge within 1e-5·r of the oracle's radius."""
    n = cl.n_states
    ec = EngineCurve(cl, start.r, polar=True)
    sys_, z = curve_system(ec, kind, cl, np.asarray(start.state, float), np.asarray(start.q_ref, float))
    z0 = z.copy()
    cols = [i for i in range(z.size) if i != n]          # φ (index n) fixed
    ok = False
    try:
        for _ in range(12):
            F, J = sys_.residual_jacobian(z)
            dz = np.linalg.solve(J[:, cols], -F)
            z[cols] += dz
            if not np.all(np.isfinite(z)):
                break
            # quadratic convergence down to the rounding floor of the normalised system (~1e-11 at
            # the smallest domains): one more step after |Δz| < 1e-9 is at that floor
            if np.max(np.abs(dz)) < 1e-9 * (1 + np.max(np.abs(z))):
                F, J = sys_.residual_jacobian(z)
                z[cols] += np.linalg.solve(J[:, cols], -F)
                ok = bool(np.all(np.isfinite(z)))
                break
    except np.linalg.LinAlgError:
        ok = False
    if ok:
        F, _ = sys_.residual_jacobian(z)
        ok = bool(np.max(np.abs(F)) < 1e-10 and abs(z[n + 1] - z0[n + 1]) < 1e-5 * abs(z0[n + 1]))
    info["start_refined"] = float(ok)
    if not ok:
        return start
    q, x = ec.unpack(z[None, :n], z[None, n:n + 2])
    return dataclasses.replace(start, state=x[0], q_ref=q[0])


def _special(br, ec: EngineCurve):
    out = []
    for sp in br.special_points:
        if sp.kind.value == "EP":
            continue
        q, x = ec.unpack(sp.x[None], sp.p[None])
        out.append((sp.kind.value, q[0], x[0], _numeric(sp.data)))
    return out


def _trace_sector(cl, sym: Symmetry, kind, start, rho0, step, detect_gh, info):
    """Arc φ ∈ [α, α + π/3] with bounds on φ, unfolded by D3; None if the arc is not consistent with
    the symmetry (then the caller traces the full curve)."""
    lo, hi = sym.sector
    ec = EngineCurve(cl, rho0, polar=True)
    st = _settings(step, detect_gh, kind, bounds={"phi": (lo, hi)}, max_points=2000)
    br = _run_engine(ec, kind, start.state, start.q_ref, st)
    info["engine_points"] = len(br)
    info["engine_termination"] = br.termination.value if br.termination else None
    Q, X = ec.unpack(br.x, br.p)
    ph = np.arctan2(Q[:, 1], Q[:, 0])
    a_vals = np.array([pt.data.get("a", np.nan) for pt in br.points], dtype=float)
    # a special point located on the mirror line itself (a cusp at the tip) ends the arc: the bound's end
    # point, located on φ(s) − φ_b which is cubic there, is only a less accurate copy of it
    keep = np.ones(len(Q), dtype=bool)
    for j, nb in ((0, 1), (len(Q) - 1, len(Q) - 2)):
        if len(Q) > 2 and br.points[nb].label not in (None, "EP") and abs(ph[nb] - ph[j]) < 1e-9:
            keep[j] = False
    Q, X, ph, a_vals = Q[keep], X[keep], ph[keep], a_vals[keep]
    if br.termination is None or br.termination.value != "parameter_bound" or len(Q) < 3 \
            or abs(ph[0] - lo) > 1e-9 or abs(ph[-1] - hi) > 1e-9:
        info["sector_rejected"] = "the arc does not run from one mirror line to the other"
        return None
    # ends on the mirror lines: the equilibria there must be symmetric (else the curve crosses the
    # mirror line obliquely and its mirror image is another branch: not unfoldable)
    for j, a in ((0, lo), (-1, hi)):
        xm = apply_blocks(X[j], mirror(a))
        if np.max(np.abs(xm - X[j])) > 1e-5 * (1 + np.max(np.abs(X[j]))):
            info["sector_rejected"] = f"asymmetric equilibrium at the sector end φ = {np.degrees(a):.4f}°"
            return None
        # at a cusp tip φ(s) − φ_b is cubic, so the located end point is off by ~1e-6 in x (not in q_r):
        # project it onto the symmetric subspace
        X[j] = 0.5 * (X[j] + xm)
    sps = _special(br, ec)
    # A cusp on a mirror line can be the arc's end point (the bound located before the CP): there the
    # curve arrives along the mirror line (a smooth crossing is perpendicular to it) and the engine's
    # fold coefficient a is ≈ 0.
    if kind == "fold":
        for j, nb in ((0, 1), (-1, -2)):
            found = any(lab == "CP" and np.max(np.abs(q - Q[j])) < 1e-9 for lab, q, _, _ in sps)
            d = Q[j] - Q[nb]
            radial = abs(d @ Q[j]) / max(float(np.linalg.norm(d) * np.linalg.norm(Q[j])), 1e-300)
            if not found and radial > 0.9:
                sps.append(("CP", Q[j], X[j], {"a": float(a_vals[j]), "at_sector_end": 1.0}))
    P = np.hstack([Q, X])
    Pf = sym.unfold_arc(P)
    Qf, Xf = Pf[:, :2], Pf[:, 2:]
    out = []
    for lab, q, x, data in sps:
        imgs = sym.orbit(np.concatenate([q, x])[None])[:, 0]
        seen: list[np.ndarray] = []
        for im in imgs:
            if any(np.max(np.abs(im[:2] - s)) < 1e-9 for s in seen):
                continue
            seen.append(im[:2])
            out.append((lab, im[:2], im[2:], data))
    info["traced"] = "sector"
    return Qf, Xf, out


def _trace_full(cl, kind, start, rho0, step, detect_gh, info):
    ec = EngineCurve(cl, rho0, polar=False)
    st = _settings(step, detect_gh, kind, max_points=6000)
    br = _run_engine(ec, kind, start.state, start.q_ref, st)
    info["engine_points"] = len(br)
    info["engine_termination"] = br.termination.value if br.termination else None
    if not br.closed:
        raise BoundaryError(f"the {kind} curve did not close ({br.termination}: {br.message})")
    Q, X = ec.unpack(br.x, br.p)
    Q, X = Q[:-1], X[:-1]                     # the engine repeats the start point to close the loop
    if np.sum(Q[:, 0] * np.roll(Q[:, 1], -1) - np.roll(Q[:, 0], -1) * Q[:, 1]) < 0:
        Q, X = Q[::-1].copy(), X[::-1].copy()   # counter-clockwise
    info["traced"] = "full"
    return Q, X, _special(br, ec)
