"""Minimal two-parameter curve continuation of fold / Hopf points of the CDPR closed loop.

Unknowns z = (x ∈ Rⁿ, x_r, y_r); equations G(z) = (f(x, q_r), ψ(x, q_r)) = 0 with the test function
  fold: ψ = det A,            A = ∂f/∂x   (a real eigenvalue is 0),
  Hopf: ψ = det(2A ⊙ I),      bialternate product, eigenvalues λ_i + λ_j (i < j) (a pair ±iω).
Keller pseudo-arclength: predictor z + h t, corrector Newton on (G(z), tᵀ W (z − z_pred)) = 0, with
W weighting only the positions q and q_r (velocities are 0 and the integral state follows q, q_r).
This is the domain layer's own small tracer (the engine's codim-2 curves were not available when it
was written); it knows the CDPR only through ``ClosedLoop``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..model import ClosedLoop
from ._batch import batch_jacobian


def bialternate_indices(n: int):
    """Index pairs (p, q), p > q, of the bialternate product basis."""
    return [(p, q) for p in range(1, n) for q in range(p)]


def bialternate(A: np.ndarray) -> np.ndarray:
    """2A ⊙ I for a stack of (…, n, n) matrices; its eigenvalues are λ_i + λ_j, i < j (Govaerts 2000):
    B[(p,q),(r,s)] = −a_ps (r = q) ; a_pr (r ≠ p, s = q) ; a_pp + a_qq (r = p, s = q) ;
                     a_qs (r = p, s ≠ q) ; −a_qr (s = p) ; 0 otherwise."""
    n = A.shape[-1]
    idx = bialternate_indices(n)
    m = len(idx)
    B = np.zeros(A.shape[:-2] + (m, m), dtype=A.dtype)
    for i, (p, q) in enumerate(idx):
        for j, (r, s) in enumerate(idx):
            if r == q:
                B[..., i, j] = -A[..., p, s]
            elif r != p and s == q:
                B[..., i, j] = A[..., p, r]
            elif r == p and s == q:
                B[..., i, j] = A[..., p, p] + A[..., q, q]
            elif r == p and s != q:
                B[..., i, j] = A[..., q, s]
            elif s == p:
                B[..., i, j] = -A[..., q, r]
    return B


def psi_fold(A: np.ndarray) -> np.ndarray:
    """ψ = det A (stacked)."""
    return np.linalg.det(A)


def psi_hopf(A: np.ndarray) -> np.ndarray:
    """ψ = det(2A ⊙ I) (stacked)."""
    return np.linalg.det(bialternate(A))


@dataclass
class CurvePoint:
    z: np.ndarray
    eigenvalues: np.ndarray


@dataclass
class TracedCurve:
    """Result of :func:`trace_curve`: points z_k in curve order, eigenvalues, why it stopped."""

    kind: str                       # 'fold' or 'hopf'
    z: np.ndarray                   # (N, n + 2)
    eigenvalues: np.ndarray         # (N, n) complex
    closed: bool
    termination: str
    n: int
    extra: dict = field(default_factory=dict)

    @property
    def q_ref(self) -> np.ndarray:
        return self.z[:, self.n:self.n + 2]

    @property
    def q_eq(self) -> np.ndarray:
        return self.z[:, 0:2]


class CurveSystem:
    """G(z) and DG(z) for the fold or Hopf curve of a closed loop."""

    def __init__(self, cl: ClosedLoop, kind: str) -> None:
        self.cl = cl
        self.kind = kind
        self.n = cl.n_states
        self.psi: Callable[[np.ndarray], np.ndarray] = psi_fold if kind == "fold" else psi_hopf
        self.weights = np.zeros(self.n + 2)
        self.weights[[0, 1, self.n, self.n + 1]] = 1.0
        self.scale = 1.0

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return z[: self.n], z[self.n:]

    def G(self, z: np.ndarray) -> np.ndarray:
        x, q = self.split(z)
        A = self.cl.jacobian_state(x, q)
        return np.concatenate([self.cl.rhs(x, q), [self.psi(A) / self.scale]])

    def DG(self, z: np.ndarray) -> np.ndarray:
        """[[A, B], [∇ψ]]: A, B analytic; ∇ψ by central differences, all 2(n+2) perturbed Jacobians
        in one batched complex-step call."""
        x, q = self.split(z)
        A, B = self.cl.jacobians(x, q)
        m = self.n + 2
        h = 1e-6
        Z = np.concatenate([z + h * np.eye(m), z - h * np.eye(m)])
        Ab = batch_jacobian(self.cl, Z[:, : self.n], Z[:, self.n:])
        ps = self.psi(Ab) / self.scale
        grad = (ps[:m] - ps[m:]) / (2 * h)
        return np.vstack([np.hstack([A, B]), grad[None, :]])

    def eig(self, z: np.ndarray) -> np.ndarray:
        x, q = self.split(z)
        return self.cl.eigenvalues(x, q)


def _tangent(D: np.ndarray, t_prev: np.ndarray, W: np.ndarray) -> np.ndarray:
    t = np.linalg.solve(np.vstack([D, t_prev[None, :]]), np.concatenate([np.zeros(D.shape[0]), [1.0]]))
    return t / np.sqrt(t @ (W * t))


def correct(sys: CurveSystem, z_pred: np.ndarray, t: np.ndarray, *, tol: float = 1e-11,
            max_iter: int = 8) -> np.ndarray | None:
    """Newton on (G(z), tᵀW(z − z_pred)) = 0; None if it does not converge."""
    z = z_pred.copy()
    W = sys.weights
    # Newton-chord: one Jacobian at the predictor (the ψ-gradient row is the costly part).
    D = np.vstack([sys.DG(z), (W * t)[None, :]])
    try:
        lu = np.linalg.inv(D)
    except np.linalg.LinAlgError:
        return None
    for _ in range(max_iter):
        g = np.concatenate([sys.G(z), [t @ (W * (z - z_pred))]])
        dz = -lu @ g
        z = z + dz
        if not np.all(np.isfinite(z)):
            return None
        if np.max(np.abs(dz)) < tol:
            return z
    return z if np.max(np.abs(sys.G(z))) < 1e-8 else None


def refine_start(sys: CurveSystem, z0: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Newton for G(z) = 0 with q_r restricted to the ray through z0's q_r (n+1 unknowns x, r)."""
    n = sys.n
    e = direction / np.linalg.norm(direction)
    x, r = z0[:n].copy(), float(z0[n:] @ e)
    for _ in range(30):
        z = np.concatenate([x, r * e])
        g = sys.G(z)
        D = sys.DG(z)
        Dr = np.hstack([D[:, :n], (D[:, n:] @ e)[:, None]])
        d = np.linalg.solve(Dr, -g)
        x, r = x + d[:n], r + d[n]
        if np.max(np.abs(d)) < 1e-13:
            break
    return np.concatenate([x, r * e])


def trace_curve(cl: ClosedLoop, kind: str, z0: np.ndarray, *, h0: float = 0.002, h_max: float = 0.004,
                h_min: float = 1e-7, max_points: int = 4000, max_turn_cos: float = 0.995) -> TracedCurve:
    """Trace the fold/Hopf curve through z0 (already on it) in the direction of increasing polar angle
    of q_r, until it closes (returns to z0), or fails (step below h_min)."""
    sys = CurveSystem(cl, kind)
    n = sys.n
    W = sys.weights
    # Scale ψ so that its gradient row is O(1) like the others (Newton is affine invariant, the
    # tangent solve is better conditioned).
    sys.scale = max(float(np.linalg.norm(sys.DG(z0)[-1])), 1e-300)
    D = sys.DG(z0)
    t = _tangent(D, np.ones(n + 2), W)
    t = _tangent(D, t, W)
    q0 = z0[n:]
    if q0[0] * t[n + 1] - q0[1] * t[n] < 0:   # orient counter-clockwise: d(angle)/ds > 0
        t = -t
    zs, eigs = [z0.copy()], [sys.eig(z0)]
    z, h = z0.copy(), h0
    closed, term = False, "max_points"
    travelled = 0.0
    while len(zs) < max_points:
        zn = correct(sys, z + h * t, t)
        if zn is not None:
            tn = _tangent(sys.DG(zn), t, W)
            if tn @ (W * t) < max_turn_cos:
                zn = None
        if zn is None:
            h *= 0.5
            if h < h_min:
                term = "step_too_small"
                break
            continue
        step = float(np.sqrt((zn - z) @ (W * (zn - z))))
        travelled += step
        # Closed: back within one step of the start, after having gone round.
        d0 = float(np.sqrt((zn - z0) @ (W * (zn - z0))))
        if travelled > 10 * h_max and d0 < 1.5 * step:
            closed, term = True, "closed"
            break
        zs.append(zn)
        eigs.append(sys.eig(zn))
        z, t = zn, tn
        h = min(h * 1.3, h_max)
    return TracedCurve(kind, np.array(zs), np.array(eigs), closed, term, n)
