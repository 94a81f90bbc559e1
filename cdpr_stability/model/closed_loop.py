"""Closed-loop vector field of the CDPR under PD or PID control, with analytic Jacobians.

State: PD (x, y, ẋ, ẏ); PID (x, y, ẋ, ẏ, I_x, I_y) with İ = q − q_r.
  q̈ = M(q)⁻¹ (−I Jᵀ(J̇ q̇) − b q̇ − J(q)ᵀ Γ),   Γ = Γ_c + Kd q̇ + Kp q + Kr q_r (+ Ki I).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from .controllers import ControllerDesign, ControllerKind, Gains
from .errors import EquilibriumNotFoundError
from .fast_paths import cable_table, fjac_scalar, rhs_scalar
from .parameters import CDPRParams
from .plant import _solve_mass
from .tensions import tension_feasible

_EYE2 = np.eye(2)
_F64 = np.dtype(float)


def torques_raw(state: np.ndarray, q_ref: np.ndarray, g: Gains) -> np.ndarray:
    """Γ = Γ_c + Kd q̇ + Kp q + Kr q_r (+ Ki I), broadcasting over leading dimensions."""
    gam = g.gamma_c + state[..., 0:2] @ g.Kp.T + state[..., 2:4] @ g.Kd.T + np.asarray(q_ref) @ g.Kr.T
    if g.Ki is not None:
        gam = gam + state[..., 4:6] @ g.Ki.T
    return gam


def rhs_raw(state, q_ref, g: Gains, m, inertia, radius, b, winders, unilateral: bool = False) -> np.ndarray:
    """Closed-loop f(state, q_r) for scalar (possibly complex) parameters; broadcasts.

    ``unilateral``: the plant sees max(Γ_k, 0) (a slack cable cannot push). Not complex-step safe.
    """
    state = np.asarray(state)
    q_ref = np.asarray(q_ref)
    gam = torques_raw(state, q_ref, g)
    if unilateral:
        gam = np.maximum(gam, 0.0)
    # component by component (x, y of every 2-vector; cables along the last axis): the operations of the
    # vector form d = |q − A_k|, u = (q − A_k)/d, … in the same order (sums over 2 or 3 terms in index
    # order; equal to it bit for bit on batches, to rounding otherwise), without numpy's reductions over
    # tiny axes (~2x faster on the batched complex-step Jacobians)
    q0, q1, v0, v1 = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
    w = np.asarray(winders)
    dx = q0[..., None] - w[:, 0]
    dy = q1[..., None] - w[:, 1]
    d = np.sqrt(dx * dx + dy * dy)
    u0, u1 = dx / d, dy / d
    uv = u0 * v0[..., None] + u1 * v1[..., None]
    c = ((v0 * v0 + v1 * v1)[..., None] - uv * uv) / (radius * d)
    J0, J1 = u0 / radius, u1 / radius
    t = inertia * c + gam
    h0 = -((J0[..., 0] * t[..., 0] + J0[..., 1] * t[..., 1]) + J0[..., 2] * t[..., 2]) - b * v0
    h1 = -((J1[..., 0] * t[..., 0] + J1[..., 1] * t[..., 1]) + J1[..., 2] * t[..., 2]) - b * v1
    # q̈ = M⁻¹ h, M = m I₂ + I JᵀJ (the explicit 2×2 inverse of plant._solve_mass)
    m11 = m + inertia * ((J0[..., 0] * J0[..., 0] + J0[..., 1] * J0[..., 1]) + J0[..., 2] * J0[..., 2])
    m12 = inertia * ((J0[..., 0] * J1[..., 0] + J0[..., 1] * J1[..., 1]) + J0[..., 2] * J1[..., 2])
    m22 = m + inertia * ((J1[..., 0] * J1[..., 0] + J1[..., 1] * J1[..., 1]) + J1[..., 2] * J1[..., 2])
    det = m11 * m22 - m12 * m12
    parts = [v0, v1, (m22 * h0 - m12 * h1) / det, (m11 * h1 - m12 * h0) / det]
    if g.Ki is not None:
        parts += [q0 - q_ref[..., 0], q1 - q_ref[..., 1]]
    return np.stack(parts, axis=-1)


def jacobians_raw(state, q_ref, g: Gains, m, inertia, radius, b, winders) -> tuple[np.ndarray, np.ndarray]:
    """Analytic (∂f/∂state, ∂f/∂q_r) at one state.

    With P_k = I₂ − u_k u_kᵀ (∂u_k/∂q = P_k/d_k), c_k = q̇ᵀP_k q̇/(R d_k):
      ∂c_k/∂q = −(2 (u_k·q̇) P_k q̇ + (q̇ᵀP_k q̇) u_k)/(R d_k²),   ∂c_k/∂q̇ = 2 P_k q̇/(R d_k),
      ∂(JᵀΓ)/∂q = Σ Γ_k P_k/(R d_k) + Jᵀ Kp,  ∂(M a)/∂q|_a = (I/R²) Σ [(u_k·a) P_k + u_k (P_k a)ᵀ]/d_k,
      ∂q̈/∂z = M⁻¹ (∂h/∂z − ∂(M a)/∂z|_a),  h = −I Jᵀc − b q̇ − JᵀΓ.
    """
    state = np.asarray(state)
    q_ref = np.asarray(q_ref)
    q, v = state[0:2], state[2:4]
    gam = torques_raw(state, q_ref, g)
    diff = q[None, :] - winders
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    u = diff / d[:, None]
    J = u / radius
    Pk = _EYE2[None, :, :] - u[:, :, None] * u[:, None, :]
    uv = u @ v
    Pv = v[None, :] - uv[:, None] * u
    vPv = v @ v - uv * uv
    c = vPv / (radius * d)
    dc_dq = -(2.0 * uv[:, None] * Pv + vPv[:, None] * u) / (radius * d * d)[:, None]
    dc_dv = 2.0 * Pv / (radius * d)[:, None]
    h = -J.T @ (inertia * c + gam) - b * v
    M = m * _EYE2 + inertia * (J.T @ J)
    Minv = np.linalg.inv(M)
    a = Minv @ h
    dJtc_dq = (np.einsum("kij,k->ij", Pk, c / d) + u.T @ dc_dq) / radius
    dJtc_dv = (u.T @ dc_dv) / radius
    dJtG_dq = np.einsum("kij,k->ij", Pk, gam / (radius * d)) + J.T @ g.Kp
    ua = u @ a
    Pa = a[None, :] - ua[:, None] * u
    dMa_dq = (inertia / radius**2) * (np.einsum("kij,k->ij", Pk, ua / d) + (u / d[:, None]).T @ Pa)
    da_dq = Minv @ (-inertia * dJtc_dq - dJtG_dq - dMa_dq)
    da_dv = Minv @ (-inertia * dJtc_dv - b * _EYE2 - J.T @ g.Kd)
    da_dr = Minv @ (-(J.T @ g.Kr))
    n = state.shape[0]
    dtype = np.result_type(da_dq, da_dv)
    A = np.zeros((n, n), dtype=dtype)
    B = np.zeros((n, 2), dtype=np.result_type(dtype, da_dr))
    A[0:2, 2:4] = _EYE2
    A[2:4, 0:2] = da_dq
    A[2:4, 2:4] = da_dv
    B[2:4, :] = da_dr
    if g.Ki is not None:
        A[2:4, 4:6] = Minv @ (-(J.T @ g.Ki))
        A[4:6, 0:2] = _EYE2
        B[4:6, :] = -_EYE2
    return A, B


class ClosedLoop:
    """The CDPR under a PD or PID controller designed for ω0 (MODEL.md).

    ``rhs``/``jacobian_*`` accept a state of length :attr:`n_states` and q_ref of length 2;
    ``rhs`` and ``winding_torques`` also broadcast over leading dimensions.
    """

    def __init__(self, params: CDPRParams, kind: ControllerKind | str, omega0: float) -> None:
        self.design = ControllerDesign.synthesise(params, kind, omega0)
        self.params = params
        self.kind = self.design.kind
        self.omega0 = self.design.omega0
        self._winders = params.winders_array
        self._phys = (params.m, params.inertia, params.radius, params.b)
        # one real state: the scalar-Python path of :mod:`.fast_paths` (numpy's per-call overhead on
        # 2-vectors is ~10x the arithmetic; this is the hot path of the domain computation)
        self._cables = cable_table(self.design.gains, self._winders)
        self._phys_f = tuple(float(v) for v in self._phys)
        self._pid = self.design.gains.Ki is not None
        scale = float(np.max(np.sqrt(np.sum(self._winders**2, axis=1))))
        self._max_newton_step = 0.25 * scale
        self._max_equilibrium_radius = 10.0 * scale

    @property
    def n_states(self) -> int:
        return self.kind.n_states

    @property
    def winders(self) -> np.ndarray:
        return self._winders

    def _scalar_args(self, state, q_ref) -> tuple[list, float, float] | None:
        """(state as floats, x_r, y_r) when the arguments are one real state and one real reference
        (the fast path applies), else None (complex step, broadcasting: the numpy formulas)."""
        if (type(state) is np.ndarray and type(q_ref) is np.ndarray and state.dtype == _F64
                and q_ref.dtype == _F64 and state.shape == (self.kind.n_states,) and q_ref.shape == (2,)):
            r0, r1 = q_ref.tolist()
            return state.tolist(), r0, r1
        return None

    def rhs(self, state: np.ndarray, q_ref: np.ndarray, *, unilateral: bool = False) -> np.ndarray:
        """ẋ = f(x, q_r); ``unilateral`` applies max(Γ_k, 0) in the plant (slack cables)."""
        if not unilateral:
            a = self._scalar_args(state, q_ref)
            if a is not None:
                return np.array(rhs_scalar(a[0], a[1], a[2], self._cables, *self._phys_f, self._pid))
        return rhs_raw(state, q_ref, self.design.gains, *self._phys, self._winders, unilateral)

    def jacobian_state(self, state: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂x, shape (n, n)."""
        return self.jacobians(state, q_ref)[0]

    def jacobian_reference(self, state: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂q_r, shape (n, 2)."""
        return self.jacobians(state, q_ref)[1]

    def jacobians(self, state: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x, ∂f/∂q_r) in one pass (:func:`.fast_paths.fjac_scalar` for one real state, else
        :func:`jacobians_raw`; the same formulas)."""
        a = self._scalar_args(state, q_ref)
        if a is not None:
            _f, A, B = fjac_scalar(a[0], a[1], a[2], self._cables, *self._phys_f, self._pid)
            return A, B
        return jacobians_raw(state, q_ref, self.design.gains, *self._phys, self._winders)

    @property
    def has_scalar_path(self) -> bool:
        """Whether :meth:`fjac_floats` computes this closed loop's f and Jacobians (an exact ClosedLoop,
        or a subclass that overrides neither :meth:`rhs` nor :meth:`jacobians`)."""
        cls = type(self)
        return cls.rhs is ClosedLoop.rhs and cls.jacobians is ClosedLoop.jacobians

    def fjac_floats(self, x: list, r0: float, r1: float) -> tuple[list, np.ndarray, np.ndarray]:
        """(f as a list, ∂f/∂x, ∂f/∂q_r) for a state given as Python floats and q_r = (r0, r1): the
        scalar pass without argument checks (callers test :attr:`has_scalar_path` once)."""
        return fjac_scalar(x, r0, r1, self._cables, *self._phys_f, self._pid)

    def rhs_and_jacobians(self, state: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f, ∂f/∂x, ∂f/∂q_r) at one state: one scalar pass for a real state (f is a by-product of the
        Jacobians); a subclass that overrides :meth:`rhs` or :meth:`jacobians` gets its own methods."""
        cls = type(self)
        if cls.rhs is ClosedLoop.rhs and cls.jacobians is ClosedLoop.jacobians:
            a = self._scalar_args(state, q_ref)
            if a is not None:
                f, A, B = fjac_scalar(a[0], a[1], a[2], self._cables, *self._phys_f, self._pid)
                return np.array(f), A, B
        A, B = self.jacobians(state, q_ref)
        return self.rhs(state, q_ref), A, B

    def winding_torques(self, state: np.ndarray, q_ref: np.ndarray, *, unilateral: bool = False) -> np.ndarray:
        """Commanded winding torques Γ = Γ_p + C_moy·1 [N m], shape (..., 3)."""
        gam = torques_raw(np.asarray(state, dtype=float), np.asarray(q_ref, dtype=float), self.design.gains)
        return np.maximum(gam, 0.0) if unilateral else gam

    def cable_tensions(self, state: np.ndarray, q_ref: np.ndarray, *, unilateral: bool = False) -> np.ndarray:
        """Cable tensions T_k = Γ_k / R [N] (negative = the cable would have to push)."""
        return self.winding_torques(state, q_ref, unilateral=unilateral) / self.params.radius

    def tension_feasible(self, state: np.ndarray, q_ref: np.ndarray, gamma_min: float = 0.0) -> bool | np.ndarray:
        """Γ_k ≥ Γ_min for all three cables at (state, q_r)."""
        return tension_feasible(self.winding_torques(state, q_ref), gamma_min)

    def equilibrium_guess(self, q_ref: np.ndarray) -> np.ndarray:
        """PID: the exact equilibrium (q = q_r, q̇ = 0, I solving J(q_r)ᵀ Γ = 0).
        PD: (q_r, 0), only a starting point for :meth:`solve_equilibrium` (the PD has a static error).
        """
        q_ref = np.asarray(q_ref, dtype=float)
        x = np.zeros(self.n_states)
        x[0:2] = q_ref
        if self.kind is ControllerKind.PID:
            g = self.design.gains
            diff = q_ref[None, :] - self._winders
            J = diff / (np.sqrt(np.sum(diff * diff, axis=-1)) * self.params.radius)[:, None]
            # q̈ = 0  <=>  Jᵀ (Γ_c + (Kp + Kr) q_r + Ki I) = 0, a 2×2 linear system in I.
            rhs = -J.T @ (g.gamma_c + (g.Kp + g.Kr) @ q_ref)
            try:
                x[4:6] = np.linalg.solve(J.T @ g.Ki, rhs)
            except np.linalg.LinAlgError as exc:
                raise EquilibriumNotFoundError(f"no PID equilibrium at q_ref={q_ref}: Jᵀ Ki singular") from exc
        return x

    def solve_equilibrium(self, q_ref: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
                          max_iter: int = 50) -> np.ndarray:
        """Newton on f(x, q_r) = 0 with the analytic Jacobian; raises :class:`EquilibriumNotFoundError`."""
        q_ref = np.asarray(q_ref, dtype=float)
        x = self.equilibrium_guess(q_ref) if guess is None else np.array(guess, dtype=float)
        cls = type(self)
        if cls.rhs is ClosedLoop.rhs and cls.jacobians is ClosedLoop.jacobians \
                and self._scalar_args(x, q_ref) is not None:
            x, res = self._newton_scalar(x, q_ref, tol, max_iter)
            if res <= 1e3 * tol and math.sqrt(x[0] ** 2 + x[1] ** 2) <= self._max_equilibrium_radius:
                return np.array(x)
            raise EquilibriumNotFoundError(f"Newton failed for q_ref={q_ref.tolist()} (|f|={res:.3g})",
                                           last_state=np.array(x), residual_norm=res)
        res = np.inf
        for _ in range(max_iter):
            f = self.rhs(x, q_ref)
            res = float(np.sqrt(np.sum(f * f)))
            if not np.isfinite(res):
                break
            if res <= tol:
                break
            try:
                dx = np.linalg.solve(self.jacobian_state(x, q_ref), -f)
            except np.linalg.LinAlgError:
                break
            # Limit the position step: far from the basin a full Newton step can fly off to a
            # spurious "equilibrium" at infinity, where all cables become parallel.
            step = float(np.sqrt(dx[0] ** 2 + dx[1] ** 2))
            if step > self._max_newton_step:
                dx = dx * (self._max_newton_step / step)
            x = x + dx
            if np.sqrt(np.sum(dx * dx)) <= tol * (1.0 + np.sqrt(np.sum(x * x))):
                f = self.rhs(x, q_ref)
                res = float(np.sqrt(np.sum(f * f)))
                if res <= 1e3 * tol:
                    break
        if res <= 1e3 * tol and float(np.sqrt(x[0] ** 2 + x[1] ** 2)) <= self._max_equilibrium_radius:
            return x
        raise EquilibriumNotFoundError(f"Newton failed for q_ref={q_ref.tolist()} (|f|={res:.3g})",
                                       last_state=x, residual_norm=res)

    def _newton_scalar(self, x0: np.ndarray, q_ref: np.ndarray, tol: float, max_iter: int) -> tuple[list, float]:
        """The Newton iteration of :meth:`solve_equilibrium` on Python floats (same steps, same tests):
        f and ∂f/∂x from one :func:`.fast_paths.fjac_scalar` pass, the step from LAPACK ``dgesv``
        (numpy.linalg's per-call overhead is ~3x the 4x4 / 6x6 solve).  Returns (x, |f|)."""
        r0, r1 = q_ref.tolist()
        cab, phys, pid = self._cables, self._phys_f, self._pid
        cap = self._max_newton_step
        x = x0.tolist()
        res = math.inf
        for _ in range(max_iter):
            f, A, _B = fjac_scalar(x, r0, r1, cab, *phys, pid)
            res = math.sqrt(sum(v * v for v in f))
            if not math.isfinite(res) or res <= tol:
                break
            _lu, _piv, sol, info = _dgesv(A, np.array(f))
            if info != 0:
                break
            dx = (-sol).tolist()
            # Limit the position step: far from the basin a full Newton step can fly off to a
            # spurious "equilibrium" at infinity, where all cables become parallel.
            step = math.sqrt(dx[0] ** 2 + dx[1] ** 2)
            if step > cap:
                sc = cap / step
                dx = [d * sc for d in dx]
            x = [a + d for a, d in zip(x, dx)]
            if math.sqrt(sum(d * d for d in dx)) <= tol * (1.0 + math.sqrt(sum(a * a for a in x))):
                f = rhs_scalar(x, r0, r1, cab, *phys, pid)
                res = math.sqrt(sum(v * v for v in f))
                if res <= 1e3 * tol:
                    break
        return x, res

    def eigenvalues(self, state: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Eigenvalues of ∂f/∂x at (state, q_r)."""
        return np.linalg.eigvals(self.jacobian_state(state, q_ref))
