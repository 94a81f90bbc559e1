"""The boundary r*(ω0) of the usable domain along a ray, over the whole requested ω0 range, through every
change of its binding kind.

On the ray q_r = r e(φ) the usable radius is

    r*(ω0) = inf{ r : the centre-connected equilibrium loses stability (fold / Hopf / branch point),
                  or min_k Γ_k = Γ_min (tension), or it reaches an edge or a winder, or r = r_exit(φ) }

and its kind is what binds (:func:`.radial.march_rays` + :func:`.radial.classify_ends`, the domain's ray
path, at each ω0).  The stability pieces are the engine's (ω0, r) curves (:func:`.omega_continuation.
continue_omega_ray`), exact to Newton's tolerance; a curve bounds only until a workspace or tension limit
(or another instability) comes first, and there the boundary goes on with the limit: r_exit(φ) (explicit,
the reference on the triangle's edge), or the r where the equilibrium reaches an edge / a winder or a
cable's floor, marched at each ω0 (bisected to 1e-9 relative).

Algorithm: the march on :data:`LEVELS` geometric ω0 levels gives the kind sequence; each run of a
stability kind is continued by the engine from its middle level; each change of kind between two
levels is a :class:`KindSwitch`, located on the stability curve where one crosses the switch (a workspace
or tension margin changing sign, bisected on the curve's own points with ω0 fixed: exact), else by
bisection of the march in ω0 (:data:`SWITCH_ROUNDS` rounds).  Every piece carries why it ends at each
side (:class:`.omega_continuation.CurveEnd`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..model import CDPRParams, ClosedLoop
from .kinds import KIND_NAMES, BoundaryKind, ray_direction
from .omega_continuation import (CURVE_END_WORDS, PAPER_OMEGA0_RANGE, WORKSPACE_LIMITS, CurveEnd, CurveEndPoint,
                                 OmegaCurve, constraint_margins, continue_omega_ray)

#: ω0 levels (geometric over the range) where the march gives r* and its kind
LEVELS = 13
#: bisection rounds in ω0 of a switch no stability curve locates (bracket = level spacing / 2^rounds)
SWITCH_ROUNDS = 10
#: samples of a limit piece whose r* varies with ω0 (PD: the equilibrium's static error moves with ω0)
LIMIT_SAMPLES = 7
#: bisection steps on a curve (ω0 fixed per point, :meth:`OmegaCurve.point_at`) for a margin's zero
CURVE_BISECTIONS = 48
#: ray-oracle samples per unit fraction of the ω0 range where a stability piece has no engine curve
ORACLE_DENSITY = 40
STABILITY_KINDS = (BoundaryKind.FOLD, BoundaryKind.HOPF, BoundaryKind.BRANCH_POINT)
CURVE_KINDS = {"fold": BoundaryKind.FOLD, "hopf": BoundaryKind.HOPF, "branch_point": BoundaryKind.BRANCH_POINT}


@dataclass
class RayEnd:
    """r*(ω0) on the ray and what binds there (``limit``: the workspace limit, ``tension`` or '')."""

    omega0: float
    r: float
    kind: BoundaryKind
    limit: str
    state: np.ndarray


def ray_end(params: CDPRParams, controller: str, phi: float, omega0: float, gamma_min: float = 0.0,
            dr: float = 0.004) -> RayEnd:
    """The domain's ray path on one ray at one ω0: r* = the last verified good radius (capped at the
    triangle's exit r_exit(φ)), the kind classified 1e-6 r beyond it (:func:`.radial.classify_ends`)."""
    from .margin import triangle_exit_radius
    from .radial import classify_ends, march_rays, workspace_contact

    cl = ClosedLoop(params, controller, float(omega0))
    th = np.array([float(phi)])
    r_lo, r_hi, X = march_rays(cl, th, gamma_min, dr=dr)
    kinds, _lost = classify_ends(cl, th, r_lo, r_hi, X, gamma_min)
    exit_r = float(triangle_exit_radius(cl.winders, th)[0])
    x = X[0].copy()
    if not np.isfinite(r_hi[0]) or r_lo[0] >= exit_r:
        return RayEnd(float(omega0), exit_r, BoundaryKind.WORKSPACE, "reference_edge", x)
    kind = BoundaryKind(int(kinds[0]))
    limit = ""
    if kind is BoundaryKind.WORKSPACE:
        on_edge, at_winder = workspace_contact(cl, x[None])
        # off an edge the branch is lost short of it: at a winder by classify_ends' band
        limit = "edge" if on_edge[0] and not at_winder[0] else "winder"
    elif kind is BoundaryKind.TENSION:
        limit = "tension"
    return RayEnd(float(omega0), float(r_lo[0]), kind, limit, x)


@dataclass
class KindSwitch:
    """A change of the binding kind of r*(ω0) at ω0 [rad/s], r* [m]: ``before`` below, ``after`` above;
    ``reason`` why the piece below stops bounding; ``located``: 'curve' (a margin's zero on the stability
    curve, exact), 'curve_end' (where the engine's curve ends at a winder / an edge), 'bisection' (the
    march bisected in ω0: ``bracket``)."""

    omega0: float
    r: float
    before: BoundaryKind
    after: BoundaryKind
    reason: CurveEnd
    detail: str
    located: str
    bracket: tuple[float, float]

    def text(self) -> str:
        what = WORKSPACE_LIMITS.get(self.detail, self.detail) if self.detail != self.reason.value else ""
        return (f"{KIND_NAMES[self.before]} → {KIND_NAMES[self.after]} at ω0 = {self.omega0:.4f} rad/s, "
                f"r* = {self.r:.5f} m ({CURVE_END_WORDS[self.reason]}" + (f": {what}" if what else "") + ")")

    def to_dict(self) -> dict:
        return {"omega0": self.omega0, "r": self.r, "from": self.before.name.lower(),
                "to": self.after.name.lower(), "reason": self.reason.value, "detail": self.detail,
                "located": self.located, "bracket": list(self.bracket), "text": self.text()}


@dataclass
class OmegaPiece:
    """One piece of r*(ω0) with a single binding kind: samples (ω0, r*) increasing in ω0, ``source``
    'continuation' (the engine's curve; the ray oracle at each ω0 where it stopped short: 'continuation,
    oracle where the curve stopped', or 'oracle' where none was traced) or 'rays' (the march at each ω0: a
    limit), ``limits`` the workspace / tension limits met, ``ends`` why it stops
    at its low and high ω0."""

    kind: BoundaryKind
    omega0: np.ndarray
    r: np.ndarray
    source: str
    limits: list[str]
    ends: tuple[CurveEndPoint, CurveEndPoint]
    curve: OmegaCurve | None = None
    engine_termination: str = ""

    def to_dict(self, *, points: bool = True) -> dict:
        d = {"kind": self.kind.name.lower(), "omega0_range": [float(self.omega0[0]), float(self.omega0[-1])],
             "r_range": [float(np.min(self.r)), float(np.max(self.r))], "source": self.source,
             "limits": list(self.limits), "ends": {"low": self.ends[0].to_dict(), "high": self.ends[1].to_dict()},
             "engine_termination": self.engine_termination, "n_points": int(len(self.r))}
        if points:
            d["omega0"] = self.omega0.tolist()
            d["r"] = self.r.tolist()
        return d


@dataclass
class OmegaBoundary:
    """r*(ω0) on the ray φ over ``omega0_range``: pieces in ω0 order, the switches between them."""

    phi: float
    controller: str
    omega0_range: tuple[float, float]
    min_tension: float
    pieces: list[OmegaPiece]
    switches: list[KindSwitch]
    levels: list[RayEnd]
    elapsed_s: float = 0.0
    curves: list[OmegaCurve] = field(default_factory=list)
    params: CDPRParams | None = None
    dr: float = 0.004

    def piece_at(self, omega0: float) -> OmegaPiece:
        for p in self.pieces:
            if omega0 <= p.omega0[-1] + 1e-12:
                return p
        return self.pieces[-1]

    def r_at(self, omega0: float) -> float:
        """r*(ω0): on a traced stability piece the curve's point at ω0 (Newton with ω0 fixed, in the process
        that computed it); on a limit piece the march at ω0 (:func:`ray_end`); else linear between the
        piece's samples."""
        p = self.piece_at(omega0)
        if p.curve is not None and p.curve.systems is not None and p.curve.omega0[0] <= omega0 <= p.curve.omega0[-1]:
            return p.curve.r_at(omega0)
        if self.params is not None:
            return ray_end(self.params, self.controller, self.phi, omega0, self.min_tension * self.params.radius,
                           self.dr).r
        return float(np.interp(omega0, p.omega0, p.r))

    def text_lines(self) -> list[str]:
        out = [f"φ={math.degrees(self.phi):g}°: " + " → ".join(
            f"{KIND_NAMES[p.kind]} [{p.omega0[0]:.4g}, {p.omega0[-1]:.4g}]" for p in self.pieces)]
        for p in self.pieces:
            lim = f", {', '.join(p.limits)}" if p.limits else ""
            eng = f"; engine: {p.engine_termination}" if p.engine_termination else ""
            out.append(f"     {KIND_NAMES[p.kind]} ({p.source}{lim}): ω0 {p.omega0[0]:.4f}→{p.omega0[-1]:.4f}, "
                       f"r* {p.r[0]:.5f}→{p.r[-1]:.5f} m; ends: low {p.ends[0].text()}, high {p.ends[1].text()}{eng}")
        for s in self.switches:
            out.append(f"     switch: {s.text()} [{s.located}]")
        return out

    def to_dict(self, *, points: bool = True) -> dict:
        return {"phi_deg": math.degrees(self.phi), "controller": self.controller,
                "omega0_range": list(self.omega0_range), "min_tension": self.min_tension,
                "kinds": [p.kind.name.lower() for p in self.pieces],
                "pieces": [p.to_dict(points=points) for p in self.pieces],
                "switches": [s.to_dict() for s in self.switches],
                "levels": [{"omega0": lv.omega0, "r": lv.r, "kind": lv.kind.name.lower(), "limit": lv.limit}
                           for lv in self.levels],
                "elapsed_s": self.elapsed_s}


def _runs(kinds: list[BoundaryKind]) -> list[tuple[int, int]]:
    out, i0 = [], 0
    for i in range(1, len(kinds) + 1):
        if i == len(kinds) or kinds[i] != kinds[i0]:
            out.append((i0, i - 1))
            i0 = i
    return out


def _curve_crossing(cur: OmegaCurve, params, phi, gamma_min, a: float, b: float, upward: bool
                    ) -> tuple[float, float, str] | None:
    """(ω0, r, margin name) of the first zero of a workspace / tension margin on the curve met going from
    ``a`` toward ``b`` (upward: increasing ω0): the sign change among the curve's computed points, then
    bisected with :meth:`OmegaCurve.point_at` (ω0 fixed, Newton on the curve system); None if the curve
    does not cross one within its computed part of [a, b]."""
    lo, hi = max(min(a, b), float(cur.omega0[0])), min(max(a, b), float(cur.omega0[-1]))
    if hi <= lo:
        return None
    idx = np.flatnonzero((cur.omega0 >= lo) & (cur.omega0 <= hi))
    if idx.size < 1:
        return None
    if not upward:
        idx = idx[::-1]
    names = ("reference_edge", "edge", "tension")
    M = constraint_margins(params, cur.controller, phi, cur.omega0[idx], cur.r[idx], cur.states[idx], gamma_min)
    bad = np.stack([M[k] <= 0 for k in names], axis=1)
    first = np.flatnonzero(bad.any(axis=1))
    if not first.size or first[0] == 0:
        return None                      # none, or violated from the start: not a crossing on this side
    j = int(first[0])
    # at a tie the workspace (PID: a cable goes slack where the reference meets an edge)
    k = next(name for name, hit in zip(names, bad[j]) if hit)

    def margin(w):
        r, x = cur.point_at(float(w))
        return r, float(constraint_margins(params, cur.controller, phi, np.array([w]), np.array([r]), x[None],
                                           gamma_min)[k][0])

    g, h = float(cur.omega0[idx[j - 1]]), float(cur.omega0[idx[j]])
    for _ in range(CURVE_BISECTIONS):
        c = 0.5 * (g + h)
        if margin(c)[1] > 0:
            g = c
        else:
            h = c
        if abs(h - g) <= 1e-12 * max(abs(g), 1.0):
            break
    return g, margin(g)[0], k


def _oracle_samples(params: CDPRParams, controller: str, phi: float, a: float, b: float, n: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(ω0, r) of the first loss of stability on the ray at ``n`` ω0 in [a, b] (:func:`.rays.ray_oracle`;
    the ends excluded where they are switches: their r comes from the switch)."""
    from .rays import ray_oracle

    out = []
    for w in np.linspace(a, b, n + 2)[1:-1]:
        o = ray_oracle(ClosedLoop(params, controller, float(w)), phi, tol=1e-12, r_max=2.0)
        if o.kind in STABILITY_KINDS:
            out.append((float(w), float(o.r)))
    arr = np.array(out, dtype=float).reshape(-1, 2)
    return arr[:, 0], arr[:, 1]


def _reason(after: BoundaryKind, limit: str, codim2: str) -> tuple[CurveEnd, str]:
    """Why the piece before a switch stops bounding, from what binds after it."""
    if after is BoundaryKind.WORKSPACE:
        return CurveEnd.WORKSPACE, limit
    if after is BoundaryKind.TENSION:
        return CurveEnd.TENSION, "tension"
    return (CurveEnd.CODIM2, codim2) if codim2 else (CurveEnd.OTHER_INSTABILITY, "")


def omega_boundary(params: CDPRParams, controller: str, phi: float, *, omega0_range: Sequence[float] | None = None,
                   min_tension: float = 0.0, levels: int = LEVELS, dr: float = 0.004) -> OmegaBoundary:
    """r*(ω0) on the ray φ over ``omega0_range`` (default: the paper's), every piece labelled by its kind
    (module docstring); ``min_tension`` [N] is the cable floor (Γ_min = min_tension · R)."""
    from ..continuation import ContinuationError

    t0 = time.perf_counter()
    controller = str(getattr(controller, "value", controller))
    lo, hi = map(float, omega0_range or PAPER_OMEGA0_RANGE[controller])
    if not 0 < lo < hi:
        raise ValueError(f"need 0 < ω0_min < ω0_max, got [{lo}, {hi}]")
    gamma_min = float(min_tension) * params.radius
    phi = float(phi)

    def end_at(w):
        return ray_end(params, controller, phi, w, gamma_min, dr)

    grid = [end_at(w) for w in np.geomspace(lo, hi, max(int(levels), 2))]
    # fold / Hopf / branch point grouped: the march's label of a lost branch near a tiny domain's fold
    # flickers (PD 0° at ω0 ≈ 0.17: 'branch point' between folds); the engine's curve kind labels the piece
    classes = [BoundaryKind.FOLD if lv.kind in STABILITY_KINDS else lv.kind for lv in grid]
    runs = _runs(classes)
    kinds = list(classes)
    # the engine's curve of each stability run, from its middle level over the levels around it
    curves: dict[int, OmegaCurve | None] = {}
    for n, (i0, i1) in enumerate(runs):
        if kinds[i0] not in STABILITY_KINDS:
            continue
        a = grid[i0 - 1].omega0 if i0 > 0 else lo
        b = grid[i1 + 1].omega0 if i1 < len(grid) - 1 else hi
        try:
            curves[n] = continue_omega_ray(params, controller, phi, omega0_range=(a, b),
                                           omega0_start=grid[(i0 + i1) // 2].omega0, min_tension=min_tension)
            label = CURVE_KINDS[curves[n].curve_kind]
        except (ContinuationError, RuntimeError, ValueError):
            curves[n] = None             # this piece from the march (source 'rays'), labelled by it
            label = grid[(i0 + i1) // 2].kind
        for i in range(i0, i1 + 1):
            kinds[i] = label
    # the switches, in ω0 order
    switches: list[KindSwitch] = []
    for n in range(len(runs) - 1):
        A, B = grid[runs[n][1]], grid[runs[n + 1][0]]
        kind_a, kind_b = kinds[runs[n][1]], kinds[runs[n + 1][0]]
        sw = None
        for side, upward in ((n, True), (n + 1, False)):
            cur = curves.get(side)
            near = A if upward else B
            if near.kind in STABILITY_KINDS and (cur is None or not cur.omega0[0] <= near.omega0 <= cur.omega0[-1]
                                                 or not cur.omega0[0] <= (B if upward else A).omega0
                                                 <= cur.omega0[-1]):
                # the run's curve stopped short of this switch (a line of pitchforks drifting off its
                # mirror line): a short curve from the level next to it, over the bracket only
                try:
                    cur = continue_omega_ray(params, controller, phi, omega0_range=(A.omega0, B.omega0),
                                             omega0_start=near.omega0, min_tension=min_tension)
                except (ContinuationError, RuntimeError, ValueError):
                    pass
            if cur is None:
                continue
            hit = _curve_crossing(cur, params, phi, gamma_min, A.omega0 if upward else B.omega0,
                                  B.omega0 if upward else A.omega0, upward)
            if hit is not None:
                w, r, k = hit
                other = B if upward else A
                reason_kind = other.kind if other.kind not in STABILITY_KINDS else (
                    BoundaryKind.TENSION if k == "tension" else BoundaryKind.WORKSPACE)
                reason, detail = _reason(reason_kind, k, "")
                sw = KindSwitch(w, r, kind_a, kind_b, reason, detail, "curve", (w, w))
                break
            end = cur.ends[1] if upward else cur.ends[0]
            if end.reason in (CurveEnd.WORKSPACE, CurveEnd.TENSION) and A.omega0 <= end.omega0 <= B.omega0:
                sw = KindSwitch(end.omega0, end.r, kind_a, kind_b, end.reason, end.detail, "curve_end",
                                (end.omega0, end.omega0))
                break
        if sw is None:
            a, b = A, B
            for _ in range(SWITCH_ROUNDS):
                m = end_at(math.sqrt(a.omega0 * b.omega0))
                if (m.kind in STABILITY_KINDS) == (A.kind in STABILITY_KINDS) and (
                        m.kind in STABILITY_KINDS or m.kind == A.kind):
                    a = m
                else:
                    b = m
            cps = [c for s in (n, n + 1) if curves.get(s) is not None for c in curves[s].codim2
                   if a.omega0 - 1e-3 <= c.omega0 <= b.omega0 + 1e-3]
            reason, detail = _reason(B.kind, B.limit if B.kind is BoundaryKind.WORKSPACE else b.limit,
                                     cps[0].kind if cps else "")
            sw = KindSwitch(0.5 * (a.omega0 + b.omega0), 0.5 * (a.r + b.r), kind_a, kind_b, reason, detail,
                            "bisection", (a.omega0, b.omega0))
        switches.append(sw)
    # the pieces between the switches
    pieces: list[OmegaPiece] = []
    for n, (i0, i1) in enumerate(runs):
        w_lo = switches[n - 1].omega0 if n > 0 else lo
        w_hi = switches[n].omega0 if n < len(switches) else hi
        kind = kinds[i0]
        inner = [lv for lv in grid[i0:i1 + 1] if w_lo < lv.omega0 < w_hi]
        cur = curves.get(n)
        source, limits, termination = "rays", [], ""
        covers = cur is not None and max(w_lo, float(cur.omega0[0])) < min(w_hi, float(cur.omega0[-1]))
        if kind in STABILITY_KINDS:
            if covers:
                a, b = max(w_lo, float(cur.omega0[0])), min(w_hi, float(cur.omega0[-1]))
                keep = (cur.omega0 > a) & (cur.omega0 < b)
                W = np.concatenate([[a], cur.omega0[keep], [b]])
                R = np.concatenate([[cur.r_at(a)], cur.r[keep], [cur.r_at(b)]])
                gaps = [g for g in ((w_lo, a), (b, w_hi)) if g[1] - g[0] > 1e-9 * hi]
                termination = cur.termination
            else:
                W, R, gaps = np.zeros(0), np.zeros(0), [(w_lo, w_hi)]
            # where the engine's curve stopped short of the piece (or none was traced), the first
            # instability at each ω0 from the ray oracle (eigenvalue crossing bisected to 1e-12)
            for g0, g1 in gaps:
                Wg, Rg = _oracle_samples(params, controller, phi, g0, g1,
                                         max(3, math.ceil(ORACLE_DENSITY * (g1 - g0) / (hi - lo))))
                W, R = np.concatenate([W, Wg]), np.concatenate([R, Rg])
            source = ("continuation" if covers and not gaps else
                      "continuation, oracle where the curve stopped" if covers else "oracle")
            # the piece runs to its switches (r* is continuous there)
            if not W.size or W.min() > w_lo + 1e-12:
                W, R = np.concatenate([[w_lo], W]), np.concatenate([[switches[n - 1].r if n else grid[0].r], R])
            if W.max() < w_hi - 1e-12:
                W = np.concatenate([W, [w_hi]])
                R = np.concatenate([R, [switches[n].r if n < len(switches) else grid[-1].r]])
        else:
            samples = list(inner)
            vals = [lv.r for lv in samples]
            varies = len(vals) < 2 or (max(vals) - min(vals)) > 1e-6 * max(vals)
            if varies and w_hi > w_lo:
                # r* moves with ω0 (PD: the static error): more levels of the march inside the piece
                have = {lv.omega0 for lv in samples}
                for w in np.geomspace(w_lo, w_hi, LIMIT_SAMPLES)[1:-1]:
                    if all(abs(w - h) > 1e-3 * w for h in have):
                        samples.append(end_at(float(w)))
            samples.sort(key=lambda lv: lv.omega0)
            samples = [lv for lv in samples if lv.kind == grid[i0].kind] or samples
            W = np.array([lv.omega0 for lv in samples])
            R = np.array([lv.r for lv in samples])
            limits = list(dict.fromkeys(lv.limit for lv in samples if lv.limit))
            # the switch points close the piece (r* is continuous there)
            if n > 0:
                W, R = np.concatenate([[w_lo], W]), np.concatenate([[switches[n - 1].r], R])
            if n < len(switches):
                W, R = np.concatenate([W, [w_hi]]), np.concatenate([R, [switches[n].r]])
            if n == 0 and W[0] > lo:
                W, R = np.concatenate([[lo], W]), np.concatenate([[grid[0].r], R])
            if n == len(runs) - 1 and W[-1] < hi:
                W, R = np.concatenate([W, [hi]]), np.concatenate([R, [grid[-1].r]])
        o = np.argsort(W, kind="stable")
        W, R = W[o], R[o]
        if n == 0:
            low = CurveEndPoint(CurveEnd.OMEGA0_BOUND, lo, float(R[0]))
        else:        # going down in ω0 the piece stops where the one below binds
            s = switches[n - 1]
            reason, detail = _reason(s.before, grid[runs[n - 1][1]].limit, "")
            low = CurveEndPoint(reason, s.omega0, s.r, detail)
        high = (CurveEndPoint(CurveEnd.OMEGA0_BOUND, hi, float(R[-1])) if n == len(runs) - 1 else
                CurveEndPoint(switches[n].reason, switches[n].omega0, switches[n].r, switches[n].detail))
        pieces.append(OmegaPiece(kind, W, R, source, limits, (low, high), cur, termination))
    return OmegaBoundary(phi, controller, (lo, hi), float(min_tension), pieces, switches, grid,
                         time.perf_counter() - t0, [c for c in curves.values() if c is not None], params, dr)


def _one_direction(args) -> OmegaBoundary:
    """A worker's boundary: arrays only (the curves' engine objects are closures, not picklable)."""
    params_dict, controller, phi, rng, min_tension = args
    ob = omega_boundary(CDPRParams.from_dict(params_dict), controller, phi, omega0_range=rng,
                        min_tension=min_tension)
    for cur in ob.curves:
        cur.detach()
    return ob
