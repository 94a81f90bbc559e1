"""The CDPR under its PD or PID controller: :class:`ClosedLoop`, the model object of a fixed design.

State: PD (x, y, ẋ, ẏ); PID (x, y, ẋ, ẏ, I_x, I_y) with İ = q − q_r.
  q̈ = M(q)⁻¹ (−I Jᵀ(J̇ q̇) − b q̇ − J(q)ᵀ Γ),   Γ = Γ_c + Kd q̇ + Kp q + Kr q_r (+ Ki I).
The equations themselves (f, its analytic Jacobians, the torques, the scalar fast paths) are those of
:mod:`.equations`, bound once in :attr:`ClosedLoop.equations`; this class adds the design, the
equilibria (Newton), the tensions and the eigenvalues.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from .controllers import ControllerDesign, ControllerKind
from .equations import LoopEquations
from .errors import EquilibriumNotFoundError
from .parameters import CDPRParams
from .tensions import tension_feasible

_F64 = np.dtype(float)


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
        #: the closed-loop equations of this design (:mod:`.equations`): array and scalar paths
        self.equations = LoopEquations(self.design.gains, params.m, params.inertia, params.radius, params.b,
                                       self._winders)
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
                return np.array(self.equations.rhs_floats(*a))
        return self.equations.rhs(state, q_ref, unilateral=unilateral)

    def jacobian_state(self, state: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂x, shape (n, n)."""
        return self.jacobians(state, q_ref)[0]

    def jacobian_reference(self, state: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂q_r, shape (n, 2)."""
        return self.jacobians(state, q_ref)[1]

    def jacobians(self, state: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x, ∂f/∂q_r) in one pass (the scalar path for one real state, else the broadcasting one;
        the same formulas, :mod:`.equations`)."""
        a = self._scalar_args(state, q_ref)
        if a is not None:
            _f, A, B = self.fjac_floats(*a)
            return A, B
        return self.equations.jacobians(state, q_ref)

    @property
    def has_scalar_path(self) -> bool:
        """Whether :meth:`fjac_floats` computes this closed loop's f and Jacobians (an exact ClosedLoop,
        or a subclass that overrides neither :meth:`rhs` nor :meth:`jacobians`)."""
        cls = type(self)
        return cls.rhs is ClosedLoop.rhs and cls.jacobians is ClosedLoop.jacobians

    def fjac_floats(self, x: list, r0: float, r1: float) -> tuple[list, np.ndarray, np.ndarray]:
        """(f as a list, ∂f/∂x, ∂f/∂q_r) for a state given as Python floats and q_r = (r0, r1): the
        scalar pass without argument checks (callers test :attr:`has_scalar_path` once); the two blocks
        are views of one (n, n + 2) array."""
        f, J = self.equations.fjac_floats(x, r0, r1)
        n = len(f)
        return f, J[:, :n], J[:, n:]

    def rhs_and_jacobians(self, state: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f, ∂f/∂x, ∂f/∂q_r) at one state: one scalar pass for a real state (f is a by-product of the
        Jacobians); a subclass that overrides :meth:`rhs` or :meth:`jacobians` gets its own methods."""
        cls = type(self)
        if cls.rhs is ClosedLoop.rhs and cls.jacobians is ClosedLoop.jacobians:
            a = self._scalar_args(state, q_ref)
            if a is not None:
                f, A, B = self.fjac_floats(*a)
                return np.array(f), A, B
        A, B = self.jacobians(state, q_ref)
        return self.rhs(state, q_ref), A, B

    def winding_torques(self, state: np.ndarray, q_ref: np.ndarray, *, unilateral: bool = False) -> np.ndarray:
        """Commanded winding torques Γ = Γ_p + C_moy·1 [N m], shape (..., 3)."""
        return self.equations.torques(np.asarray(state, dtype=float), np.asarray(q_ref, dtype=float),
                                      unilateral=unilateral)

    def cable_tensions(self, state: np.ndarray, q_ref: np.ndarray, *, unilateral: bool = False) -> np.ndarray:
        """Cable tensions T_k = Γ_k / R [N] (negative = the cable would have to push)."""
        return self.winding_torques(state, q_ref, unilateral=unilateral) / self.params.radius

    def tension_feasible(self, state: np.ndarray, q_ref: np.ndarray, gamma_min: float = 0.0) -> bool | np.ndarray:
        """Γ_k ≥ Γ_min for all three cables at (state, q_r)."""
        return tension_feasible(self.winding_torques(state, q_ref), gamma_min)

    def equilibrium_guess(self, q_ref: np.ndarray) -> np.ndarray:
        """PID: the exact equilibrium (q = q_r, q̇ = 0, I solving q̈ = 0).
        PD: (q_r, 0), only a starting point for :meth:`solve_equilibrium` (the PD has a static error).

        At q = q_r, q̇ = 0 the acceleration a is affine in I (Γ is, and M does not depend on I):
        a(I) = a(0) + (∂a/∂I) I, so I = −(∂a/∂I)⁻¹ a(0), both from the model's equations at I = 0.
        """
        q_ref = np.asarray(q_ref, dtype=float)
        x = np.zeros(self.n_states)
        x[0:2] = q_ref
        if self.kind is ControllerKind.PID:
            f = self.equations.rhs(x, q_ref)
            A, _B = self.equations.jacobians(x, q_ref)
            try:
                x[4:6] = np.linalg.solve(A[2:4, 4:6], -f[2:4])
            except np.linalg.LinAlgError as exc:
                raise EquilibriumNotFoundError(f"no PID equilibrium at q_ref={q_ref}: ∂q̈/∂I singular") from exc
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
        f and ∂f/∂x from one scalar pass (:meth:`fjac_floats`), the step from LAPACK ``dgesv``
        (numpy.linalg's per-call overhead is ~3x the 4x4 / 6x6 solve).  Returns (x, |f|)."""
        r0, r1 = q_ref.tolist()
        fjac, rhs = self.equations.fjac_floats, self.equations.rhs_floats
        n = self.n_states
        cap = self._max_newton_step
        x = x0.tolist()
        res = math.inf
        for _ in range(max_iter):
            f, J = fjac(x, r0, r1)
            A = J[:, :n]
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
                f = rhs(x, r0, r1)
                res = math.sqrt(sum(v * v for v in f))
                if res <= 1e3 * tol:
                    break
        return x, res

    def eigenvalues(self, state: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Eigenvalues of ∂f/∂x at (state, q_r)."""
        return np.linalg.eigvals(self.jacobian_state(state, q_ref))
