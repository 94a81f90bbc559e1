"""Rays from the stable centre, q_r = r (cos φ, sin φ), r ≥ 0.

Two independent computations of where the equilibrium connected to the centre loses stability:

* :func:`ray_oracle` — follows the equilibrium by small steps with ``ClosedLoop.solve_equilibrium``
  (Newton, analytic Jacobian; the steps by the march's rule on the eigenvalues' distance to the axis)
  and bisects on the sign of max Re λ(∂f/∂x).  No continuation engine, no
  test function: used by the tests and by the certification as ground truth.
* :func:`continue_ray` — pseudo-arclength continuation in r with the engine
  (:mod:`cdpr_stability.continuation`): the whole branch, its stability, and every special point
  (LP, H with l1, BP) on the way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import ClosedLoop, EquilibriumNotFoundError
from ._batch import H_MIN, Q_STEPS, RETRY_CUT, STEP_FRACTION, step_rule
from .kinds import BoundaryKind, ray_direction
from .problems import RAY_PARAM_NAMES, ray_problem  # noqa: F401 - the rays' engine problem, re-exported

#: |Im λ| below which the critical eigenvalue is taken as real (fold / branch point), [rad/s].
REAL_EIG_TOL = 1e-6

#: max |f(x, q_r)| for a Newton result to count as an equilibrium of the oracle.
ORACLE_RESIDUAL = 1e-12


@dataclass
class RayCrossing:
    """First loss of stability along one ray (result of :func:`ray_oracle`).

    ``r`` is bracketed in [r_stable, r_stable + tol]; ``state`` the (stable) equilibrium at r_stable;
    ``kind`` FOLD (branch ends), BRANCH_POINT (branch continues, a real eigenvalue crossed 0) or HOPF
    (complex pair, ``omega`` its frequency); WORKSPACE if the branch ends at a winder (the model is
    singular there: no fold, the workspace's end); NONE if stable up to ``r_max``.
    """

    phi: float
    r: float
    kind: BoundaryKind
    state: np.ndarray
    q_ref: np.ndarray
    omega: float
    eigenvalues: np.ndarray
    n_steps: int = 0
    info: dict[str, Any] = field(default_factory=dict)


def _max_real(cl: ClosedLoop, x: np.ndarray, q: np.ndarray) -> tuple[float, complex, np.ndarray]:
    ev = cl.eigenvalues(x, q)
    k = int(np.argmax(ev.real))
    return float(ev[k].real), complex(ev[k]), ev


def _step_to(cl: ClosedLoop, x_prev: np.ndarray, q: np.ndarray, jump: float) -> np.ndarray | None:
    """Equilibrium at q by Newton from x_prev; None if Newton fails, lands on another branch
    (|Δposition| > jump: beyond a fold the connected branch does not exist) or leaves a residual
    max |f| > :data:`ORACLE_RESIDUAL`."""
    try:
        x = cl.solve_equilibrium(q, guess=x_prev)
    except EquilibriumNotFoundError:
        return None
    if float(np.hypot(*(x[0:2] - x_prev[0:2]))) > jump:
        return None
    # solve_equilibrium accepts residuals up to 1e-9 (absolute); just past the fold of a small domain
    # (PD ω0 = 0.1, r ≈ 1e-3) that admits near-roots of a branch that has ended, ~4e-5·r beyond the
    # fold and dependent on rounding.  True roots converge to ~1e-16 (the fold itself: ~1e-14).
    if float(np.max(np.abs(cl.rhs(x, q)))) > ORACLE_RESIDUAL:
        return None
    return x


#: an equilibrium closer than this to a winder, relative to the triangle's size, is at the winder
WINDER_TOL = 1e-3


def at_winder(cl: ClosedLoop, x: np.ndarray) -> bool:
    """min_k |q − A_k| < WINDER_TOL · max_k |A_k|: the position q = x[0:2] is at a winder, where
    u_k = (q − A_k)/d_k and J(q) are singular."""
    W = np.asarray(cl.winders, dtype=float)
    d = np.hypot(W[:, 0] - x[0], W[:, 1] - x[1])
    return bool(np.min(d) < WINDER_TOL * float(np.max(np.hypot(W[:, 0], W[:, 1]))))


def ray_oracle(cl: ClosedLoop, phi: float, *, r_max: float = 1.0, dr: float = 0.002, tol: float = 1e-10,
               r_start: float = 0.0, x_start: np.ndarray | None = None) -> RayCrossing:
    """r* = inf{r : the centre-connected equilibrium x(r) of f(x, r e(φ)) = 0 has max Re λ ≥ 0 or ends}.

    March r outward with Newton from x(r_prev), the steps h chosen by the march's rule
    (:func:`._batch.step_rule` on the margins −Re λ_k: at most STEP_FRACTION of the distance at which an
    eigenvalue's real part would reach 0 by its last slope; at most dr, twice the last step and
    Q_STEPS·dr / |dq/dr|; the first 0.01 dr); a Newton failure or a jump of more than 20·dr in position
    at a step above H_MIN·r_max is retried with the step cut by RETRY_CUT (a step too long for Newton is
    not the branch's end: where |dq/dr| > 20 a fixed step dr = 1e-4 took that for a branch point,
    PD ω0 = 2.03 at 38°).  At the first failure (max Re λ ≥ 0, or Newton failing at the smallest step)
    bisect [r_lo, r_hi] to ``tol``, always restarting Newton from the last stable x(r_lo): near a fold
    x(r) − x_f ~ √(r_f − r), and Newton from the stable side converges to the stable root, never to its
    unstable sibling.
    """
    e = ray_direction(phi)
    x = np.zeros(cl.n_states) if x_start is None else np.asarray(x_start, dtype=float)
    jump = 20.0 * dr
    h_min = H_MIN * r_max
    r_lo, x_lo = r_start, x
    mr, lam, ev = _max_real(cl, x, r_lo * e)
    if mr >= 0.0:
        raise ValueError(f"the start point r={r_start} on φ = {np.degrees(phi):.2f}° is not stable (max Re λ = {mr:.3g})")
    margins = -np.sort(ev.real)[::-1]
    h = 0.01 * dr
    n = 0
    r_hi = None
    while r_lo < r_max:
        r = min(r_lo + h, r_max)
        n += 1
        xn = _step_to(cl, x_lo, r * e, jump)
        if xn is None:
            if r - r_lo > h_min * (1 + 1e-9):
                h = max((r - r_lo) * RETRY_CUT, h_min)
                continue
            r_hi = r
            break
        ev_n = cl.eigenvalues(xn, r * e)
        if float(np.max(ev_n.real)) >= 0.0:
            r_hi = r
            break
        step = r - r_lo
        m_n = -np.sort(ev_n.real)[::-1]
        rule = float(step_rule(margins[None], m_n[None], np.array([step]), STEP_FRACTION)[0])
        speed = float(np.hypot(*(xn[0:2] - x_lo[0:2]))) / step
        h = max(min(rule, 2.0 * step, dr, Q_STEPS * dr / speed if speed > 0 else np.inf), h_min)
        r_lo, x_lo, margins = r, xn, m_n
    if r_hi is None:
        mr, lam, ev = _max_real(cl, x_lo, r_lo * e)
        return RayCrossing(float(phi), float(r_lo), BoundaryKind.NONE, x_lo, r_lo * e, 0.0, ev, n)
    while r_hi - r_lo > tol:
        r = 0.5 * (r_lo + r_hi)
        n += 1
        xn = _step_to(cl, x_lo, r * e, jump)
        if xn is None or _max_real(cl, xn, r * e)[0] >= 0.0:
            r_hi = r
        else:
            r_lo, x_lo = r, xn
    mr, lam, ev = _max_real(cl, x_lo, r_lo * e)
    if at_winder(cl, x_lo):
        # the branch runs into a winder, where the model is singular (d_k → 0): a workspace end
        kind = BoundaryKind.WORKSPACE
    elif abs(lam.imag) > REAL_EIG_TOL:
        kind = BoundaryKind.HOPF
    else:
        # A real eigenvalue reached 0: a fold if the branch ends, a branch point if it goes on.
        x_after = _step_to(cl, x_lo, (r_lo + 1e-6) * e, 1e-3)
        kind = BoundaryKind.FOLD if x_after is None else BoundaryKind.BRANCH_POINT
    return RayCrossing(float(phi), float(0.5 * (r_lo + r_hi)), kind, x_lo, r_lo * e, abs(lam.imag), ev, n,
                       {"r_stable": float(r_lo), "r_unstable": float(r_hi), "max_real": mr})


# ----------------------------------------------------------------------------- engine-based rays
@dataclass
class RayBranch:
    """Engine continuation along one ray: the branch, its special points, the first loss of stability."""

    phi: float
    branch: Any                      # continuation.Branch
    special_points: list             # continuation.SpecialPoint, in order along the branch
    first_loss: Any | None           # the first SpecialPoint after which the branch is unstable
    first_loss_kind: BoundaryKind
    first_loss_r: float


def continue_ray(cl: ClosedLoop, phi: float, *, r_max: float = 0.6, settings=None) -> RayBranch:
    """Pseudo-arclength continuation of the centre equilibrium in r ∈ [0, r_max] along φ (engine).

    First loss of stability: the first special point (LP, H or BP) where ``n_unstable`` becomes > 0;
    ``first_loss_kind`` is WORKSPACE for an LP / BP at a winder (:func:`at_winder`: the singular model's end
    of the branch, not a bifurcation).
    """
    from ..continuation import ContinuationSettings, continue_equilibrium

    st = settings or ContinuationSettings(init_step=0.005, max_step=0.01, max_points=400,
                                          bounds={"r": (-1e-9, r_max)})
    pb = ray_problem(cl, phi)
    br = continue_equilibrium(pb, free="r", settings=st)
    sps = sorted(br.special_points, key=lambda sp: sp.index)
    first, kind, r_first = None, BoundaryKind.NONE, float("nan")
    nun = br.n_unstable
    for sp in sps:
        if sp.kind.value not in ("LP", "H", "BP"):
            continue
        after = nun[min(sp.index + 1, len(nun) - 1)]
        before = nun[max(sp.index - 1, 0)]
        if before == 0 and after > 0 or (before == 0 and sp.kind.value == "LP"):
            first = sp
            kind = {"LP": BoundaryKind.FOLD, "H": BoundaryKind.HOPF, "BP": BoundaryKind.BRANCH_POINT}[sp.kind.value]
            if sp.kind.value != "H" and at_winder(cl, np.asarray(sp.x, float)):
                kind = BoundaryKind.WORKSPACE     # the branch runs into a winder: a workspace end
            r_first = float(sp.p[0])
            break
    if first is None and len(br) and at_winder(cl, np.asarray(br.x[-1], float)):
        # the run stopped at a winder (the singular model ends the branch there): a workspace end
        kind, r_first = BoundaryKind.WORKSPACE, float(br.param("r")[-1])
    return RayBranch(float(phi), br, sps, first, kind, r_first)
