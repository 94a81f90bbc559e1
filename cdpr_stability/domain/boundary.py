"""Stability boundary in the reference plane by two-parameter continuation.

The stable set S = {q_r : the equilibrium connected to the centre has max Re λ < 0}.  Its boundary is
traced from the first special point on the ray φ = 0 (found by :func:`.rays.ray_oracle`):
  PID: the Hopf curve {f = 0, det(2A⊙I) = 0};   PD: the fold curve {f = 0, det A = 0}.
For the PD, on the three symmetric rays toward the triangle's edge midpoints (+y and its 120° images)
the connected branch meets a symmetry-breaking pitchfork (BP) before any fold.  Off those rays the
pitchfork unfolds (imperfect bifurcation, η' = μη + cη³ + ε with the subcritical sign): the connected
branch folds at |ε| = (2/3√3)|μ|^{3/2}, so the fold curve has a cusp (CP) exactly at the BP and
both cusp branches bound S.  The true first-instability boundary there is therefore the fold curve
through its cusp; the cusp vertex is labelled BRANCH_POINT when the ray oracle confirms a BP on its
ray (in a non-symmetric layout it would be an ordinary cusp of folds and stay FOLD).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import ClosedLoop
from ._curve import CurveSystem, TracedCurve, correct, refine_start, trace_curve
from .kinds import BoundaryKind, ray_direction
from .rays import ray_oracle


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

    def radial(self, theta: np.ndarray) -> np.ndarray:
        """r_s(θ): intersection of the ray θ with the polyline (exact per straight segment)."""
        return polyline_radial(self.q_ref, theta)

    def point_on_ray(self, phi: float) -> np.ndarray:
        """Point of the continued curve on the ray φ: Newton on (f = 0, ψ = 0) in (x, r) from the
        polyline's interpolated point.  Returns z = (x, q_r)."""
        sys = CurveSystem(self.closed_loop, self.curve_kind)
        sys.scale = max(float(np.linalg.norm(sys.DG(self.z[0])[-1])), 1e-300)
        ang = np.unwrap(np.arctan2(self.q_ref[:, 1], self.q_ref[:, 0]))
        k = int(np.clip(np.searchsorted(ang, ang[0] + (phi - ang[0]) % (2 * np.pi)), 1, len(ang) - 1))
        r = float(self.radial(np.array([phi]))[0])
        z0 = self.z[k].copy()
        z0[self.n_states:] = r * ray_direction(phi)
        return refine_start(sys, z0, ray_direction(phi))


def ray_crossings(V: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Number of times the ray at angle θ (from the origin) crosses the closed polyline V.
    Star-shaped about 0 ⇔ exactly one crossing for every θ."""
    d = np.stack([np.cos(theta), np.sin(theta)], axis=-1)          # (T, 2)
    A, B = V, np.roll(V, -1, axis=0)                                # segments (N, 2)
    ca = d[:, None, 0] * A[None, :, 1] - d[:, None, 1] * A[None, :, 0]
    cb = d[:, None, 0] * B[None, :, 1] - d[:, None, 1] * B[None, :, 0]
    side = (ca > 0) != (cb > 0)
    # the crossing must be on the ray (r > 0), not its opposite: r = (A × E)/(d × E)
    E = B - A
    num = A[None, :, 0] * E[None, :, 1] - A[None, :, 1] * E[None, :, 0]
    den = d[:, None, 0] * E[None, :, 1] - d[:, None, 1] * E[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / den
    return np.sum(side & (r > 0), axis=1)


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


def _fold_coefficient(cl: ClosedLoop, x: np.ndarray, q: np.ndarray, v_prev: np.ndarray | None):
    """a = ½ wᵀB(v, v) with A v = 0, Aᵀw = 0, wᵀv = 1; v oriented continuously along the curve.
    B(v, v) = d/dε [A(x + εv) v] by central differences of the analytic Jacobian."""
    A = cl.jacobian_state(x, q)
    U, S, Vt = np.linalg.svd(A)
    v, w = Vt[-1], U[:, -1]
    if v_prev is not None and v @ v_prev < 0:
        v = -v
    w = w / (w @ v)
    eps = 1e-5
    Bvv = (cl.jacobian_state(x + eps * v, q) @ v - cl.jacobian_state(x - eps * v, q) @ v) / (2 * eps)
    return 0.5 * float(w @ Bvv), v


def _first_lyapunov(cl: ClosedLoop, x: np.ndarray, q: np.ndarray) -> float:
    """l1 at a Hopf point, by the engine's Kuznetsov formula (on the ray problem through q)."""
    from ..continuation import first_lyapunov
    from .rays import ray_problem

    r, phi = float(np.hypot(*q)), float(np.arctan2(q[1], q[0]))
    pb = ray_problem(cl, phi, r0=r, x0=x)
    out = first_lyapunov(pb, x, pb.p0)
    return float(out["l1"] if isinstance(out, dict) else out)


def _locate(sys: CurveSystem, z: np.ndarray, t: np.ndarray, h: float, fun, f0: float, f1: float) -> np.ndarray:
    """Zero of fun along the curve between z (s = 0) and the next vertex (s ≈ h): secant/bisection in s."""
    lo, hi, flo = 0.0, h, f0
    zs = z
    for _ in range(36):
        s = lo + (hi - lo) * 0.5
        zs_new = correct(sys, z + s * t, t)
        if zs_new is None:
            break
        zs = zs_new
        fs = fun(zs)
        if np.sign(fs) == np.sign(flo):
            lo, flo = s, fs
        else:
            hi = s
        if hi - lo < 1e-12:
            break
    return zs


def compute_stability_boundary(cl: ClosedLoop, *, h_max: float = 0.004, phi_start: float = 0.0,
                               detect_gh: bool = True) -> StabilityBoundary:
    """Trace the boundary of S as one closed fold or Hopf curve; label vertices; find codim-2 points."""
    start = ray_oracle(cl, phi_start, tol=1e-9)
    if start.kind is BoundaryKind.NONE:
        raise RuntimeError(f"no loss of stability on the ray φ={phi_start}")
    curve_kind = "hopf" if start.kind is BoundaryKind.HOPF else "fold"
    sys = CurveSystem(cl, curve_kind)
    z0 = np.concatenate([start.state, start.q_ref])
    sys.scale = max(float(np.linalg.norm(sys.DG(z0)[-1])), 1e-300)
    z0 = refine_start(sys, z0, ray_direction(phi_start))
    cur: TracedCurve = trace_curve(cl, curve_kind, z0, h_max=h_max)
    n = cl.n_states
    Z = cur.z
    kinds = np.full(len(Z), BoundaryKind.HOPF if curve_kind == "hopf" else BoundaryKind.FOLD, dtype=int)
    codim2: list[Codim2Point] = []
    # Codim-2 test functions sampled at the vertices; sign changes are located on the curve.
    tests: dict[str, np.ndarray] = {}
    ncrit = 1 if curve_kind == "fold" else 2
    closing = {}
    if curve_kind == "fold":
        a_vals, v = [], None
        for z in Z:
            a, v = _fold_coefficient(cl, z[:n], z[n:], v)
            a_vals.append(a)
        tests["CP"] = np.array(a_vals)
        closing["CP"] = _fold_coefficient(cl, Z[0, :n], Z[0, n:], v)[0]   # v kept continuous round the loop
    elif detect_gh:
        stride = 6
        idx = np.unique(np.concatenate([np.arange(0, len(Z), stride), [len(Z) - 1]]))
        l1 = np.array([_first_lyapunov(cl, Z[i, :n], Z[i, n:]) for i in idx])
        gh = np.interp(np.arange(len(Z)), idx, l1)
        # exact l1 on every vertex of a coarse bracket, so the located zero is truly bracketed
        for j in np.flatnonzero(np.sign(l1[:-1]) * np.sign(l1[1:]) < 0):
            for i in range(idx[j] + 1, idx[j + 1]):
                gh[i] = _first_lyapunov(cl, Z[i, :n], Z[i, n:])
        tests["GH"] = gh
    # ZH / BT / HH: another eigenvalue crosses the imaginary axis: max Re of the non-critical ones.
    tests["X"] = np.array([_noncritical_max_real(e, ncrit) for e in cur.eigenvalues])
    Zc = np.vstack([Z, Z[:1]])
    for name, vals in tests.items():
        vc = np.concatenate([vals, [closing.get(name, vals[0])]])
        for k in np.flatnonzero(np.sign(vc[:-1]) * np.sign(vc[1:]) < 0):
            za, zb = Zc[k], Zc[k + 1]
            h = float(np.linalg.norm(zb - za))
            t = (zb - za) / h
            if name == "CP":
                vref = _fold_coefficient(cl, za[:n], za[n:], None)[1]
                fun = lambda zz, vref=vref: _fold_coefficient(cl, zz[:n], zz[n:], vref)[0]
            elif name == "GH":
                fun = lambda zz: _first_lyapunov(cl, zz[:n], zz[n:])
            else:
                fun = lambda zz: _noncritical_max_real(cl.eigenvalues(zz[:n], zz[n:]), ncrit)
            zl = _locate(sys, za, t, h, fun, vc[k], vc[k + 1])
            phi = float(np.arctan2(zl[n + 1], zl[n]))
            data = {"phi": phi, "r": float(np.hypot(zl[n], zl[n + 1]))}
            label = name
            if name == "X":
                ev = cl.eigenvalues(zl[:n], zl[n:])
                lam = _noncritical(ev, ncrit)
                lam = lam[np.argmax(lam.real)]
                complex_pair = abs(lam.imag) > 1e-6
                label = ("ZH" if complex_pair else "BT") if curve_kind == "fold" else ("HH" if complex_pair else "ZH")
                data["omega2"] = float(abs(lam.imag))
            if name == "CP":
                # A branch point of the ray problem iff the ray is tangent to the cusp: wᵀ(B e_φ) = 0
                # (rank [A, f_r] < n); by symmetry this holds on the mirror rays.
                A, B = cl.jacobians(zl[:n], zl[n:])
                U = np.linalg.svd(A)[0]
                wB = U[:, -1] @ B
                ratio = abs(wB @ ray_direction(phi)) / max(float(np.linalg.norm(wB)), 1e-300)
                data["w_fr_ratio"] = float(ratio)
                if ratio < 1e-2:
                    data["branch_point"] = 1.0
            if name == "GH":
                data["l1_left"], data["l1_right"] = float(vc[k]), float(vc[k + 1])
            codim2.append(Codim2Point(label, zl[n:].copy(), zl[:n].copy(), int(k + 1), data))
    # Insert located codim-2 points as vertices (the cusp tip must be on the polyline).
    for cp in sorted(codim2, key=lambda c: -c.index):
        zi = np.concatenate([cp.state, cp.q_ref])
        Z = np.insert(Z, cp.index, zi, axis=0)
        kind = BoundaryKind.BRANCH_POINT if cp.data.get("branch_point") else kinds[min(cp.index, len(kinds) - 1)]
        kinds = np.insert(kinds, cp.index, kind)
    # re-index after insertion
    for j, cp in enumerate(sorted(codim2, key=lambda c: c.index)):
        cp.index = cp.index + j
    star = bool(np.all(ray_crossings(Z[:, n:n + 2], np.linspace(-np.pi, np.pi, 1441)[:-1]) == 1))
    return StabilityBoundary(curve_kind, Z, Z[:, n:n + 2].copy(), Z[:, 0:2].copy(), kinds, codim2, cur.closed, star, n, cl)


def _noncritical(ev: np.ndarray, ncrit: int) -> np.ndarray:
    """Eigenvalues without the ``ncrit`` closest to the imaginary axis (the critical 0 or ±iω)."""
    order = np.argsort(np.abs(ev.real))
    return ev[order[ncrit:]]


def _noncritical_max_real(ev: np.ndarray, ncrit: int) -> float:
    return float(np.max(_noncritical(ev, ncrit).real))
