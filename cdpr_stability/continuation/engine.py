"""Generic pseudo-arclength driver for an implicit curve ``G(z) = 0`` (``G: R^N -> R^(N-1)``).

Knows nothing of equilibria, folds or Hopf points: a :class:`CurveSystem` supplies the residual,
its Jacobian, the per-point analysis (eigenvalues, test-function values) and the confirmation /
normal-form computation of located special points.  The driver does

* tangent predictor + Moore-Penrose corrector (:mod:`.corrector`), which also returns the exact
  tangent at the corrected point and ``det([G_z; t^T])`` (handed to :meth:`CurveSystem.analyse_step`);
  a system with ``predictor_order = q > 1`` switches to the degree-``q`` extrapolation through the
  last accepted points (:class:`~.predictor.Extrapolator`) once a tangent-predicted step needed more
  than one corrector iteration, and back to the tangent when an extrapolated step failed (then
  retried with the tangent at the same step) or needed more than two; a system with
  ``chord_start = True`` starts the corrector with the previous point's Jacobian (one Jacobian
  evaluation saved per step; a failed chord-started correction is retried with fresh Newton at the
  same step); a system with ``posterior_convergence = True`` lets the corrector stop at an iterate
  whose own Newton correction (fresh Jacobian there) is below ``var_tol``
  (:func:`~.corrector.moore_penrose`, ``posterior``), which saves the evaluation at the corrected
  point, and skips the chord start after a prediction that was already within ``var_tol / 4`` of
  the curve (the next one is then usually accepted as it is: one evaluation per point).  The point
  stored and extrapolated from is the accepted iterate's Newton-corrected successor (from the solve
  that tested convergence), while the analysis (:meth:`CurveSystem.analyse_step`,
  :meth:`CurveSystem.accept`) runs at the iterate itself (``Correction.z_eval``, less than
  ``var_tol`` away), where its Jacobian was evaluated -- a system may difference against it.  Every
  accepted point meets ``|dz| < var_tol``, ``|G| < fun_tol``.  Step control: grow by
  ``step_increase`` when the corrector needed ``<= easy_iters`` iterations, multiply by
  ``step_decrease`` on failure or when the tangent turned by more than ``arccos(min_tangent_cos)``;
* **termination** (``Branch.termination``): ``max_points``; ``parameter_bound`` (EP located exactly
  on the bound); ``special_point`` (the first located point of a kind in ``settings.stop_at``, the
  branch's last point); ``closed_curve`` (the chord of a step passes within ``closed_tol`` of the start point
  with the start tangent's orientation after having left its neighbourhood; the start point is
  appended again so the loop is closed); ``step_too_small``.  **Failure policy**: if the step falls
  below ``min_step`` (or ``max_retries`` corrections failed) before the first step was accepted, a
  :class:`~.errors.StepSizeTooSmallError` is raised (no usable branch); later, the branch ends with
  ``TerminationReason.STEP_TOO_SMALL`` and the error text (where and why) in ``Branch.message`` and
  on the last point (label EP) -- unless ``settings.raise_on_failure`` asks for the exception;
* **re-discretisation**: a system with ``remaps = True`` may switch to a new discretisation of the
  curve after a point is accepted (:meth:`CurveSystem.remap`, e.g. an adapted collocation mesh); the
  driver maps the point, the start point, the extrapolation history and the tangent onto it;
* **user functions** (``settings.user_functions``, MatCont's Userfunctions / AUTO's UZR): every
  ``g(x, p)`` is evaluated at each accepted point; a sign change is located like a test function's
  and reported as a ``UZ`` point with ``data['function']`` (``'UZ'`` in ``stop_at`` ends the run there);
* **special points**: a sign change of test function ``psi_k`` between two accepted points is
  located by Brent's method on ``s -> psi_k(z(s))``, where ``z(s)`` is the curve point on the
  hyperplane ``d.(z - z_A - s d) = 0`` (``d`` the unit chord), corrected by Newton to ~1e-12, with
  its tangent oriented along ``d``.  The system then confirms the point (e.g. rejects neutral
  saddles for H) and computes its data.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Callable, Iterator

import numpy as np
from scipy.optimize import brentq

from .corrector import hyperplane_newton, moore_penrose
from .errors import LocationError, ProblemDefinitionError, StepSizeTooSmallError, TimeLimitError
from .linalg import norm
from .predictor import Extrapolator, tangent, tangent_det
from .results import Branch, BranchPoint, PointKind, SpecialPoint, TerminationReason
from .settings import ContinuationSettings


class _NoiseFloor(Exception):
    """Ends a root search whose test function is resolved to its noise floor at ``s``."""

    def __init__(self, s: float) -> None:
        super().__init__(s)
        self.s = s


@dataclass(slots=True)
class Analysis:
    """Per-point quantities computed by a :class:`CurveSystem` (its arrays are handed over: the
    system does not modify them afterwards)."""

    eigenvalues: np.ndarray
    n_unstable: int
    tests: dict[str, float] = field(default_factory=dict)
    data: dict[str, float] = field(default_factory=dict)


class CurveSystem(ABC):
    """Interface of a curve to be traced by :class:`CurveTracer`."""

    kind: str = "?"
    N: int
    free: tuple[str, ...]
    param_names: tuple[str, ...]
    test_kinds: tuple[str, ...] = ()
    predictor_order: int = 1        # > 1: polynomial extrapolation predictor of this degree (see module doc)
    chord_start: bool = False       # first corrector iteration with the last point's Jacobian (module doc)
    posterior_convergence: bool = False   # corrector converged on the correction at the iterate (module doc)
    remaps: bool = False            # the system may change its discretisation between steps (:meth:`remap`)

    @abstractmethod
    def residual(self, z: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def residual_jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    @abstractmethod
    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(x, full parameter vector)`` of a curve point; ``x`` may be a view of ``z``, the
        parameter vector is a new array."""

    @abstractmethod
    def free_values(self, z: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def analyse(self, z: np.ndarray, J: np.ndarray, t: np.ndarray) -> Analysis: ...

    def analyse_step(self, z: np.ndarray, J: np.ndarray, t: np.ndarray, det_Jt: float) -> Analysis:
        """Per-point analysis of a computed curve point, where the driver already knows the bordered
        determinant ``det_Jt = det([J; t^T])`` (from the corrector's or the tangent's LU factors; a
        system whose test function is that determinant saves its own factorisation).  Default:
        :meth:`analyse`."""
        return self.analyse(z, J, t)

    def analyse_special(self, z: np.ndarray, J: np.ndarray, t: np.ndarray) -> Analysis:
        """Analysis of a located special point (default :meth:`analyse`); a system whose per-point
        analysis uses cheaper, sign-reliable approximations of some test functions computes them
        accurately here."""
        return self.analyse(z, J, t)

    def test_value(self, kind: str, z: np.ndarray, J: np.ndarray, t: np.ndarray) -> float:
        """Accurate value of test function ``kind`` at a curve point (used while locating its zero;
        default: from :meth:`analyse_special`).  Override to compute only what ``kind`` needs."""
        return self.analyse_special(z, J, t).tests[kind]

    def partial_jacobian(self, z: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(F(z), J')``: the residual and a Jacobian whose *cheap* rows are exact at ``z`` while the
        expensive ones (e.g. the second-derivative rows of an augmented system) are copied from the
        nearby Jacobian ``J`` -- for Newton-chord iterations.  Default: the full
        :meth:`residual_jacobian` (every row exact)."""
        return self.residual_jacobian(z)

    def test_needs_full_jacobian(self, kind: str) -> bool:
        """Whether :meth:`test_value` of ``kind`` needs every row of ``J`` (and the tangent) exact at
        ``z``; ``False`` lets the locator evaluate it with a :meth:`partial_jacobian`.  Default True."""
        return True

    def accept(self, z: np.ndarray, J: np.ndarray, t: np.ndarray, an: Analysis) -> None:
        """Hook after a point is accepted (update borders / orientation references)."""

    def confirm(self, kind: str, z: np.ndarray, J: np.ndarray, t: np.ndarray, an: Analysis
                ) -> tuple[bool, dict, np.ndarray | None]:
        """Is the located zero of ``psi_kind`` a genuine special point?  Returns ``(ok, data, z_refined)``."""
        return True, {}, None

    def remap(self, z: np.ndarray) -> Callable[[np.ndarray], np.ndarray] | None:
        """Called after :meth:`accept` when ``remaps`` is set: ``None``, or the linear map onto a new
        discretisation of the curve (the system has switched to it; e.g. an adapted collocation mesh),
        which the driver applies to the accepted point, the start point, its extrapolation history
        and the tangent."""
        return None


class CurveTracer:
    """Iterable continuation run; ``for pt in tracer`` yields :class:`BranchPoint` as they are computed
    (located special points included, with ``pt.label`` set); ``tracer.branch`` collects them."""

    def __init__(self, system: CurveSystem, z0: np.ndarray, t0: np.ndarray, settings: ContinuationSettings,
                 branch_kind: str = "EQ") -> None:
        self.system = system
        self.z0 = np.asarray(z0, dtype=float).copy()
        self.t0 = np.asarray(t0, dtype=float) / np.linalg.norm(t0)
        self.settings = settings
        self.branch = Branch(kind=branch_kind, free=tuple(system.free), param_names=tuple(system.param_names))
        self._done = False
        for name, g in settings.user_functions.items():
            if not isinstance(name, str) or not callable(g):
                raise ProblemDefinitionError(f"settings.user_functions maps names to callables g(x, p) -> float; "
                                             f"got {name!r}: {g!r}")

    def __iter__(self) -> Iterator[BranchPoint]:
        if self._done:
            return iter(self.branch.points)
        return self._run()

    def run(self) -> Branch:
        """Consume the iterator and return the branch."""
        for _ in self:
            pass
        return self.branch

    # ---------------------------------------------------------------- helpers
    def _point(self, z, an: Analysis, s: float, label: str | None = None, extra: dict | None = None) -> BranchPoint:
        x, p = self.system.split(z)
        data = dict(an.data)
        if extra:
            data.update(extra)
        # x is a view of z (which the system may keep); p and the eigenvalues are the point's own
        return BranchPoint(x.copy(), p, an.eigenvalues, an.n_unstable, float(s), label, data)

    def _add(self, pt: BranchPoint, kind: str | None = None, data: dict | None = None, message: str = "") -> BranchPoint:
        self.branch.points.append(pt)
        if kind is not None:
            self.branch.special_points.append(SpecialPoint(kind=PointKind(kind), index=len(self.branch.points) - 1,
                                                           x=pt.x, p=pt.p, eigenvalues=pt.eigenvalues,
                                                           data=dict(data or {}), message=message))
        return pt

    def _user_value(self, name: str, z: np.ndarray) -> float:
        """``g(x, p)`` of user function ``name`` at the curve point ``z`` (NaN: undefined there, no
        detection); a function that raises or returns no number is a :class:`ProblemDefinitionError`."""
        x, p = self.system.split(z)
        try:
            return float(self.settings.user_functions[name](x.copy(), p))
        except Exception as exc:
            raise ProblemDefinitionError(f"user function {name!r} failed at x = {np.array2string(x, precision=8)}, "
                                         f"p = {np.array2string(p, precision=8)}: {exc!r}") from exc

    def _chord_point(self, zA, d, s, near=None, full=True):
        """Curve point on the hyperplane ``d.(z - zA) = s``.  ``near = (s_n, z_n, J_n, t_n)``: a corrected
        point nearby, used as warm start (``z_n + (s - s_n)/(d.t_n) t_n``) and chord Jacobian; with
        ``full=False`` only the cheap rows of the returned Jacobian are exact (see
        :meth:`CurveSystem.partial_jacobian`)."""
        sys = self.system
        st = self.settings
        kw = {}
        if near is not None:
            s_n, z_n, J_n, t_n = near
            dt = float(d @ t_n)
            if abs(dt) > 0.1:
                kw = dict(z_start=z_n + ((s - s_n) / dt) * t_n, J0=J_n, partial=sys.partial_jacobian,
                          final_full=full)
        corr = hyperplane_newton(sys.residual_jacobian, zA + s * d, d, tol=1e-13, max_iters=12,
                                 accept_tol=max(1e-9, 1e-3 * st.fun_tol), **kw)
        if not corr.ok:
            raise LocationError(f"cannot correct the curve point at chord parameter {s:.3e}: {corr.reason}")
        t = tangent(corr.J, d if near is None else near[3])
        if t @ d < 0.0:
            # between two nearby curve points the tangent runs along the chord; the neighbour's
            # tangent is no reliable reference next to a branch point, where it is an arbitrary vector
            # of the 2-d null space (and would flip the sign of the orientation-dependent tests)
            t = -t
        return corr.z, corr.J, t, corr.reason != "partial"

    def _locate(self, g: Callable, zA, zB, gA: float, gB: float, ends=None, full: bool = True):
        """Zero of ``g(z, J, t)`` between the accepted points ``zA`` and ``zB``; returns (s, z, J, t).

        ``ends = ((JA, tA), (JB, tB))``: Jacobians and tangents at the two points, so that each Newton
        solve starts from the nearest point already on the curve (tangent predictor, Newton-chord with
        its Jacobian); ``full=False``: ``g`` only needs the cheap rows of ``J``
        (:meth:`CurveSystem.test_needs_full_jacobian`), the returned point's Jacobian is still full.

        Brent's method to ``locate_tol``, or until ``g`` is resolved to its noise floor: an iterate
        within ``1e-6 |zB - zA|`` of the best one so far (smallest ``|g|``) that does not improve on it
        ends the search at the best one -- a test function computed by finite differences (``l1`` of
        a GH point, ~1e-10 absolute) cannot locate its zero more finely, and further iterations only
        sample the noise."""
        L = float(np.linalg.norm(zB - zA))
        d = (zB - zA) / L
        cache: dict[float, tuple] = {}
        known = []           # (s, z, J, t) of corrected points, for warm starts
        if ends is not None:
            (JA, tA), (JB, tB) = ends
            known = [(0.0, zA, JA, tA), (L, zB, JB, tB)]

        best = [math.inf, 0.0]     # smallest |g| so far and its s
        floor_ds = 1e-6 * L

        def fun(s):
            if s <= 0.0:
                return gA
            if s >= L:
                return gB
            near = min(known, key=lambda k: abs(k[0] - s)) if known else None
            z, J, t, isfull = self._chord_point(zA, d, s, near, full)
            cache[s] = (z, J, t, isfull)
            if known:
                known.append((s, z, J, t))
            val = g(z, J, t)
            if abs(val) < best[0]:
                best[0], best[1] = abs(val), s
            elif abs(s - best[1]) <= floor_ds:
                raise _NoiseFloor(best[1])
            return val

        try:
            s_star = brentq(fun, 0.0, L, xtol=self.settings.locate_tol * max(1.0, L), rtol=4 * np.finfo(float).eps,
                            maxiter=100)
        except _NoiseFloor as stop:
            s_star = stop.s
        s_star = min(max(s_star, 1e-15 * L), L * (1 - 1e-15))
        hit = cache.get(s_star)
        if hit is None:
            near = min(known, key=lambda k: abs(k[0] - s_star)) if known else None
            hit = self._chord_point(zA, d, s_star, near, True)
        z, J, t, isfull = hit
        if not isfull:
            _, J = self.system.residual_jacobian(z)
            t = tangent(J, t)
        return s_star, z, J, t

    # -------------------------------------------------------------------- run
    def _end_early(self, err: Exception, reason: TerminationReason, n_regular: int) -> None:
        """Raise ``err`` when the run has no step yet or ``raise_on_failure`` asks for it; otherwise end
        the branch at its last point with ``reason`` and the error's message."""
        if n_regular <= 1 or self.settings.raise_on_failure:
            raise err
        self.branch.termination = reason
        self.branch.message = str(err)
        self.branch.points[-1].label = "EP"

    def _run(self) -> Iterator[BranchPoint]:
        sys, st = self.system, self.settings
        br = self.branch
        z = self.z0
        F, J = sys.residual_jacobian(z)
        t, det_t = tangent_det(J, self.t0)
        an = sys.analyse_step(z, J, t, det_t)
        sys.accept(z, J, t, an)
        first = self._add(self._point(z, an, 0.0, label="EP"))
        yield first
        z_start, t_start = z.copy(), t.copy()
        h = st.init_step
        arclen = 0.0
        max_chord = 0.0
        left_start = False
        n_regular = 1
        # per-run constants, hoisted out of the step loop
        bounds = [(k, bnd) for k, nm in enumerate(sys.free) for bnd in st.bounds.get(nm, (-np.inf, np.inf))
                  if np.isfinite(bnd)]
        kinds = [kind for kind in sys.test_kinds if st.detects(kind)]
        stop_kinds = frozenset(st.stop_at)
        detect_closed = st.detect_closed
        d_lb = 0.0                  # lower bound of the distance to the start point (closed-curve test)
        deadline = time.monotonic() + st.max_time_s if st.max_time_s is not None else None
        fun_tol, var_tol, max_corr, max_newton = st.fun_tol, st.var_tol, st.max_corr_iters, st.max_newton_iters
        min_cos, easy_iters, grow, max_step = st.min_tangent_cos, st.easy_iters, st.step_increase, st.max_step
        closed_tol, max_points = st.closed_tol, st.max_points
        jump_slack = 10 * var_tol
        resjac, res = sys.residual_jacobian, sys.residual
        order = int(sys.predictor_order)
        history = Extrapolator(order, z.size) if order > 1 else None
        if history is not None:
            history.push(z, 0.0)
        extrapolate = False         # switched on by the first tangent step needing > 1 iteration
        allow_chord = bool(sys.chord_start)
        chord_start = allow_chord   # off for the retry of a step whose chord-started correction failed
        posterior = bool(sys.posterior_convergence)
        remaps = bool(sys.remaps)
        user_names = list(st.user_functions)
        user_vals = [self._user_value(nm, z) for nm in user_names]
        try:
            while n_regular < max_points:
                # ------------------------------------------------ one step
                tries = 0
                reason = ""
                while True:
                    if deadline is not None and time.monotonic() > deadline:
                        x, p = sys.split(z)
                        err = TimeLimitError(st.max_time_s, x=x, p=p, free_value=sys.free_values(z), steps=n_regular)
                        self._end_early(err, TerminationReason.TIME_LIMIT, n_regular)
                        return
                    poly = extrapolate and tries == 0 and history.ready
                    zp = history(arclen + h) if poly else z + h * t
                    J0 = J if chord_start else None
                    corr = moore_penrose(resjac, res, zp, t, fun_tol, var_tol, max_corr, max_newton, J0, posterior)
                    if corr.ok:
                        tn, det_t = corr.v, corr.det        # the corrector's tangent and det([J; t^T])
                        if tn is None:
                            tn, det_t = tangent_det(corr.J, t)
                        dzc = corr.z - z
                        L = norm(dzc)
                        cos_t = tn.dot(t)
                        if cos_t < min_cos:
                            reason = f"tangent turned by {np.degrees(np.arccos(np.clip(cos_t, -1, 1))):.1f} deg"
                        elif L > 2.0 * h + jump_slack:
                            reason = f"corrected point jumped {L:.2e} for step {h:.2e}"
                        else:
                            break
                    else:
                        reason = corr.reason
                    if poly or J0 is not None:
                        # the extrapolation / chord start failed: tangent and fresh Newton at the same step
                        extrapolate = extrapolate and not poly
                        chord_start = False
                        continue
                    tries += 1
                    h *= st.step_decrease
                    if h < st.min_step or tries > st.max_retries:
                        x, p = sys.split(z)
                        err = StepSizeTooSmallError(x=x, p=p, step=h, free_value=sys.free_values(z),
                                                    reason=f"{reason} (after {tries} attempts)")
                        self._end_early(err, TerminationReason.STEP_TOO_SMALL, n_regular)
                        return
                zB, JB = corr.z, corr.J
                zE = corr.z_eval if corr.z_eval is not None else zB     # where JB was evaluated
                anB = sys.analyse_step(zE, JB, tn, det_t)
                # ------------------------------------- special points in (z, zB]
                events = []
                testsA, testsB = an.tests, anB.tests
                for kind in kinds:
                    gA, gB = testsA.get(kind, math.nan), testsB.get(kind, math.nan)
                    if not gA * gB < 0.0:       # no sign change, or an undefined value (NaN)
                        continue
                    if not (math.isfinite(gA) and math.isfinite(gB)):
                        continue
                    try:
                        s_star, zs, Js, ts = self._locate(
                            lambda zz, JJ, tt, kind=kind: sys.test_value(kind, zz, JJ, tt), z, zB, gA, gB,
                            ends=((J, t), (JB, tn)), full=sys.test_needs_full_jacobian(kind))
                    except (LocationError, ValueError, RuntimeError):
                        continue
                    ans = sys.analyse_special(zs, Js, ts)
                    ok, data, zref = sys.confirm(kind, zs, Js, ts, ans)
                    if not ok:
                        continue
                    if zref is not None:
                        _, Js = sys.residual_jacobian(zref)
                        zs, ts = zref, tangent(Js, ts)
                        ans = sys.analyse_special(zs, Js, ts)
                    events.append((s_star, kind, zs, ans, data))
                # ------------------------------- user functions (UZ) in (z, zB]
                if user_names:
                    user_valsB = [self._user_value(nm, zB) for nm in user_names]
                    for name, gA, gB in zip(user_names, user_vals, user_valsB):
                        if not (gA * gB < 0.0 and math.isfinite(gA) and math.isfinite(gB)):
                            continue
                        try:
                            s_star, zs, Js, ts = self._locate(lambda zz, JJ, tt, name=name: self._user_value(name, zz),
                                                              z, zB, gA, gB, ends=((J, t), (JB, tn)), full=False)
                        except ProblemDefinitionError:
                            raise       # the user's function failed: not a location problem
                        except (LocationError, ValueError, RuntimeError):
                            continue
                        events.append((s_star, "UZ", zs, sys.analyse_special(zs, Js, ts), {"function": name}))
                # ------------------------------------------------ bounds
                stop_bound = None
                if bounds:
                    fvA, fvB = sys.free_values(z), sys.free_values(zB)
                for k, bnd in bounds:
                    if (fvA[k] - bnd) * (fvB[k] - bnd) <= 0 and fvB[k] != fvA[k]:
                        try:
                            s_b, zb, Jb, tb = self._locate(lambda zz, JJ, tt, k=k, bnd=bnd: sys.free_values(zz)[k] - bnd,
                                                           z, zB, fvA[k] - bnd, fvB[k] - bnd,
                                                           ends=((J, t), (JB, tn)), full=False)
                        except (LocationError, ValueError, RuntimeError):
                            s_b, zb, Jb, tb = L, zB, JB, tn
                        if stop_bound is None or s_b < stop_bound[0]:
                            stop_bound = (s_b, zb, Jb, tb, sys.free[k], bnd)
                # ------------------------------------------- closed curve
                stop_closed = None
                # |zB - z_start|, or a lower bound of it by the triangle inequality (d_lb - L) while
                # that keeps the start point out of reach: an exact distance every few steps only
                d_lb -= L
                tol = closed_tol if closed_tol is not None else 0.25 * L + jump_slack
                if not left_start or d_lb <= max(L + tol, 3.0 * max(max_chord, L)):
                    back = zB - z_start
                    d_lb = norm(back)
                if detect_closed and left_start:
                    # the chord [z, zB] lies within L of zB: only then can it pass within tol of z_start
                    if d_lb <= L + tol and t_start @ tn > 0:
                        seg = dzc
                        tau = min(max(float((z_start - z) @ seg) / float(seg @ seg), 0.0), 1.0)
                        gap = z + tau * seg - z_start
                        if norm(gap) < tol:
                            stop_closed = tau * L
                if events:
                    limit = min(stop_bound[0] if stop_bound else np.inf,
                                stop_closed if stop_closed is not None else np.inf)
                    events.sort(key=lambda e: e[0])
                    for s_star, kind, zs, ans, data in events:
                        if s_star >= limit:
                            continue
                        pt = self._add(self._point(zs, ans, arclen + s_star, label=kind, extra=data), kind, data)
                        yield pt
                        if kind in stop_kinds:
                            br.termination = TerminationReason.SPECIAL_POINT
                            br.message = f"stopped at the first {kind} point (settings.stop_at)"
                            return
                if stop_bound is not None and stop_bound[0] <= (stop_closed if stop_closed is not None else np.inf):
                    s_b, zb, Jb, tb, name, bnd = stop_bound
                    anb = sys.analyse(zb, Jb, tb)
                    pt = self._add(self._point(zb, anb, arclen + s_b, label="EP"), "EP", {"bound": name, "value": bnd},
                                   message=f"parameter {name} reached its bound {bnd}")
                    br.termination = TerminationReason.BOUNDARY
                    br.message = f"parameter {name} reached its bound {bnd:g}"
                    yield pt
                    return
                if stop_closed is not None:
                    pt = BranchPoint(x=first.x.copy(), p=first.p.copy(), eigenvalues=first.eigenvalues.copy(),
                                     n_unstable=first.n_unstable, s=arclen + stop_closed, label="EP", data=dict(first.data))
                    self._add(pt)
                    br.termination = TerminationReason.CLOSED
                    br.closed = True
                    br.message = f"closed curve: returned to the start point after arclength {arclen + stop_closed:.6g}"
                    yield pt
                    return
                arclen += L
                # a prediction already within var_tol / 4 of the curve: the next one is likely as good, and
                # then the posterior test accepts it outright (one evaluation) -- a chord start would
                # spend a residual and a solve on a correction it does not need
                chord_start = allow_chord and not (posterior and corr.first_correction < 0.25 * var_tol)
                if history is not None:
                    history.push(zB, arclen)
                    if poly:
                        extrapolate = corr.iterations <= 2     # worse than a tangent step typically is
                    elif corr.iterations > 1:
                        extrapolate = True
                pt = self._add(self._point(zB, anB, arclen))
                n_regular += 1
                if user_names:
                    user_vals = user_valsB
                sys.accept(zE, JB, tn, anB)
                z, t, J, an = zB, tn, JB, anB
                if remaps:
                    mapping = sys.remap(z)
                    if mapping is not None:
                        # a new discretisation of the same curve (e.g. an adapted collocation mesh): the
                        # point, the start point, the extrapolation history and the tangent follow it
                        z = mapping(z)
                        z_start, t_start = mapping(z_start), mapping(t_start)
                        t_start /= norm(t_start)
                        if history is not None:
                            history.transform(mapping)
                        _, J = resjac(z)
                        t = tangent(J, mapping(t))
                        an = sys.analyse(z, J, t)
                        d_lb = 0.0
                if L > max_chord:
                    max_chord = L
                if not left_start:
                    left_start = d_lb > 3.0 * max_chord
                if corr.iterations <= easy_iters:
                    h = min(h * grow, max_step)
                yield pt
            br.termination = TerminationReason.MAX_POINTS
            br.message = f"maximum number of points ({st.max_points}) reached"
            br.points[-1].label = "EP"
        except GeneratorExit:
            br.termination = TerminationReason.STOPPED
            br.message = "stopped by the caller"
            raise
        finally:
            self._done = True


def merge_directions(forward: Branch, backward: Branch | None) -> Branch:
    """One branch from a backward run (reversed, arclength negated) followed by a forward run
    sharing the same start point."""
    if backward is None or len(backward.points) <= 1:
        return forward
    out = Branch(kind=forward.kind, free=forward.free, param_names=forward.param_names, closed=forward.closed)
    nb = len(backward.points)
    for pt in reversed(backward.points[1:]):
        pt.s = -pt.s
        out.points.append(pt)
    out.points.extend(forward.points)
    out.points[nb - 1].label = None   # the start point is interior now
    for sp in reversed(backward.special_points):
        sp.index = nb - 1 - sp.index
        out.special_points.append(sp)
    for sp in forward.special_points:
        sp.index += nb - 1
        out.special_points.append(sp)
    out.termination = forward.termination
    out.message = (f"forward: {forward.termination.value if forward.termination else '?'} ({forward.message}); "
                   f"backward: {backward.termination.value if backward.termination else '?'} ({backward.message})")
    return out
