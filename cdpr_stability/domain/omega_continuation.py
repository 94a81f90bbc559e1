"""(ω0, r) two-parameter continuation of the first loss of stability along fixed directions φ.

For a direction φ the reference is q_r = r (cos φ, sin φ).  At the start frequency ω0* the first
instability on the ray is found by :func:`.rays.ray_oracle`; from there the engine continues the
codim-1 curve in the (ω0, r) plane with the minimally augmented systems of
:mod:`cdpr_stability.continuation.codim2`:

* PID (Hopf): :func:`~cdpr_stability.continuation.continue_hopf_curve`, tests BT, ZH, HH, GH;
* PD (fold):  :func:`~cdpr_stability.continuation.continue_fold_curve`, tests CP, BT, ZH (BP).

The continuation problem is :func:`.problems.ray_problem`: parameters (r, φ, ω0, m, I, R, b, ξ, C_moy), free
("omega0", "r").  On the three symmetric rays of the PD (toward the triangle's edge midpoints, e.g. +y)
the first instability is a symmetry-breaking pitchfork for every ω0: the curve {f = 0, det f_x = 0} is
then a line of pitchforks, on which the fold coefficient vanishes identically (by the mirror symmetry),
so the CP and BP test functions are only rounding noise.  There CP/BP detection is switched off and the
curve is reported as ``branch_point`` (in the (x_r, y_r) plane these pitchforks are the cusp tips of the
fold curve, at every ω0 -- see :mod:`.boundary`).

Also reported, for the paper's claim ("at (x, y) = (0, 0) MatCont detects a double Hopf point (HH) for the
PID and a cusp (CP) for the PD at the lowest ω0"): the codim-2 test quantities at the low-ω0 end of each
curve (the real part of the non-critical eigenvalues relative to ω0 -- zero at HH/BT/ZH -- and the fold
coefficient -- zero at CP) and the power-law r ≈ c ω0^k of the curve's approach to the centre.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..model import CDPRParams, ClosedLoop
from .kinds import BoundaryKind, ray_direction
from .problems import ray_problem
from .rays import ray_oracle

#: The paper's ω0 ranges (Section IV.B).
PAPER_OMEGA0_RANGE = {"pid": (0.2, 0.65), "pd": (0.1, 1.0)}
#: The paper's study frequencies (start points of the curves).
STUDY_OMEGA0 = {"pid": 0.5, "pd": 0.8}
#: Directions of the default study: 0° (between winder and edge), 30° (toward winder A1), 90° (toward the
#: midpoint of edge A1A2).  By the dihedral symmetry every direction is equivalent to one in [30°, 90°].
DEFAULT_PHIS_DEG = (0.0, 30.0, 90.0)
CODIM2_KINDS = ("CP", "BT", "ZH", "HH", "GH", "BP")


class CurveEnd(str, enum.Enum):
    """Why an (ω0, r) stability curve stops being the boundary r*(ω0) at one of its ends."""

    OMEGA0_BOUND = "omega0_bound"            # the end of the requested ω0 range
    WORKSPACE = "workspace"                  # the reference or the equilibrium reaches an edge, or a winder
    TENSION = "tension"                      # a cable's winding torque reaches the floor Γ_min
    OTHER_INSTABILITY = "other_instability"  # another loss of stability comes first on the ray
    CODIM2 = "codim2"                        # the first instability changes kind at a codim-2 point of the curve
    STEP_TOO_SMALL = "step_too_small"        # the engine's step fell below its minimum, nothing binds there
    MAX_POINTS = "max_points"                # the engine's point budget ran out
    ENGINE = "engine"                        # another engine termination (its name in ``detail``)


#: the words of each end reason in texts
CURVE_END_WORDS = {CurveEnd.OMEGA0_BOUND: "end of the ω0 range", CurveEnd.WORKSPACE: "workspace limit",
                   CurveEnd.TENSION: "tension limit", CurveEnd.OTHER_INSTABILITY: "another instability first",
                   CurveEnd.CODIM2: "codim-2 point", CurveEnd.STEP_TOO_SMALL: "engine step too small",
                   CurveEnd.MAX_POINTS: "engine point budget", CurveEnd.ENGINE: "engine stop"}
#: workspace limits (``detail`` of a WORKSPACE end or piece): what reaches the triangle's boundary
WORKSPACE_LIMITS = {"reference_edge": "the reference reaches the triangle's edge",
                    "edge": "the equilibrium reaches an edge", "winder": "the equilibrium runs into a winder"}


@dataclass
class CurveEndPoint:
    """One end of an (ω0, r) curve: the reason, where (ω0 [rad/s], r [m]) and a detail (which workspace
    limit, which codim-2 point, the engine's termination)."""

    reason: CurveEnd
    omega0: float
    r: float
    detail: str = ""

    def to_dict(self) -> dict:
        return {"reason": self.reason.value, "omega0": self.omega0, "r": self.r, "detail": self.detail}

    def text(self) -> str:
        what = WORKSPACE_LIMITS.get(self.detail, self.detail) if self.detail != self.reason.value else ""
        return (f"{self.reason.value} at ω0 = {self.omega0:.4f} rad/s, r = {self.r:.5f} m"
                + (f" ({what})" if what else ""))


def constraint_margins(params: CDPRParams, controller: str, phi: float, omega0: np.ndarray, r: np.ndarray,
                       states: np.ndarray, gamma_min: float = 0.0) -> dict[str, np.ndarray]:
    """The workspace and tension margins at points (ω0_i, r_i, x_i) of a curve on the ray φ, > 0 where
    the constraint holds: ``reference_edge`` = r_exit(φ) − r (the reference in the triangle),
    ``edge`` = min_j edge_j(x) (the equilibrium in it), ``winder`` = min_k |x − A_k| (its distance to the
    nearest winder), ``tension`` = min_k Γ_k(x, q_r) − Γ_min [N m] (the closed loop at each ω0)."""
    from ..model.geometry import edge_distances
    from .margin import triangle_exit_radius

    W = np.asarray(params.winders_array, dtype=float)
    X = np.asarray(states, dtype=float)
    r = np.asarray(r, dtype=float)
    q = r[:, None] * ray_direction(phi)
    exit_r = float(triangle_exit_radius(W, np.array([phi]))[0])
    tension = np.array([float(np.min(ClosedLoop(params, controller, float(w)).winding_torques(x, qq)))
                        for w, x, qq in zip(omega0, X, q)]) - gamma_min
    return {"reference_edge": exit_r - r, "edge": np.min(edge_distances(X[:, 0:2], W), axis=1),
            "winder": np.min(np.hypot(X[:, None, 0] - W[None, :, 0], X[:, None, 1] - W[None, :, 1]), axis=1),
            "tension": tension}


#: a curve that the engine ends closer than this to a winder or an edge (relative to the triangle's size)
#: ends at the workspace: the model is singular at a winder (d_k → 0), which is what stops the engine
WORKSPACE_BAND = 1e-2


def curve_ends(params: CDPRParams, controller: str, phi: float, omega0: np.ndarray, r: np.ndarray,
               states: np.ndarray, start: int, termination: str | tuple[str, str], omega0_range: Sequence[float],
               gamma_min: float = 0.0) -> tuple[CurveEndPoint, CurveEndPoint]:
    """(low end, high end) of a curve sorted by ω0, walking from its start point ``start`` outward:
    the first point where a workspace or tension margin (:func:`constraint_margins`) turns ≤ 0 ends it
    there (ω0 and r interpolated linearly in that margin); else the ω0 bound if reached; else the engine's
    ``termination``, read as a workspace end when its last point is within :data:`WORKSPACE_BAND` of a
    winder or an edge (``termination``: one for both ends, or (low end's, high end's))."""
    lo, hi = map(float, omega0_range)
    terms = (termination, termination) if isinstance(termination, str) else tuple(termination)
    m = constraint_margins(params, controller, phi, omega0, r, states, gamma_min)
    size = float(np.max(np.hypot(*np.asarray(params.winders_array, float).T)))
    names = ("reference_edge", "edge", "tension")

    def walk(idx: list[int], low: bool) -> CurveEndPoint:
        prev = None
        for i in idx:
            bad = [k for k in names if m[k][i] <= 0.0]
            if bad and prev is not None:
                # the first to cross; at a tie the workspace (PID: a cable goes slack exactly where the
                # reference meets an edge), as the domain's kinds rank it
                frac = {key: m[key][prev] / (m[key][prev] - m[key][i]) for key in bad}
                first = min(frac.values())
                k = min((key for key in bad if frac[key] <= first + 1e-3), key=lambda key: key == "tension")
                f = frac[k]
                w = float(omega0[prev] + f * (omega0[i] - omega0[prev]))
                rr = float(r[prev] + f * (r[i] - r[prev]))
                reason = CurveEnd.TENSION if k == "tension" else CurveEnd.WORKSPACE
                return CurveEndPoint(reason, w, rr, "tension" if k == "tension" else k)
            prev = i
        i = idx[-1]
        w, rr = float(omega0[i]), float(r[i])
        if (w <= lo + 1e-9) if low else (w >= hi - 1e-9):
            return CurveEndPoint(CurveEnd.OMEGA0_BOUND, w, rr, "")
        if m["winder"][i] < WORKSPACE_BAND * size:
            return CurveEndPoint(CurveEnd.WORKSPACE, w, rr, "winder")
        if m["edge"][i] < WORKSPACE_BAND * size:
            return CurveEndPoint(CurveEnd.WORKSPACE, w, rr, "edge")
        term = terms[0] if low else terms[1]
        reason = {"step_too_small": CurveEnd.STEP_TOO_SMALL, "max_points": CurveEnd.MAX_POINTS}.get(
            term, CurveEnd.ENGINE)
        return CurveEndPoint(reason, w, rr, term)

    n = len(omega0)
    start = int(np.clip(start, 0, n - 1))
    return walk(list(range(start, -1, -1)), True), walk(list(range(start, n)), False)


@dataclass
class OmegaCodim2:
    """A codim-2 point met on an (ω0, r) curve."""

    kind: str
    omega0: float
    r: float
    q_ref: np.ndarray
    state: np.ndarray
    data: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "omega0": self.omega0, "r": self.r, "q_ref": self.q_ref.tolist(),
                "position": self.state[:2].tolist(),
                "data": {k: float(v) for k, v in self.data.items() if isinstance(v, (int, float, np.floating))}}


@dataclass
class OmegaCurve:
    """The first-instability curve r*(ω0) on the ray φ (engine continuation in (ω0, r))."""

    phi: float
    controller: str
    curve_kind: str                      # 'hopf', 'fold' or 'branch_point' (line of symmetric pitchforks)
    start: dict                          # the oracle's start point: omega0, r, kind
    omega0: np.ndarray                   # (N,) along the curve, increasing
    r: np.ndarray                        # (N,)
    states: np.ndarray                   # (N, n)
    eigenvalues: np.ndarray              # (N, n) complex
    codim2: list[OmegaCodim2]
    termination: str
    branch: Any = None                   # the engine's continuation.Branch (ω0 order as computed)
    problem: Any = None                  # the ContinuationProblem (ray_problem at this φ)
    systems: Any = None                  # builder of the engine curve system at a curve point
    elapsed_s: float = 0.0
    ends: tuple[CurveEndPoint, CurveEndPoint] | None = None   # (low-ω0 end, high-ω0 end): why the curve stops there
    _low_end: dict | None = None

    # ---------------------------------------------------------------- queries
    @property
    def q_ref(self) -> np.ndarray:
        return self.r[:, None] * ray_direction(self.phi)

    def point_at(self, omega0: float) -> tuple[float, np.ndarray]:
        """(r, state) of the curve at ``omega0``, Newton-corrected on the engine's augmented system with
        ω0 fixed (from the nearest computed point), so exact to the Newton tolerance."""
        lo, hi = float(self.omega0[0]), float(self.omega0[-1])
        if not lo - 1e-12 <= omega0 <= hi + 1e-12:
            raise ValueError(f"ω0 = {omega0} is outside the computed curve [{lo:.6g}, {hi:.6g}]")
        k = int(np.argmin(np.abs(self.omega0 - omega0)))
        z = self._z(k)
        sys = self.systems(z)
        n = self.problem.n
        # tangent predictor from the computed point to the ω0 level, then Newton with ω0 fixed
        t = np.linalg.svd(sys.residual_jacobian(z)[1])[2][-1]
        if abs(t[n]) > 1e-12:
            z = z + t * (omega0 - z[n]) / t[n]
        z[n] = omega0
        for _ in range(30):
            F, J = sys.residual_jacobian(z)
            row = np.zeros(z.size)
            row[n] = 1.0
            dz = np.linalg.solve(np.vstack([J, row]), -np.concatenate([F, [z[n] - omega0]]))
            z = z + dz
            if np.max(np.abs(dz)) < 1e-14 * (1.0 + np.max(np.abs(z))):
                break
        return float(z[n + 1]), z[:n].copy()

    def r_at(self, omega0: float) -> float:
        return self.point_at(omega0)[0]

    def _z(self, k: int) -> np.ndarray:
        z = np.concatenate([self.states[k], [self.omega0[k], self.r[k]]])
        if self.curve_kind == "hopf":
            ev = self.eigenvalues[k]
            z = np.append(z, float(np.max(np.abs(ev[np.argsort(np.abs(ev.real))[:2]].imag))) ** 2)
        return z

    def detach(self) -> OmegaCurve:
        """This curve without its engine objects (closures, not picklable: a worker's result carries
        arrays only, :meth:`point_at` then needs an in-process curve); :meth:`low_end` is computed first,
        while the problem is there."""
        self.low_end()
        self.branch = self.problem = self.systems = None
        return self

    def low_end(self) -> dict:
        """Codim-2 test quantities at the lowest ω0 of the curve and the power law r ≈ c ω0^k there."""
        if self._low_end is None:
            self._low_end = self._compute_low_end()
        return self._low_end

    def _compute_low_end(self) -> dict:
        i = 0
        ev = self.eigenvalues[i]
        w = float(self.omega0[i])
        ncrit = 2 if self.curve_kind == "hopf" else 1
        order = np.argsort(np.abs(ev.real))
        rest = ev[order[ncrit:]]
        out = {"omega0": w, "r": float(self.r[i]), "position": self.states[i][:2].tolist(),
               "critical_eigenvalues": [[float(e.real), float(e.imag)] for e in ev[order[:ncrit]]],
               "noncritical_max_real": float(np.max(rest.real)),
               "noncritical_max_real_over_omega0": float(np.max(rest.real) / w),
               # HH needs a second pair ±iω2: the largest real part among the other complex eigenvalues
               "second_pair_max_real_over_omega0": (float(np.max(rest[np.abs(rest.imag) > 1e-9].real) / w)
                                                    if np.any(np.abs(rest.imag) > 1e-9) else None),
               "eigenvalues_over_omega0": [[float(e.real / w), float(e.imag / w)] for e in ev]}
        m = min(len(self.omega0), 6)
        if m >= 2 and np.all(self.r[:m] > 0):
            k, logc = np.polyfit(np.log(self.omega0[:m]), np.log(self.r[:m]), 1)
            out["power_law"] = {"k": float(k), "c": float(math.exp(logc))}
        if self.curve_kind != "hopf":
            from ..continuation import fold_coefficient
            p = self.problem.p0.copy()
            p[2], p[0] = w, self.r[i]
            try:
                out["fold_coefficient_a"] = float(fold_coefficient(self.problem, self.states[i], p, 0)["a"])
            except Exception:            # noqa: BLE001 - diagnostic only
                out["fold_coefficient_a"] = float("nan")
        return out

    def to_dict(self, *, points: bool = True) -> dict:
        d = {"phi": self.phi, "phi_deg": math.degrees(self.phi), "controller": self.controller,
             "curve_kind": self.curve_kind, "start": self.start, "termination": self.termination,
             "omega0_range": [float(self.omega0[0]), float(self.omega0[-1])],
             "r_range": [float(self.r.min()), float(self.r.max())], "n_points": int(len(self.r)),
             "codim2": [c.to_dict() for c in self.codim2], "low_end": self.low_end(),
             "ends": ({"low": self.ends[0].to_dict(), "high": self.ends[1].to_dict()} if self.ends else None),
             "elapsed_s": self.elapsed_s}
        if points:
            d["omega0"] = self.omega0.tolist()
            d["r"] = self.r.tolist()
        return d


def _settings(lo: float, hi: float, detect=None):
    from ..continuation import ContinuationSettings

    return ContinuationSettings(init_step=0.005, max_step=0.02, max_points=400, detect=detect,
                                bounds={"omega0": (lo, hi), "r": (1e-9, 2.0)})


#: How many times a line of pitchforks stopped short of the ω0 bound is resumed (:func:`_resume_on_mirror_line`).
MIRROR_RESUMES = 4
#: a resume that fails at its first step is tried again from this far back along the curve in ω0 [rad/s]
RESUME_BACK = 0.02


class _MergedBranch:
    """The points of several engine runs of one curve, as the ``param`` / ``x`` / ``p`` / ``eigenvalues`` /
    ``special_points`` / ``termination`` of one branch (the first run's other attributes)."""

    def __init__(self, runs: list) -> None:
        self.runs = runs
        self.x = np.vstack([r.x for r in runs])
        self.p = np.vstack([r.p for r in runs])
        self.eigenvalues = np.vstack([r.eigenvalues for r in runs])
        self.special_points = [sp for r in runs for sp in r.special_points]
        self.termination = runs[-1].termination
        self.message = "; resumed on the mirror line: ".join(r.message for r in runs)

    def param(self, name: str) -> np.ndarray:
        return np.concatenate([r.param(name) for r in self.runs])

    def __len__(self) -> int:
        return len(self.x)

    def __getattr__(self, name: str):
        return getattr(self.runs[0], name)


def _resume_on_mirror_line(br, pb, phi: float, free, lo: float, hi: float, st, r_exit: float = math.inf):
    """A line of symmetric pitchforks (PD, a ray toward an edge midpoint) continued to both ω0 bounds.

    On the mirror line through φ the critical eigenvector is antisymmetric and the fold test function is
    even across the line, so the engine's fold system has no component across it: its corrector drifts
    off the line by rounding (~1e-6 per step, growing) until the steps shrink below the minimum, short of
    the bound at an ω0 that depends on the last bits of the model (and of the engine: either end).  Each
    end short of its bound is then resumed from its extreme point projected back onto the line
    (x ← (x + mirror(x))/2), up to :data:`MIRROR_RESUMES` times per end, with the ω0 bound on the traced
    side moved to that point (only the rest of the range is traced).  An upper end past ``r_exit`` (the
    triangle's exit on the ray: the reference is outside the workspace, the line bounds nothing there;
    PD +y from ω0 ≈ 0.97) is not resumed: each resume costs a curve run."""
    from ..continuation import ContinuationError, continue_fold_curve
    from .symmetry import apply_blocks, mirror

    runs = [br]
    for upward in (True, False):
        for _ in range(MIRROR_RESUMES):
            W = np.concatenate([r.param("omega0") for r in runs])
            R = np.concatenate([r.param("r") for r in runs])
            X = np.vstack([r.x for r in runs])
            Pm = np.vstack([r.p for r in runs])
            k = int(np.argmax(W) if upward else np.argmin(W))
            if (W[k] >= hi - 1e-9 or R[k] >= r_exit) if upward else W[k] <= lo + 1e-9:
                break
            more = None
            # from the extreme point, else from one RESUME_BACK in ω0 before it (the last steps drifted most)
            for j in (k, int(np.argmin(np.abs(W - (W[k] - RESUME_BACK if upward else W[k] + RESUME_BACK))))):
                x = np.asarray(X[j], dtype=float)
                x = 0.5 * (x + apply_blocks(x, mirror(phi)))
                # one direction, away from the traced part (dω0 > 0 forward), the whole range as bounds: the
                # corrected start may lie a little past the extreme point, so a bound there is not a stop
                try:
                    more = continue_fold_curve(pb, (x, np.asarray(Pm[j], dtype=float)), free=free,
                                               settings=dataclasses.replace(st, backward=not upward))
                    break
                except ContinuationError:
                    continue
            if more is None:
                # the resumed run fails at its first step (past ω0 ≈ 1.1 the +y line of pitchforks runs out
                # of the triangle, where it bounds nothing): the curve ends there, with its reason
                break
            Wm = more.param("omega0") if len(more) else np.array([W[k]])
            if len(more) < 2 or (np.max(Wm) <= W[k] + 1e-9 if upward else np.min(Wm) >= W[k] - 1e-9):
                break
            runs.append(more)
    return br if len(runs) == 1 else _MergedBranch(runs)


def _end_terminations(br) -> tuple[str, str]:
    """The engine's termination at the low-ω0 and the high-ω0 end of a curve: of the run that reached each
    end (a resumed run's own; a two-direction run's 'backward' / 'forward' part of its message: the
    orientation is dω0 > 0 forward)."""
    import re

    runs = br.runs if isinstance(br, _MergedBranch) else [br]
    out = []
    for pick, word in ((np.argmin, "backward"), (np.argmax, "forward")):
        ends = [float(pick(r.param("omega0"))) if len(r) else math.nan for r in runs]
        run = runs[int(pick(ends))]
        term = run.termination.value if run.termination else ""
        m = re.search(rf"{word}: (\w+)", getattr(run, "message", "") or "")
        out.append(m.group(1) if m else term)
    return out[0], out[1]


def continue_omega_ray(params: CDPRParams, kind: str, phi: float, *, omega0_range: Sequence[float] | None = None,
                       omega0_start: float | None = None, min_tension: float = 0.0) -> OmegaCurve:
    """Continue the first instability on the ray φ in (ω0, r) over ``omega0_range`` (default: the paper's)
    from ``omega0_start`` (default: the study ω0, clipped into the range).  ``ends``: why the curve stops
    bounding at each end (:func:`curve_ends`, the tension floor ``min_tension`` [N]); the engine may
    follow it past a workspace or tension limit, where it bounds nothing (:mod:`.omega_boundary` takes the
    boundary on from there)."""
    import time

    from ..continuation import (FoldCurveSystem, HopfCurveSystem, continue_fold_curve, continue_hopf_curve)

    kind = str(getattr(kind, "value", kind))
    lo, hi = map(float, omega0_range or PAPER_OMEGA0_RANGE[kind])
    if not 0 < lo < hi:
        raise ValueError(f"need 0 < ω0_min < ω0_max, got [{lo}, {hi}]")
    w_start = float(np.clip(STUDY_OMEGA0[kind] if omega0_start is None else omega0_start, lo, hi))
    t0 = time.perf_counter()
    cl = ClosedLoop(params, kind, w_start)
    o = ray_oracle(cl, phi, tol=1e-12, r_max=2.0)
    if o.kind is BoundaryKind.NONE:
        raise RuntimeError(f"no loss of stability on the ray φ={math.degrees(phi):.3g}° at ω0={w_start}")
    pb = ray_problem(cl, phi, r0=o.r, x0=o.state)
    free = ("omega0", "r")
    idx = pb.free_indices(free, 2)
    if o.kind is BoundaryKind.HOPF:
        curve_kind = "hopf"
        st = _settings(lo, hi)
        br = continue_hopf_curve(pb, (o.state, pb.p0), free=free, settings=st, omega=o.omega, both_directions=True)

        def systems(z):
            p = pb.p0.copy()
            p[idx] = z[pb.n:pb.n + 2]
            return HopfCurveSystem(pb, idx, p, st, z[:pb.n], float(z[-1]))
    else:
        curve_kind = "fold" if o.kind is BoundaryKind.FOLD else "branch_point"
        st = _settings(lo, hi, None if curve_kind == "fold" else frozenset({"BT", "ZH"}))
        br = continue_fold_curve(pb, (o.state, pb.p0), free=free, settings=st, both_directions=True)
        if curve_kind == "branch_point":
            from .margin import triangle_exit_radius
            r_exit = float(triangle_exit_radius(params.winders_array, np.array([float(phi)]))[0])
            br = _resume_on_mirror_line(br, pb, phi, free, lo, hi, st, r_exit)

        def systems(z):
            p = pb.p0.copy()
            p[idx] = z[pb.n:pb.n + 2]
            return FoldCurveSystem(pb, idx, p, st, z[:pb.n])
    W, R = br.param("omega0"), br.param("r")
    order = np.argsort(W, kind="stable")
    X = br.x[order]
    ev = br.eigenvalues[order]
    sps = []
    for sp in br.special_points:
        if sp.kind.value not in CODIM2_KINDS:
            continue
        r, w = float(sp.p[0]), float(sp.p[2])
        data = {k: v for k, v in sp.data.items() if isinstance(v, (int, float, np.floating))}
        sps.append(OmegaCodim2(sp.kind.value, w, r, r * ray_direction(phi), np.asarray(sp.x, float), data))
    sps.sort(key=lambda c: c.omega0)
    start = {"omega0": w_start, "r": float(o.r), "kind": o.kind.name.lower(), "omega": float(o.omega)}
    termination = br.termination.value if br.termination else ""
    W, R = W[order], R[order]
    ends = curve_ends(params, kind, phi, W, R, X, int(np.argmin(np.abs(W - w_start))), _end_terminations(br),
                      (lo, hi), min_tension * params.radius)
    return OmegaCurve(float(phi), kind, curve_kind, start, W, R, X, ev, sps, termination, br, pb, systems,
                      time.perf_counter() - t0, ends)


def _one_direction(args) -> OmegaCurve:
    params_dict, kind, phi, rng = args
    return continue_omega_ray(CDPRParams.from_dict(params_dict), kind, phi, omega0_range=rng).detach()


def omega_study(params: CDPRParams, kind: str, phis: Sequence[float] | None = None, *,
                omega0_range: Sequence[float] | None = None, max_workers: int = 2) -> list[OmegaCurve]:
    """(ω0, r) curves for several directions (radians; default 0°, 30°, 90°), on ``max_workers`` processes.

    Curves computed in worker processes carry arrays only (``point_at`` needs an in-process curve)."""
    kind = str(getattr(kind, "value", kind))
    phis = [math.radians(d) for d in DEFAULT_PHIS_DEG] if phis is None else [float(p) for p in phis]
    rng = tuple(omega0_range or PAPER_OMEGA0_RANGE[kind])
    if max_workers <= 1 or len(phis) == 1:
        return [continue_omega_ray(params, kind, p, omega0_range=rng) for p in phis]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=max_workers) as ex:
        return list(ex.map(_one_direction, [(params.to_dict(), kind, p, rng) for p in phis]))


def paper_claim_verdict(curves: Sequence[OmegaCurve], *, tol_relative: float = 0.05) -> dict:
    """Does the computation confirm the paper's HH (PID) / CP (PD) at the centre at the lowest ω0?

    Confirmed only if a curve meets an HH (PID) or CP (PD) point located near the centre (r ≤ 0.01) at the
    low end of the range.  The evidence is the list of codim-2 points met, and at the low end the distance
    of the test quantity from zero relative to ω0 (HH: max Re of the non-critical eigenvalues / ω0;
    CP: the fold coefficient)."""
    if not curves:
        raise ValueError("no curves")
    controller = curves[0].controller
    claim = "HH" if controller == "pid" else "CP"
    met = [dict(c.to_dict(), phi_deg=math.degrees(cur.phi)) for cur in curves for c in cur.codim2
           if c.kind == claim]
    near_centre = [m for m in met if m["r"] <= 0.01]
    lows = []
    for cur in curves:
        le = cur.low_end()
        lows.append({"phi_deg": math.degrees(cur.phi), "curve_kind": cur.curve_kind, "omega0": le["omega0"],
                     "r": le["r"], "position": le["position"],
                     "noncritical_max_real_over_omega0": le["noncritical_max_real_over_omega0"],
                     "second_pair_max_real_over_omega0": le["second_pair_max_real_over_omega0"],
                     "fold_coefficient_a": le.get("fold_coefficient_a"), "power_law": le.get("power_law")})
    confirmed = bool(near_centre)
    if confirmed:
        text = (f"{claim} confirmed: met at " + "; ".join(f"φ={m['phi_deg']:.0f}° ω0={m['omega0']:.4g} r={m['r']:.3g}"
                                                          for m in near_centre))
    else:
        parts = []
        for lw in lows:
            s = (f"φ={lw['phi_deg']:.0f}° ({lw['curve_kind']}): at ω0={lw['omega0']:.3g} r={lw['r']:.4g}, "
                 f"max Re(other λ)/ω0={lw['noncritical_max_real_over_omega0']:.3f}")
            if controller == "pid" and lw.get("second_pair_max_real_over_omega0") is not None:
                s += f", Re(second pair)/ω0={lw['second_pair_max_real_over_omega0']:.3f}"
            if lw.get("fold_coefficient_a") is not None and controller == "pd":
                s += f", fold coefficient a={lw['fold_coefficient_a']:.3g}"
            if lw.get("power_law"):
                s += f", r≈{lw['power_law']['c']:.3g}·ω0^{lw['power_law']['k']:.2f}"
            parts.append(s)
        text = (f"{claim} at the centre refuted: no {claim} point on any (ω0, r) curve"
                + (f" near the centre (met elsewhere: {len(met)})" if met else "")
                + "; the curves reach r = 0 only in the limit ω0 → 0 (where all gains vanish and the centre is "
                  "a degenerate multiple-zero equilibrium, not an HH/CP). " + " | ".join(parts))
    return {"controller": controller, "claim": claim, "confirmed": confirmed, "met": met, "low_end": lows,
            "summary": text}
