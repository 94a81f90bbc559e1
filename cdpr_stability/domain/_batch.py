"""Batched (vectorised over many references) equilibrium tools for one :class:`ClosedLoop`.

Used by the fast radial scans (feasibility, certification). The independent single-ray oracle in
:mod:`.rays` deliberately does NOT use this module's equilibrium tools (it uses
``ClosedLoop.solve_equilibrium`` and the model's analytic Jacobian), so the two can check each other;
it shares only the march's step rule (:func:`step_rule`, a formula on margins) and its constants.
"""

from __future__ import annotations

import numpy as np

from ..model import ClosedLoop

_H = 1e-30  # complex step: exact derivatives to rounding, no subtraction error

#: the step rule (:func:`step_rule`): a march step covers at most this fraction of the distance
#: at which the linearly extrapolated margins (−Re λ_k, the torque and edge margins) would reach zero
STEP_FRACTION = 0.5
#: the smallest march step, relative to the triangle's size (1 µm for Table I): the rule's resolution
H_MIN = 1e-6
#: a step moves the equilibrium's position by at most this many dr (predicted from the last step's
#: |dq/dr|): near a fold or a winder |dq/dr| ≫ 1 and a step of dr leaves Newton's basin
Q_STEPS = 2.0
#: a failing Newton step (no root, a jump, det ∂f/∂x of the other sign) longer than the smallest step
#: is cut by this factor and tried again
RETRY_CUT = 0.25


def centre_det_sign(cl: ClosedLoop) -> float:
    """sign det ∂f/∂x at the centre (x = 0, q_r = 0): the sign of the centre-connected branch (it changes
    at the fold where the branch ends and is opposite on the sibling branch beyond it)."""
    return float(np.sign(np.linalg.det(cl.jacobian_state(np.zeros(cl.n_states), np.zeros(2)))))


def batch_rhs(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """f(x_i, q_i) for stacked states X (N, n) and references Q (N, 2)."""
    return cl.rhs(X, Q)


def batch_jacobian(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """A_i = ∂f/∂x (x_i, q_i), shape (N, n, n), by complex step: A e_j = Im f(x + i h e_j, q)/h."""
    n = X.shape[-1]
    Xc = X[:, None, :] + 1j * _H * np.eye(n)[None, :, :]
    # through cl.rhs (complex-step safe) so that a wrapped/modified closed loop is honoured
    F = cl.rhs(Xc, np.broadcast_to(Q[:, None, :], Xc.shape[:-1] + (2,)))
    return np.swapaxes(F.imag / _H, -1, -2)


def newton_jacobian(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """∂f/∂x at each row for Newton steps and branch (det-sign) tests: the model's analytic formulas
    batched (``cl.equations.jacobian_state``, ~4-7x cheaper than the complex step) for an exact
    :class:`ClosedLoop`; the complex step through ``cl.rhs`` (:func:`batch_jacobian`)
    for a subclass whose ``rhs`` may differ.  Only the iteration uses it: the roots are those of
    ``cl.rhs``, and the certification's eigenvalues keep the complex step."""
    cls = type(cl)
    if cls.rhs is ClosedLoop.rhs and cls.jacobians is ClosedLoop.jacobians:
        return cl.equations.jacobian_state(X, Q)
    return batch_jacobian(cl, X, Q)


def batch_newton(cl: ClosedLoop, X0: np.ndarray, Q: np.ndarray, *, tol: float = 1e-11, max_iter: int = 15,
                 max_step: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Newton x ← x − A⁻¹ f(x, q) for all rows at once; position steps clipped to ``max_step``
    (a clipped Newton stays on the branch it started near). Returns (X, converged mask)."""
    X = np.array(X0, dtype=float, copy=True)
    Q = np.asarray(Q, dtype=float)
    N = X.shape[0]
    conv = np.zeros(N, dtype=bool)
    active = np.ones(N, dtype=bool)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        F = batch_rhs(cl, X[idx], Q[idx])
        res = np.sqrt(np.sum(F * F, axis=1))
        done = res <= tol
        conv[idx[done]] = True
        bad = ~np.isfinite(res)
        active[idx[done | bad]] = False
        idx2 = idx[~(done | bad)]
        if idx2.size == 0:
            break
        A = newton_jacobian(cl, X[idx2], Q[idx2])
        try:
            dx = np.linalg.solve(A, -F[~(done | bad)][..., None])[..., 0]
        except np.linalg.LinAlgError:
            dx = np.stack([_safe_solve(a, -f) for a, f in zip(A, F[~(done | bad)])])
        step = np.sqrt(dx[:, 0] ** 2 + dx[:, 1] ** 2)
        scale = np.where(step > max_step, max_step / np.maximum(step, 1e-300), 1.0)
        X[idx2] += dx * scale[:, None]
    if active.any():
        idx = np.flatnonzero(active)
        F = batch_rhs(cl, X[idx], Q[idx])
        conv[idx] = np.sqrt(np.sum(F * F, axis=1)) <= 1e2 * tol
    return X, conv


def _safe_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return np.full_like(b, np.nan)


def batch_max_real(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max Re λ, Im of that eigenvalue) of ∂f/∂x for each row."""
    ev = np.linalg.eigvals(batch_jacobian(cl, X, Q))
    k = np.argmax(ev.real, axis=1)
    lam = ev[np.arange(ev.shape[0]), k]
    return lam.real, np.abs(lam.imag)


def batch_real_parts(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Re λ_k sorted in decreasing order (N, n), |Im| of the eigenvalue of largest real part) of
    ∂f/∂x for each row (complex step, :func:`batch_jacobian`): what the step rule (:func:`step_rule`)
    watches; the k-th largest real part is continuous in the reference even where eigenvalues collide,
    so its slope is a rate of approach to the axis."""
    re, im, _prod = sorted_real_parts(np.linalg.eigvals(batch_jacobian(cl, X, Q)))
    return re, im


def sorted_real_parts(ev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Re λ sorted in decreasing order, |Im| of the first, Re Π λ = det) of eigenvalue rows (N, n)."""
    o = np.argsort(-ev.real, axis=1)
    ev = np.take_along_axis(ev, o, axis=1)
    return ev.real, np.abs(ev[:, 0].imag), np.prod(ev, axis=1).real


def step_rule(margins_prev: np.ndarray, margins: np.ndarray, h_prev: np.ndarray, fraction: float) -> np.ndarray:
    """The largest next step along each ray for which margins that must stay > 0 (rows (N, K): −Re λ_k,
    the tension and edge margins), extrapolated linearly from the last two points, lose at most
    ``fraction`` of their value:

        h = fraction · min_i m_i / max(−ṁ_i, 0),   ṁ_i = (m_i − m_prev,i) / h_prev,

    inf where no margin decreases (non-finite margins are ignored).  A margin approaching zero like
    c (r* − r) (a Hopf or branch point, a tension or edge limit) or c √(r* − r) (a fold: m/|ṁ| = 2 (r* − r))
    is then approached geometrically, so a crossing announced by the margin's slope is never stepped
    over (a sliver where Re λ rises above 0 and back within one step needs a slope that shows)."""
    m, mp = np.asarray(margins, float), np.asarray(margins_prev, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        fall = (mp - m) / np.asarray(h_prev, float)[:, None]
        t = np.where(np.isfinite(m) & np.isfinite(fall) & (fall > 0), m / fall, np.inf)
    return fraction * np.min(t, axis=1)


def batch_min_tension(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """min_k Γ_k (x_i, q_i) [N m] (winding torques, the tension is Γ/R)."""
    return np.min(cl.winding_torques(X, Q), axis=1)
