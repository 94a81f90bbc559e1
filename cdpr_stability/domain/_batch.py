"""Batched (vectorised over many references) equilibrium tools for one :class:`ClosedLoop`.

Used by the fast radial scans (feasibility, certification). The independent single-ray oracle in
:mod:`.rays` deliberately does NOT use this module (it uses ``ClosedLoop.solve_equilibrium`` and the
model's analytic Jacobian), so the two can check each other.
"""

from __future__ import annotations

import numpy as np

from ..model import ClosedLoop

_H = 1e-30  # complex step: exact derivatives to rounding, no subtraction error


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


def batch_min_tension(cl: ClosedLoop, X: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """min_k Γ_k (x_i, q_i) [N m] (winding torques, the tension is Γ/R)."""
    return np.min(cl.winding_torques(X, Q), axis=1)
