"""Is the design point of a configuration usable? The plant's check before it runs a configuration.

The controllers are designed at the centre (q_r = 0), and every stability domain the monitor computes
is continued from the equilibrium there. A configuration (params, controller, ω0) is usable at its
design point iff

1. the closed loop builds: the gains are synthesised and finite;
2. the centre equilibrium exists: Newton on f(x, 0) = 0 from the designed state x = 0 converges to a
   state whose position is the centre (the bias of Γ_c makes f(0, 0) = 0 for every layout);
3. it is asymptotically stable: max_i Re λ_i(∂f/∂x (x*, 0)) < 0;
4. every cable pulls: T_k = Γ_k(x*, 0) / R > 0 for k = 1, 2, 3 (positive pretension);
5. it has a usable domain around it: on the disc |q_r| ≤ r_min = MIN_RADIUS_FRACTION·L (L = max_k |A_k|,
   the distance to the farthest winder: 0.1 mm for the paper's 1 m winders) the equilibrium continued
   from the centre exists, is asymptotically stable, has every tension > 0 and lies inside the winder
   triangle (:func:`near_centre_failure`).  The monitor's domain is refused by the same measure (its
   inradius about the centre below r_min, domain/errors.py), so every configuration the plant accepts
   gets a domain, and one that has none (PID ω0 = 0.01 rad/s: 45 µm) is refused here, before it runs.

What the model guarantees (and the tests check): at the centre Γ = Γ_c = C_moy·Π·1, with Π the
orthogonal projection onto null(J0ᵀ). For a winder triangle with the origin strictly inside,
0 = Σ μ_k A_k with μ_k > 0, so null(J0ᵀ) is spanned by n_k = μ_k |A_k| > 0 and
Γ_c = C_moy (n·1 / |n|²) n: every centre tension has the sign of C_moy, and C_moy ≤ 0 never gives
a positive pretension. The poles are placed at the centre by design (−ξω0 ± jω0√(1−ξ²), PID also
−ξω0), so 3 holds for every ω0 > 0, ξ > 0 up to round-off. The check still computes all four from
the model: it is what the plant refuses on, whatever the parameter ranges let through.

5 is not implied by 1-4: the design cancels the tension stiffness K0 = 1.5 C_moy/R only at the centre, and
away from it the uncancelled part, O(C_moy |q|/(R L²)), shifts the poles by O(|q|·C_moy/(R L² m ω0)) against
a stability margin ξω0, so the domain's radius scales like m ω0² R L²/C_moy: tiny for a slow loop or a light
platform under a strong pretension (PID ω0 = 0.05, C_moy = 10 N m, m = 0.1 kg: 0.7 µm).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import math

import numpy as np

from .closed_loop import ClosedLoop
from .controllers import ControllerKind
from .errors import EquilibriumNotFoundError, ModelError
from .geometry import edge_distances
from .parameters import CDPRParams

#: the position of the centre equilibrium may differ from (0, 0) by this fraction of the winders' scale
CENTRE_TOLERANCE = 1e-9
#: A usable domain contains the disc |q_r| ≤ MIN_RADIUS_FRACTION · L about the centre, L = max_k |A_k| the
#: distance to the farthest winder: 0.1 mm for the paper's 1 m winders, below any cable robot's positioning
#: accuracy (PID ω0 = 0.01 rad/s: 45 µm is refused; C_moy = 10 N m: 0.57 mm is served).  The plant checks it
#: here (condition 5), the domain by its inradius (domain/errors.py imports it).
MIN_RADIUS_FRACTION = 1e-4
#: Rays of the disc check (condition 5).  Where the disc is at stake (r* ~ r_min = 1e-4 L) the model is affine
#: in q to O(r/L): a simple eigenvalue's real part, a tension and an edge distance are affine in q, so each
#: piece of the boundary is a straight line and the domain near its inradius point a convex polygon.  A ray at
#: most π/K from the foot of the perpendicular meets it within r/cos(π/K): rays marched to r_min/cos(π/K)
#: (1.0048 r_min for K = 32) prove an inradius ≥ r_min, at the cost of refusing a domain whose inradius lies
#: in [r_min, 1.0048 r_min].
DISC_RAYS = 32
#: a step of the disc march is at least 1/DISC_FLOOR_STEPS of a ray: an unstable interval shorter than
#: that (1.6 µm for the paper's winders) is below the check's resolution
DISC_FLOOR_STEPS = 64
# Newton of the march: converged when the step is below this, in units of L (positions), L ω0 (velocities),
# L/ω0 (integral states)...
_NEWTON_TOL = 1e-10
# ... or when it no longer shrinks tenfold below this (the rounding floor of a weakly coupled integral state)
_NEWTON_FLOOR = 1e-6
_NEWTON_ITERATIONS = 10
# the step into the direction derivative of ∂f/∂x along the ray (forward difference), in units of L
_DERIVATIVE_STEP = 1e-7
# the failing radius is bisected to this relative width (for the reason's figure), in at most this many
# halvings (a configuration that fails at the centre's round-off, 1e-90 m, is refused without 300 of them)
_BISECTION_RTOL = 1e-3
_BISECTION_ITERATIONS = 40


def minimum_radius(params: CDPRParams) -> float:
    """r_min = MIN_RADIUS_FRACTION · L [m], L = max_k |A_k| (the centre to the farthest winder)."""
    return MIN_RADIUS_FRACTION * float(np.max(np.hypot(*params.winders_array.T)))


@dataclass(frozen=True)
class DesignPointCheck:
    """The outcome of :func:`check_design_point`: ``reason`` is '' when the design point is usable, else
    one line saying what fails, with the values involved."""

    reason: str
    equilibrium: np.ndarray | None = field(default=None, repr=False)
    eigenvalues: np.ndarray | None = field(default=None, repr=False)
    tensions: np.ndarray | None = field(default=None, repr=False)
    #: which condition of the module doc failed: '' or one of FAILED_CONDITIONS
    failed: str = ""
    #: condition 5: where the equilibrium continued from the centre first fails, else None
    near_centre: "NearCentreFailure | None" = field(default=None, repr=False)

    @property
    def usable(self) -> bool:
        return not self.reason


#: :attr:`DesignPointCheck.failed` values, one per condition of the module doc
SYNTHESIS, CENTRE_EQUILIBRIUM, CENTRE_STABILITY, CENTRE_TENSION, NEAR_CENTRE = (
    "synthesis", "centre_equilibrium", "centre_stability", "centre_tension", "near_centre")
FAILED_CONDITIONS = (SYNTHESIS, CENTRE_EQUILIBRIUM, CENTRE_STABILITY, CENTRE_TENSION, NEAR_CENTRE)


@dataclass(frozen=True)
class NearCentreFailure:
    """Condition 5 fails: on the ray at ``angle`` [rad] the equilibrium continued from the centre is
    ``what`` (unstable, a cable slack, outside the triangle, no equilibrium) at ``radius`` [m] and was usable at
    ``radius_usable`` (the bisection's bracket, relative width 1e-3, or 2⁻⁴⁰ of the first step); ``detail``
    names the value."""

    radius: float
    radius_usable: float
    angle: float
    what: str
    detail: str


def check_design_point(params: CDPRParams, kind: ControllerKind | str, omega0: float, *,
                       names: Mapping[str, str] | None = None, min_radius: float | None = None) -> DesignPointCheck:
    """Check the five conditions of the module doc (stops at the first that fails).

    ``names`` maps the model's field names (``c_moy``, ``xi``, ``omega0`` ...) to the names the reason
    should use for them (a node's parameter names); by default the field names.  ``min_radius`` [m] is the
    disc of condition 5 (default :func:`minimum_radius`; 0: conditions 1-4 only).
    """
    name = dict(names or {}).get
    try:
        closed_loop = ClosedLoop(params, kind, omega0)
    except (ModelError, ValueError, ArithmeticError) as error:   # LinAlgError is a ValueError
        return DesignPointCheck(f"the controller cannot be synthesised: {_one_line(error)}", failed=SYNTHESIS)
    gains = closed_loop.design.gains
    if not all(np.all(np.isfinite(g)) for g in gains if isinstance(g, np.ndarray)):
        return DesignPointCheck(f"the controller gains are not finite ({closed_loop.kind.value}, "
                                f"{name('omega0', 'omega0')} {omega0:g} rad/s)", failed=SYNTHESIS)
    q_ref = np.zeros(2)
    try:
        x = closed_loop.solve_equilibrium(q_ref)
    except EquilibriumNotFoundError as error:
        return DesignPointCheck(f"no equilibrium at the centre: {_one_line(error)}", failed=CENTRE_EQUILIBRIUM)
    scale = float(np.max(np.hypot(*params.winders_array.T)))
    if float(np.hypot(x[0], x[1])) > CENTRE_TOLERANCE * scale:
        return DesignPointCheck(f"the equilibrium for the centre reference is at ({x[0]:.3g}, {x[1]:.3g}) m, "
                                f"not at the centre", equilibrium=x, failed=CENTRE_EQUILIBRIUM)
    eigenvalues = np.linalg.eigvals(closed_loop.jacobian_state(x, q_ref))
    worst = eigenvalues[int(np.argmax(eigenvalues.real))]
    if not worst.real < 0.0:
        return DesignPointCheck(
            f"the centre equilibrium is not asymptotically stable: eigenvalue {worst.real:+.3g}"
            f"{worst.imag:+.3g}j has Re >= 0 ({closed_loop.kind.value}, {name('omega0', 'omega0')} {omega0:g} rad/s, "
            f"{name('xi', 'xi')} {params.xi:g})", equilibrium=x, eigenvalues=eigenvalues, failed=CENTRE_STABILITY)
    tensions = closed_loop.cable_tensions(x, q_ref)
    slack = [k for k in range(len(tensions)) if not tensions[k] > 0.0]
    if slack:
        # every slack cable is named: equal tensions (the paper's triangle) differ only by round-off
        which = (f"cable {slack[0] + 1} tension" if len(slack) == 1 else
                 f"cables {', '.join(str(k + 1) for k in slack)} tensions")
        values = ", ".join(f"{tensions[k]:.3g}" for k in slack)
        return DesignPointCheck(
            f"{which} at the centre {values} N ({name('c_moy', 'c_moy')} {params.c_moy:g} N m gives no positive "
            f"pretension: the centre tensions have the sign of {name('c_moy', 'c_moy')})",
            equilibrium=x, eigenvalues=eigenvalues, tensions=tensions, failed=CENTRE_TENSION)
    radius = minimum_radius(params) if min_radius is None else float(min_radius)
    try:
        failure = near_centre_failure(closed_loop, x, radius) if radius > 0.0 else None
    except (ArithmeticError, ValueError) as error:   # LinAlgError is a ValueError: refused, not a traceback
        return DesignPointCheck(f"no usable domain near the centre: its check failed: {_one_line(error)}",
                                equilibrium=x, eigenvalues=eigenvalues, tensions=tensions, failed=NEAR_CENTRE)
    if failure is not None:
        reach = radius / math.cos(math.pi / DISC_RAYS)
        return DesignPointCheck(
            f"no usable domain near the centre: {failure.what} at {failure.radius * 1e3:.3g} mm on the ray at "
            f"{math.degrees(failure.angle):g}° ({failure.detail}; a domain must contain the disc of "
            f"{radius * 1e3:.3g} mm about the centre, {MIN_RADIUS_FRACTION:g} of the farthest winder's distance: "
            f"{DISC_RAYS} rays to {reach * 1e3:.4g} mm)",
            equilibrium=x, eigenvalues=eigenvalues, tensions=tensions, failed=NEAR_CENTRE, near_centre=failure)
    return DesignPointCheck("", equilibrium=x, eigenvalues=eigenvalues, tensions=tensions)


def near_centre_failure(closed_loop: ClosedLoop, x_centre: np.ndarray, radius: float,
                        n_rays: int = DISC_RAYS) -> NearCentreFailure | None:
    """Condition 5 on ``n_rays`` rays θ_j = 2πj/K from the centre to r_min/cos(π/K) (``radius`` = r_min; why
    that reach proves the disc: :data:`DISC_RAYS`): None if the equilibrium continued from ``x_centre`` stays
    usable on all of them, else the smallest radius where it fails.

    Along each ray q = s u the rays march together (one batch: ~2 ms for 32 rays when the domain is large).
    At a usable point x(s), with A = ∂f/∂x = V Λ V⁻¹, the tangent x' = −A⁻¹ (∂f/∂q_r) u and
    D = dA/ds ≈ (A(x + ε x', (s + ε) u) − A)/ε, the eigenvalues of the linearised A + t D lie in the
    Gershgorin discs of Λ + t V⁻¹DV, centred λ_j + t (V⁻¹DV)_jj with radius t Σ_{i≠j} |(V⁻¹DV)_ji|: none
    reaches the imaginary axis for t < −Re λ_j / Σ_i |(V⁻¹DV)_ji| (every eigenvalue is watched, the one
    nearest the axis binds; a repeated or nearly defective one only makes the bound smaller).  Tensions
    (affine in the state: T' = (Γ(x + x', q + u) − Γ(x, q))/R exactly) and the edge distances n·x[:2] + o get
    t < T_k/(−T'_k) and e/(−e').  The step is half the smallest of these bounds (the linearisation's
    remainder, O(t/L) relative on this disc, cannot close the other half), at least 1/DISC_FLOOR_STEPS of
    the ray; the new point is Newton's from x + t x' (a failed Newton counts as the equilibrium lost).  A
    point that is not usable is bracketed by bisection to 1e-3 of its radius."""
    eq = closed_loop.equations
    params = closed_loop.params
    winders = params.winders_array
    scale = float(np.max(np.hypot(*winders.T)))
    reach = radius / math.cos(math.pi / n_rays)
    floor = reach / DISC_FLOOR_STEPS
    eps = _DERIVATIVE_STEP * scale
    n = closed_loop.n_states
    omega0 = float(closed_loop.omega0)
    unit = np.full(n, scale)
    unit[2:4] = scale * omega0
    unit[4:] = scale / omega0
    angles = 2.0 * np.pi * np.arange(n_rays) / n_rays
    U = np.c_[np.cos(angles), np.sin(angles)]

    def newton(x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        converged = np.zeros(len(x), dtype=bool)
        previous = np.full(len(x), np.inf)
        for _ in range(_NEWTON_ITERATIONS):
            dx, solved = _solve_rows(eq.jacobian_state(x, q), eq.rhs(x, q))
            x = np.where(solved[:, None], x - dx, np.nan)   # a singular Jacobian: no equilibrium continued there
            with np.errstate(invalid="ignore"):
                size = np.max(np.abs(dx) / unit, axis=1)
                converged = (size <= _NEWTON_TOL) | ((size <= _NEWTON_FLOOR) & (size > 0.1 * previous))
            previous = size
            if np.all(converged | ~solved):
                break
        return x, converged & np.all(np.isfinite(x), axis=1)

    def evaluate(s: np.ndarray, u: np.ndarray, x: np.ndarray, converged: np.ndarray) -> _MarchPoints:
        m = len(s)
        q = s[:, None] * u
        A, B = eq.jacobians(x, q)
        finite = converged & np.all(np.isfinite(A), axis=(1, 2))
        lam, V = np.full((m, n), np.nan, dtype=complex), np.zeros((m, n, n), dtype=complex)
        rows = np.flatnonzero(finite)
        try:
            lam[rows], V[rows] = np.linalg.eig(A[rows])
        except np.linalg.LinAlgError:        # numpy's batched eig fails every row for one: row by row
            for k in rows:
                try:
                    lam[k], V[k] = np.linalg.eig(A[k])
                except np.linalg.LinAlgError:
                    finite[k] = False
        torques = eq.torques(x, q)
        tensions = torques / params.radius
        edges = edge_distances(x[:, :2], winders)
        with np.errstate(invalid="ignore"):
            usable = finite & (np.max(lam.real, axis=1) < 0.0) & (np.min(tensions, axis=1) > 0.0) \
                & (np.min(edges, axis=1) > 0.0)
        tangent, step = np.zeros_like(x), np.zeros(m)
        g = np.flatnonzero(usable)
        if g.size:
            tg, solved = _solve_rows(A[g], -(B[g] @ u[g][..., None])[..., 0])
            usable[g[~solved]] = False
            tg = np.where(solved[:, None], tg, 0.0)
            dA = (eq.jacobian_state(x[g] + eps * tg, q[g] + eps * u[g]) - A[g]) / eps
            # a defective A (singular eigenvectors) gets no Gershgorin bound: the floor step
            moved, solved_v = _solve_rows(V[g], dA @ V[g])
            rates = np.where(solved_v[:, None], np.sum(np.abs(moved), axis=2), np.inf)
            with np.errstate(divide="ignore", invalid="ignore"):
                bound = np.min(np.where(rates > 0.0, -lam[g].real / rates, np.inf), axis=1)
                dT = (eq.torques(x[g] + tg, q[g] + u[g]) - torques[g]) / params.radius
                bound = np.minimum(bound, np.min(np.where(dT < 0.0, tensions[g] / -dT, np.inf), axis=1))
                de = edge_distances(x[g, :2] + tg[:, :2], winders) - edges[g]   # affine: exact
                bound = np.minimum(bound, np.min(np.where(de < 0.0, edges[g] / -de, np.inf), axis=1))
            tangent[g], step[g] = tg, 0.5 * np.nan_to_num(bound, nan=0.0)
        return _MarchPoints(usable, tangent, step, lam, tensions, edges, finite)

    s = np.zeros(n_rays)
    X = np.repeat(np.asarray(x_centre, dtype=float)[None], n_rays, axis=0)
    points = evaluate(s, U, X, np.ones(n_rays, dtype=bool))
    tangent, step = points.tangent, points.step
    marching = points.usable.copy()
    failed_at = np.where(points.usable, np.inf, 0.0)
    at_failure = _Failures(n_rays, n)
    at_failure.record(np.flatnonzero(~points.usable), points, ~points.usable)
    while marching.any():
        rays = np.flatnonzero(marching)
        h = np.minimum(reach - s[rays], np.maximum(step[rays], floor))
        s_new = s[rays] + h
        x_new, converged = newton(X[rays] + h[:, None] * tangent[rays], s_new[:, None] * U[rays])
        points = evaluate(s_new, U[rays], x_new, converged)
        good, bad = rays[points.usable], rays[~points.usable]
        s[good], X[good] = s_new[points.usable], x_new[points.usable]
        tangent[good], step[good] = points.tangent[points.usable], points.step[points.usable]
        failed_at[bad] = s_new[~points.usable]
        at_failure.record(bad, points, ~points.usable)
        marching[bad] = False
        marching[good[s[good] >= reach]] = False
    failing = np.flatnonzero(np.isfinite(failed_at))
    if not failing.size:
        return None
    # bisect [s (usable), failed_at (not)] on every failing ray, then report the smallest
    lo, hi = s[failing].copy(), failed_at[failing].copy()
    x_lo, t_lo = X[failing].copy(), tangent[failing].copy()
    for _ in range(_BISECTION_ITERATIONS):
        wide = hi - lo > _BISECTION_RTOL * hi
        if not wide.any():
            break
        mid = np.where(wide, 0.5 * (lo + hi), hi)
        x_mid, converged = newton(x_lo + (mid - lo)[:, None] * t_lo, mid[:, None] * U[failing])
        points = evaluate(mid, U[failing], x_mid, converged)
        up = wide & points.usable
        down = wide & ~points.usable
        lo[up], x_lo[up], t_lo[up] = mid[up], x_mid[up], points.tangent[up]
        hi[down] = mid[down]
        at_failure.record(failing[down], points, down)
    k = int(np.argmin(hi))
    ray = int(failing[k])
    what, detail = at_failure.describe(ray)
    return NearCentreFailure(float(hi[k]), float(lo[k]), float(angles[ray]), what, detail)


def _solve_rows(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, solved): x[k] = A[k]⁻¹ b[k] for a batch ((m, n, n), (m, n) or (m, n, p)); numpy's batched solve
    fails every row for one singular or non-finite one, so then row by row (unsolved rows: NaN)."""
    vector = b.ndim == A.ndim - 1
    rhs = b[..., None] if vector else b
    try:
        x = np.linalg.solve(A, rhs)
        solved = np.all(np.isfinite(x), axis=(1, 2))
    except np.linalg.LinAlgError:
        x = np.full(rhs.shape, np.nan, dtype=np.result_type(A, rhs))
        solved = np.zeros(len(A), dtype=bool)
        for k in range(len(A)):
            try:
                x[k] = np.linalg.solve(A[k], rhs[k])
                solved[k] = bool(np.all(np.isfinite(x[k])))
            except np.linalg.LinAlgError:
                pass
    return (x[..., 0] if vector else x), solved


@dataclass
class _MarchPoints:
    usable: np.ndarray
    tangent: np.ndarray
    step: np.ndarray
    eigenvalues: np.ndarray
    tensions: np.ndarray
    edges: np.ndarray
    computed: np.ndarray        # converged to a finite equilibrium with a finite Jacobian and its eigenvalues


class _Failures:
    """What made each ray's innermost not-usable point so (kept as the march and the bisection find them)."""

    def __init__(self, n_rays: int, n_states: int) -> None:
        self.computed = np.zeros(n_rays, dtype=bool)
        self.eigenvalues = np.full((n_rays, n_states), np.nan, dtype=complex)
        self.tensions = np.full((n_rays, 3), np.nan)
        self.edges = np.full((n_rays, 3), np.nan)

    def record(self, rays: np.ndarray, points: _MarchPoints, which: np.ndarray) -> None:
        self.computed[rays] = points.computed[which]
        self.eigenvalues[rays] = points.eigenvalues[which]
        self.tensions[rays] = points.tensions[which]
        self.edges[rays] = points.edges[which]

    def describe(self, ray: int) -> tuple[str, str]:
        """(what fails, the value) on ``ray``: no equilibrium, an eigenvalue with Re >= 0, a slack cable, an edge."""
        if not self.computed[ray]:
            return "the equilibrium continued from the centre ends", "a fold: Newton finds none past it"
        lam = self.eigenvalues[ray]
        worst = lam[int(np.argmax(lam.real))]
        if not worst.real < 0.0:
            pair = f" ± {abs(worst.imag):.3g}j" if worst.imag else ""
            return "unstable", f"eigenvalue {worst.real:+.2g}{pair}"
        k = int(np.argmin(self.tensions[ray]))
        if not self.tensions[ray, k] > 0.0:
            return f"cable {k + 1} slack", f"T{k + 1} = {self.tensions[ray, k]:.2g} N"
        return "the equilibrium leaves the winder triangle", f"edge distance {float(np.min(self.edges[ray])):.2g} m"


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())


__all__ = ["CENTRE_EQUILIBRIUM", "CENTRE_STABILITY", "CENTRE_TENSION", "CENTRE_TOLERANCE", "DISC_FLOOR_STEPS",
           "DISC_RAYS", "DesignPointCheck", "FAILED_CONDITIONS", "MIN_RADIUS_FRACTION", "NEAR_CENTRE",
           "NearCentreFailure", "SYNTHESIS", "check_design_point", "minimum_radius", "near_centre_failure"]
