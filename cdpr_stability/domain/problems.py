"""The closed loop as continuation problems for the engine: the one adapter module between the model
(:class:`~cdpr_stability.model.ClosedLoop`, whose equations are :mod:`cdpr_stability.model.equations`) and
:mod:`cdpr_stability.continuation`.

* :class:`EngineCurve` -- the reference plane in normalised coordinates, for the stability boundary's
  fold / Hopf curves (:mod:`.boundary`, :mod:`.usable`): polar p = (φ, ρ), q_r = ρ0 ρ (cos φ, sin φ), or
  Cartesian p = (a, b), q_r = ρ0 (a, b); states scaled by their sensitivity to q_r at the centre, so that
  the engine's arclength is ≈ |Δq_r|/ρ0 whatever the size of the domain.  f, ∂f/∂x, ∂f/∂q_r from one
  scalar pass of the closed loop (:meth:`ClosedLoop.fjac_floats`).
* :class:`RayProblem` (:func:`ray_problem`) -- a ray q_r = r (cos φ, sin φ) with the design parameters free as well, p = (r, φ,
  ω0, m, I, R, b, ξ, C_moy), for the rays' equilibrium branches, the (ω0, r) curves and the limit cycles
  (:mod:`.rays`, :mod:`.omega_continuation`, :mod:`.cycles`): the model's parametrised form
  (:class:`~cdpr_stability.model.CDPRVectorField`, built for the closed loop's parameters) through the
  chain rule of the polar reference.

Both take the model through its public methods only.
"""

from __future__ import annotations

import math

import numpy as np

from ..continuation import ContinuationProblem, ContinuationSettings, FoldCurveSystem, HopfCurveSystem
from ..model import ClosedLoop, vector_field

#: The parameters of :func:`ray_problem`.
RAY_PARAM_NAMES: tuple[str, ...] = ("r", "phi", "omega0", "m", "inertia", "radius", "b", "xi", "c_moy")


def polar_reference(r: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """(q_r, ∂q_r/∂(r, φ)) for q_r = r e(φ): ∂q_r/∂r = e(φ), ∂q_r/∂φ = r e(φ)^⊥, e = (cos φ, sin φ)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([r * c, r * s]), np.array([[c, -r * s], [s, r * c]])


class EngineCurve:
    """The closed loop as a :class:`ContinuationProblem` with normalised parameters and scaled states.

    polar:     p = (φ, ρ),  q_r = ρ0 ρ (cos φ, sin φ);   Cartesian: p = (a, b),  q_r = ρ0 (a, b).
    x = s ⊙ x̃ with s_i = ρ0·max(|row i of A0⁻¹B0|, 1) (A0, B0: Jacobians at the centre).
    """

    def __init__(self, cl: ClosedLoop, rho0: float, *, polar: bool) -> None:
        self.cl, self.rho0, self.polar = cl, float(rho0), polar
        n = cl.n_states
        A0, B0 = cl.jacobians(np.zeros(n), np.zeros(2))
        sens = np.linalg.norm(np.linalg.solve(A0, B0), axis=1)
        self.s = self.rho0 * np.maximum(sens, 1.0)
        self._inv_s = 1.0 / self.s
        self._inv_s_col = self._inv_s[:, None]
        self._S = self.s[None, :] * self._inv_s[:, None]        # Ã = diag(1/s) A diag(s) = A ⊙ S
        self._dq_cart = self.rho0 * np.eye(2)
        self._scalar = cl.has_scalar_path
        self.names = ("phi", "rho") if polar else ("a", "b")
        self._key = None
        self._val = None

    def q_of(self, p) -> np.ndarray:
        p = np.asarray(p)
        if self.polar:
            return self.rho0 * p[..., 1, None] * np.stack([np.cos(p[..., 0]), np.sin(p[..., 0])], axis=-1)
        return self.rho0 * p

    def p_of(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if self.polar:
            return np.stack([np.arctan2(q[..., 1], q[..., 0]), np.hypot(q[..., 0], q[..., 1]) / self.rho0], axis=-1)
        return q / self.rho0

    def _eval(self, xt, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f̃, ∂f̃/∂x̃, ∂f̃/∂p) at one point, f̃ = f(s ⊙ x̃, q(p)) / s, ∂f̃/∂x̃ = diag(1/s) A diag(s),
        ∂f̃/∂p = diag(1/s) B ∂q/∂p (polar: ∂q/∂(φ, ρ) = ρ0 [ρ e⊥, e], e = (cos φ, sin φ)).

        One scalar pass of the model gives f, A and B together, remembered for the last point: the
        engine asks for f, f_x and f_p at the same point (``f_and_jacobians``)."""
        xt = np.asarray(xt, dtype=float)
        p = np.asarray(p, dtype=float)
        key = xt.tobytes() + p.tobytes()
        if key == self._key:
            return self._val
        x = self.s * xt
        if self.polar:
            ph, rho = p.tolist()
            c, sn = math.cos(ph), math.sin(ph)
            r = self.rho0 * rho
            q0, q1 = r * c, r * sn
            dq = np.array([[-q1, self.rho0 * c], [q0, self.rho0 * sn]])
        else:
            q0, q1 = (self.rho0 * p).tolist()
            dq = self._dq_cart
        if self._scalar and xt.shape == (self.s.size,):
            fl, A, B = self.cl.fjac_floats(x.tolist(), q0, q1)
            f = np.array(fl)
        else:
            f, A, B = self.cl.rhs_and_jacobians(x, np.array([q0, q1]))
        self._val = (f * self._inv_s, A * self._S, (B @ dq) * self._inv_s_col)
        self._key = key
        return self._val

    def f(self, xt, p):
        return self._eval(xt, p)[0].copy()

    def jac_x(self, xt, p):
        return self._eval(xt, p)[1].copy()

    def jac_p(self, xt, p):
        return self._eval(xt, p)[2].copy()

    def problem(self, x: np.ndarray, q: np.ndarray) -> ContinuationProblem:
        return ContinuationProblem(self.f, x0=np.asarray(x) / self.s, p0=self.p_of(q), param_names=self.names,
                                   jac_x=self.jac_x, jac_p=self.jac_p, name=f"cdpr-{self.cl.kind.value}-domain",
                                   f_and_jacobians=lambda xt, p: tuple(a.copy() for a in self._eval(xt, p)))

    def unpack(self, X: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_ref (N, 2), states (N, n)) from engine points (x̃, p)."""
        return self.q_of(np.asarray(P)), np.asarray(X) * self.s


def _kappa(cl: ClosedLoop, x, q) -> float:
    ev = cl.eigenvalues(x, q)
    cand = ev[ev.imag > 0]
    return float(cand[np.argmin(np.abs(cand.real))].imag ** 2) if cand.size else 0.0


def curve_system(ec: "EngineCurve", curve_kind: str, cl: ClosedLoop, x0: np.ndarray, q0: np.ndarray):
    """The engine's fold (det f_x = 0) or Hopf (f_x² + κI singular, κ = ω²) curve system in the two
    normalised reference coordinates, and its start vector z = (x/s, p[, κ]) at the point (x0, q0)."""
    pb = ec.problem(x0, q0)
    p0 = ec.p_of(q0)
    if curve_kind == "hopf":
        kap = _kappa(cl, x0, q0)
        return (HopfCurveSystem(pb, [0, 1], p0, ContinuationSettings(), x0 / ec.s, kap),
                np.concatenate([x0 / ec.s, p0, [kap]]))
    return FoldCurveSystem(pb, [0, 1], p0, ContinuationSettings(), x0 / ec.s), np.concatenate([x0 / ec.s, p0])


class RayProblem:
    """A ray q_r = r (cos φ, sin φ) as a continuation problem, p = (r, φ, ω0, m, I, R, b, ξ, C_moy).

    f(x, p) = F(x, (r cos φ, r sin φ, p[2:])) with F the closed loop's parametrised form
    (:class:`~cdpr_stability.model.CDPRVectorField` for ``cl``'s kind and parameters; complex-step safe in
    x and p).  Chain rule for ∂f/∂p: ∂f/∂r = F_q e(φ), ∂f/∂φ = F_q r e(φ)^⊥ (F_q = ∂F/∂q_r, analytic);
    the design parameters' columns are F's (complex step through the synthesis).
    """

    names = RAY_PARAM_NAMES

    def __init__(self, cl: ClosedLoop, phi: float) -> None:
        self.cl, self.phi = cl, float(phi)
        self.field = vector_field(cl.kind, cl.params)

    @staticmethod
    def _full(p) -> np.ndarray:
        """F's parameter vector (x_r, y_r, ω0, ...) for p = (r, φ, ω0, ...)."""
        r, ph = p[0], p[1]
        return np.concatenate([[r * np.cos(ph), r * np.sin(ph)], p[2:]])

    def f(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.field.f(x, self._full(np.asarray(p)))

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.field.jac_x(x, self._full(p))

    def jac_p(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        jp = self.field.jac_p(x, self._full(p))
        return np.column_stack([jp[:, 0:2] @ polar_reference(p[0], p[1])[1], jp[:, 2:]])

    def f_and_jacobians(self, x: np.ndarray, p: np.ndarray, free=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f, f_x, f_p[:, free]) from one model pass (``CDPRVectorField.f_and_jacobians``): only the
        requested design columns are complex-stepped, (r, φ) by the chain rule."""
        ks = range(len(RAY_PARAM_NAMES)) if free is None else [int(k) for k in free]
        phys = [k for k in ks if k >= 2]
        fv, A, Pq = self.field.f_and_jacobians(x, self._full(p), [0, 1, *phys])
        dq = Pq[:, 0:2] @ polar_reference(float(p[0]), float(p[1]))[1]
        out = np.empty((fv.size, len(ks)))
        for c, k in enumerate(ks):
            out[:, c] = dq[:, k] if k < 2 else Pq[:, 2 + phys.index(k)]
        return fv, A, out

    def f_many(self, X: np.ndarray, p: np.ndarray) -> np.ndarray:
        """f at every row of X (m, n): the model's array path, one pass over all rows (the limit
        cycles' collocation points)."""
        full = self._full(np.asarray(p, dtype=float))
        return self.field.equations(full).rhs(np.asarray(X, dtype=float), full[0:2])

    def f_and_jacobians_many(self, X: np.ndarray, p: np.ndarray, free=None
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F, F_x, F_p[:, :, free]) at every row of X (m, n): f, ∂f/∂x and ∂f/∂q_r from one pass of the
        model's array path, ∂f/∂(r, φ) = ∂f/∂q_r ∂q_r/∂(r, φ) (chain rule); a design column (index >= 2,
        complex step through the synthesis) from :meth:`f_and_jacobians` row by row."""
        X = np.asarray(X, dtype=float)
        p = np.asarray(p, dtype=float)
        ks = list(range(len(RAY_PARAM_NAMES))) if free is None else [int(k) for k in free]
        full = self._full(p)
        eq = self.field.equations(full)
        F = eq.rhs(X, full[0:2])
        A, Pq = eq.jacobians(X, full[0:2])
        dq = Pq @ polar_reference(float(p[0]), float(p[1]))[1]         # (m, n, 2): columns r, φ
        out = np.empty(F.shape + (len(ks),))
        for c, k in enumerate(ks):
            if k < 2:
                out[:, :, c] = dq[:, :, k]
            else:
                out[:, :, c] = [self.f_and_jacobians(x, p, [k])[2][:, 0] for x in X]
        return F, A, out

    def problem(self, r0: float = 0.0, x0: np.ndarray | None = None, vectorised: bool = False) -> ContinuationProblem:
        """The engine's problem, started at (x0, r0) (default: the centre at rest, r = 0), r free;
        ``vectorised``: with :meth:`f_many` / :meth:`f_and_jacobians_many` (for limit cycles: one model
        call for all collocation points; their construction-time check is not worth it elsewhere)."""
        p0 = np.array([r0, self.phi, self.cl.omega0, *self.cl.params.physical_tuple()])
        x0 = np.zeros(self.cl.n_states) if x0 is None else x0
        many = dict(f_many=self.f_many, f_and_jacobians_many=self.f_and_jacobians_many) if vectorised else {}
        return ContinuationProblem(self.f, x0=x0, p0=p0, param_names=RAY_PARAM_NAMES, free="r", jac_x=self.jac_x,
                                   jac_p=self.jac_p, f_and_jacobians=self.f_and_jacobians,
                                   name=f"cdpr-{self.cl.kind.value}-ray", **many)


def ray_problem(cl: ClosedLoop, phi: float, r0: float = 0.0, x0: np.ndarray | None = None,
                vectorised: bool = False) -> ContinuationProblem:
    """:class:`RayProblem` (cl, φ) as the engine's problem, started at (x0, r0) (``vectorised``: see
    :meth:`RayProblem.problem`)."""
    return RayProblem(cl, phi).problem(r0, x0, vectorised)
