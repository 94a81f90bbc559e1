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
* **events** (:mod:`.events`, one protocol, :class:`~.events.SignChangeEvent`): the system's test
  functions, the **user functions** (``settings.user_functions``, MatCont's Userfunctions / AUTO's
  UZR: every ``g(x, p)`` evaluated at each accepted point, a zero reported as a ``UZ`` point with
  ``data['function']``; ``'UZ'`` in ``stop_at`` ends the run there) and the parameter bounds.  A
  sign change of ``psi`` between two accepted points is located by Brent's method on
  ``s -> psi(z(s))``, where ``z(s)`` is the curve point on the hyperplane ``d.(z - z_A - s d) = 0``
  (``d`` the unit chord), corrected by Newton to ~1e-12, with its tangent oriented along ``d``.  For
  a test function the system then confirms the point (e.g. rejects neutral saddles for H) and
  computes its data.

**Structure.**  A run is :meth:`CurveTracer.start` (the :class:`StepState` at the start point, like
BifurcationKit's ``ContState``) followed by :meth:`CurveTracer.step` (BifurcationKit's ``iterate``)
until a step ends the run: each step goes from one accepted point to the next -- predict and correct
(:meth:`~CurveTracer._correct`), the events' crossings (:meth:`~CurveTracer._crossings`), the closed
curve (:meth:`~CurveTracer._closed_at`), the new point accepted (:meth:`~CurveTracer._accept`) -- and
returns a :class:`StepOutcome` (its points, or why the run ends).
"""

from __future__ import annotations

import math
import operator
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Callable, Iterator

import numpy as np
from scipy.optimize import brentq

from .corrector import Correction, hyperplane_newton, moore_penrose, tangent, tangent_det
from .errors import LocationError, StepSizeTooSmallError, TimeLimitError
from .events import Crossing, ParameterBoundEvent, SignChangeEvent, BifurcationTestEvent, UserFunctionEvent
from .linalg import norm
from .predictor import Extrapolator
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

    def accept(self, z: np.ndarray, J: np.ndarray, t: np.ndarray, analysis: Analysis) -> None:
        """Hook after a point is accepted (update borders / orientation references)."""

    def confirm(self, kind: str, z: np.ndarray, J: np.ndarray, t: np.ndarray, analysis: Analysis
                ) -> tuple[bool, dict, np.ndarray | None]:
        """Is the located zero of ``psi_kind`` a genuine special point?  Returns ``(ok, data, z_refined)``."""
        return True, {}, None

    def remap(self, z: np.ndarray) -> Callable[[np.ndarray], np.ndarray] | None:
        """Called after :meth:`accept` when ``remaps`` is set: ``None``, or the linear map onto a new
        discretisation of the curve (the system has switched to it; e.g. an adapted collocation mesh),
        which the driver applies to the accepted point, the start point, its extrapolation history
        and the tangent."""
        return None


@dataclass(slots=True, eq=False)
class StepState:
    """Where a run stands between two accepted points (BifurcationKit's ``ContState``): what
    :meth:`CurveTracer.step` reads and updates.  Arrays are the tracer's own (read-only outside)."""

    z: np.ndarray                   # the last accepted point
    tangent: np.ndarray             # unit tangent there, oriented along the direction of travel
    jacobian: np.ndarray            # F_z there
    analysis: Analysis              # eigenvalues and test functions there
    event_values: list[float]       # each watched event function (CurveTracer.events) there
    step_size: float                # arclength step h of the next prediction
    first: BranchPoint              # the start point (appended again when the curve closes)
    z_start: np.ndarray             # start point and tangent (closed-curve test)
    t_start: np.ndarray
    history: Extrapolator | None    # the last accepted points, for the extrapolation predictor
    chord_start: bool               # the next corrector starts with the last point's Jacobian
    deadline: float | None          # time.monotonic() after which the run ends (settings.max_time_s)
    arclength: float = 0.0          # sum of the chords from the start point
    n_regular: int = 1              # accepted points (the start point included)
    longest_chord: float = 0.0
    left_start: bool = False        # the run has left the start point's neighbourhood
    start_distance_bound: float = 0.0   # a lower bound of |z - z_start| (the exact distance now and then)
    extrapolate: bool = False       # predict by extrapolation (switched on by a tangent step needing > 1 iteration)


@dataclass(slots=True, eq=False)
class StepOutcome:
    """What one :meth:`CurveTracer.step` produced: ``accepted``, the new accepted point (``None`` when
    the run ended in the step), after the special points ``points`` located in the step (in order of
    arclength; the last one may be the run's end point), each with ``(kind, data, message)`` of its
    special point (``kind`` None: no special point, e.g. the closing point).  ``termination`` is set
    when the run ends with them; ``error`` (with ``termination``) when it ends without a new point
    (:meth:`CurveTracer._end_early`)."""

    accepted: BranchPoint | None = None
    points: list[tuple[BranchPoint, str | None, dict | None, str]] = ()
    termination: TerminationReason | None = None
    message: str = ""
    closed: bool = False
    error: Exception | None = None


@dataclass(slots=True, eq=False)
class _Corrected:
    """A converged step: the corrector's result, the tangent and ``det([J; t^T])`` at its point,
    the chord ``dz`` from the last accepted point and its length, and whether it was extrapolated.
    One per tracer, filled anew by every step's :meth:`CurveTracer._correct` (the step has used it
    up before the next one: no allocation per step)."""

    correction: Correction
    tangent: np.ndarray
    det: float
    chord: np.ndarray
    length: float
    extrapolated: bool


class CurveTracer:
    """Iterable continuation run; ``for pt in tracer`` yields :class:`BranchPoint` as they are computed
    (located special points included, with ``pt.label`` set); ``tracer.branch`` collects them.

    The run is :meth:`start` followed by :meth:`step` until a step ends it (or ``max_points``); each
    step goes from one accepted point (a :class:`StepState`) to the next and can be driven alone."""

    def __init__(self, system: CurveSystem, z0: np.ndarray, t0: np.ndarray, settings: ContinuationSettings,
                 branch_kind: str = "EQ") -> None:
        self.system = system
        self.z0 = np.asarray(z0, dtype=float).copy()
        self.t0 = np.asarray(t0, dtype=float) / np.linalg.norm(t0)
        self.settings = settings
        self.branch = Branch(kind=branch_kind, free=tuple(system.free), param_names=tuple(system.param_names))
        self._done = False
        # the sign-change events of every step, in the order their crossings are located: the
        # system's test functions, the user functions, the parameter bounds
        self.events: list[SignChangeEvent] = [BifurcationTestEvent(system, kind) for kind in system.test_kinds
                                              if settings.detects(kind)]
        self.events += [UserFunctionEvent(system, name, g) for name, g in settings.user_functions.items()]
        self.events += [ParameterBoundEvent(system, k, bound) for k, name in enumerate(system.free)
                        for bound in settings.bounds.get(name, (-np.inf, np.inf)) if np.isfinite(bound)]
        # the events' values at a point: those with an analysis key read from analysis.tests in one
        # C-level pass (map), the others by their value() (the events are fixed from here on)
        self._event_keys = [event.analysis_key for event in self.events]
        self._event_nans = [math.nan] * len(self.events)
        self._event_zeros = [0.0] * len(self.events)
        self._unkeyed_events = [(i, event) for i, event in enumerate(self.events) if event.analysis_key is None]
        self._stop_kinds = frozenset(settings.stop_at)
        # a corrected point farther than 2 h + this from the last one jumped to another branch
        self._jump_slack = 10 * settings.var_tol
        # per-run constants of the step, bound once: the step reads them from these tuples into
        # locals (a step is ~50 us, and a few dozen attribute look-ups cost ~1 us of it)
        self._corrector = (system.residual_jacobian, system.residual)
        self._tolerances = (settings.fun_tol, settings.var_tol, settings.max_corr_iters, settings.max_newton_iters)
        self._posterior = bool(system.posterior_convergence)
        self._chord_start = bool(system.chord_start)
        self._min_tangent_cos = settings.min_tangent_cos
        self._quarter_var_tol = 0.25 * settings.var_tol
        self._remaps = bool(system.remaps)
        self._closed_tol, self._detect_closed = settings.closed_tol, settings.detect_closed
        self._step_growth = (settings.easy_iters, settings.step_increase, settings.max_step)
        self._corrected = _Corrected(None, None, math.nan, None, math.nan, False)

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
    def _point(self, z, analysis: Analysis, s: float, label: str | None = None, extra: dict | None = None
               ) -> BranchPoint:
        x, p = self.system.split(z)
        data = dict(analysis.data)
        if extra:
            data.update(extra)
        # x is a view of z (which the system may keep); p and the eigenvalues are the point's own
        return BranchPoint(x.copy(), p, analysis.eigenvalues, analysis.n_unstable, float(s), label, data)

    def _add(self, pt: BranchPoint, kind: str | None = None, data: dict | None = None, message: str = "") -> BranchPoint:
        self.branch.points.append(pt)
        if kind is not None:
            self.branch.special_points.append(SpecialPoint(kind=PointKind(kind), index=len(self.branch.points) - 1,
                                                           x=pt.x, p=pt.p, eigenvalues=pt.eigenvalues,
                                                           data=dict(data or {}), message=message))
        return pt

    def _chord_point(self, zA, d, s, near=None, full=True):
        """Curve point on the hyperplane ``d.(z - zA) = s``.  ``near = (s_n, z_n, J_n, t_n)``: a corrected
        point nearby, used as warm start (``z_n + (s - s_n)/(d.t_n) t_n``) and chord Jacobian; with
        ``full=False`` only the cheap rows of the returned Jacobian are exact (see
        :meth:`CurveSystem.partial_jacobian`)."""
        system = self.system
        warm = {}
        if near is not None:
            s_n, z_n, J_n, t_n = near
            dt = float(d @ t_n)
            if abs(dt) > 0.1:
                warm = dict(z_start=z_n + ((s - s_n) / dt) * t_n, J0=J_n, partial=system.partial_jacobian,
                            final_full=full)
        correction = hyperplane_newton(system.residual_jacobian, zA + s * d, d, tol=1e-13, max_iters=12,
                                       accept_tol=max(1e-9, 1e-3 * self.settings.fun_tol), **warm)
        if not correction.ok:
            raise LocationError(f"cannot correct the curve point at chord parameter {s:.3e}: {correction.reason}")
        t = tangent(correction.J, d if near is None else near[3])
        if t @ d < 0.0:
            # between two nearby curve points the tangent runs along the chord; the neighbour's
            # tangent is no reliable reference next to a branch point, where it is an arbitrary vector
            # of the 2-d null space (and would flip the sign of the orientation-dependent tests)
            t = -t
        return correction.z, correction.J, t, correction.reason != "partial"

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

    def _event_values(self, z: np.ndarray, analysis: Analysis) -> list[float]:
        """``[psi_e(z) for e in events]`` at an accepted point: ``analysis.tests.get(e.analysis_key, nan)``
        for an event with an analysis key (all of them in one pass), ``e.value(z, analysis)`` otherwise."""
        values = list(map(analysis.tests.get, self._event_keys, self._event_nans))
        for i, event in self._unkeyed_events:
            values[i] = event.value(z, analysis)
        return values

    def start(self) -> StepState:
        """The state at the start point ``z0``: its Jacobian, tangent (oriented along ``t0``),
        analysis and event values; the point itself is ``state.first`` (label EP)."""
        system, settings = self.system, self.settings
        z = self.z0
        _, J = system.residual_jacobian(z)
        t, det_t = tangent_det(J, self.t0)
        analysis = system.analyse_step(z, J, t, det_t)
        system.accept(z, J, t, analysis)
        first = self._point(z, analysis, 0.0, label="EP")
        order = int(system.predictor_order)
        history = Extrapolator(order, z.size) if order > 1 else None
        if history is not None:
            history.push(z, 0.0)
        deadline = time.monotonic() + settings.max_time_s if settings.max_time_s is not None else None
        return StepState(z=z, tangent=t, jacobian=J, analysis=analysis, event_values=self._event_values(z, analysis),
                         step_size=settings.init_step, first=first, z_start=z.copy(), t_start=t.copy(),
                         history=history, chord_start=self._chord_start, deadline=deadline)

    def step(self, state: StepState) -> StepOutcome:
        """One continuation step from ``state`` (BifurcationKit's ``iterate``): predict, correct
        (retrying with smaller steps), locate the crossings of the events between the two points,
        test for a closed curve, and accept the new point -- ``state`` then describes it -- unless
        the run ends in this step (a terminal or ``stop_at`` crossing, a closed curve, a failure)."""
        corrected = self._correct(state)
        if corrected.__class__ is StepOutcome:
            return corrected
        correction = corrected.correction
        z_new = correction.z
        # where the Jacobian was evaluated (the analysis differences against it): less than var_tol
        # from the point
        z_evaluated = correction.z_eval
        if z_evaluated is None:
            z_evaluated = z_new
        analysis_new = self.system.analyse_step(z_evaluated, correction.J, corrected.tangent, corrected.det)
        # (self._event_values inlined: a call less per step)
        values_new = list(map(analysis_new.tests.get, self._event_keys, self._event_nans))
        for i, event in self._unkeyed_events:
            values_new[i] = event.value(z_new, analysis_new)
        values = state.event_values
        crossed = None
        # psi_a psi_b <= 0 is necessary for every event's crossing: tested for all events at once in
        # C (map; a NaN product is no crossing), and only then event by event with event.crossed
        if any(map(operator.le, map(operator.mul, values, values_new), self._event_zeros)):
            crossed = [(event, value, value_new) for event, value, value_new in zip(self.events, values, values_new)
                       if value * value_new <= 0.0 and event.crossed(value, value_new)]
        crossings, terminal = self._crossings(state, corrected, crossed) if crossed else ((), None)
        s_closed = self._closed_at(state, corrected)
        if terminal is None and s_closed is None and not crossings:
            return StepOutcome(self._accept(state, corrected, z_evaluated, analysis_new, values_new))
        return self._ending_or_crossed(state, corrected, z_evaluated, analysis_new, values_new, crossings, terminal,
                                       s_closed)

    def _ending_or_crossed(self, state: StepState, corrected: _Corrected, z_evaluated: np.ndarray,
                           analysis_new: Analysis, values_new: list[float], crossings: list[Crossing],
                           terminal: Crossing | None, s_closed: float | None) -> StepOutcome:
        """The outcome of a step with crossings or an end: the crossings before the first end (a
        terminal crossing or the closed curve), each a special point, the run ending at the first of a
        ``stop_at`` kind; then the terminal crossing's EP, the closing point, or the accepted point."""
        outcome = StepOutcome(points=[])
        s_end = min(terminal.s if terminal is not None else math.inf, s_closed if s_closed is not None else math.inf)
        for crossing in crossings:
            if crossing.s >= s_end:
                continue
            point = self._point(crossing.z, crossing.analysis, state.arclength + crossing.s, label=crossing.kind,
                                extra=crossing.data)
            outcome.points.append((point, crossing.kind, crossing.data, crossing.message))
            if crossing.kind in self._stop_kinds:
                outcome.termination = TerminationReason.SPECIAL_POINT
                outcome.message = f"stopped at the first {crossing.kind} point (settings.stop_at)"
                return outcome
        if terminal is not None and terminal.s <= (s_closed if s_closed is not None else math.inf):
            analysis = self.system.analyse(terminal.z, terminal.J, terminal.t)
            point = self._point(terminal.z, analysis, state.arclength + terminal.s, label=terminal.kind)
            outcome.points.append((point, terminal.kind, terminal.data, terminal.message))
            outcome.termination = TerminationReason.BOUNDARY
            outcome.message = f"parameter {terminal.data['bound']} reached its bound {terminal.data['value']:g}"
            return outcome
        if s_closed is not None:
            first = state.first
            point = BranchPoint(x=first.x.copy(), p=first.p.copy(), eigenvalues=first.eigenvalues.copy(),
                                n_unstable=first.n_unstable, s=state.arclength + s_closed, label="EP",
                                data=dict(first.data))
            outcome.points.append((point, None, None, ""))
            outcome.termination = TerminationReason.CLOSED
            outcome.closed = True
            outcome.message = (f"closed curve: returned to the start point after arclength "
                               f"{state.arclength + s_closed:.6g}")
            return outcome
        outcome.accepted = self._accept(state, corrected, z_evaluated, analysis_new, values_new)
        return outcome

    def _correct(self, state: StepState) -> _Corrected | StepOutcome:
        """Prediction and correction from ``state``: the prediction at step ``h``, ``z_pred = z + h t``
        or the extrapolation polynomial at ``s + h`` (:class:`~.predictor.Extrapolator`), corrected
        (Moore-Penrose); a failed correction, a turned tangent (``t_new . t < min_tangent_cos``) or a
        point that jumped (``|z_new - z| > 2 h + 10 var_tol``) is retried -- first
        with the tangent and fresh Newton when the extrapolation / chord start was used, else at
        ``h * step_decrease``.  Returns the converged step, or the outcome ending the run (time limit,
        step too small); ``state.step_size``, ``extrapolate`` and ``chord_start`` follow the retries."""
        z, t, h = state.z, state.tangent, state.step_size
        residual_jacobian, residual = self._corrector
        fun_tol, var_tol, max_corr, max_newton = self._tolerances
        tries = 0
        reason = ""
        while True:
            deadline = state.deadline
            if deadline is not None and time.monotonic() > deadline:
                system = self.system
                x, p = system.split(z)
                err = TimeLimitError(self.settings.max_time_s, x=x, p=p, free_value=system.free_values(z),
                                     steps=state.n_regular)
                return StepOutcome(termination=TerminationReason.TIME_LIMIT, error=err)
            extrapolated = state.extrapolate and tries == 0 and state.history.ready
            z_predicted = state.history(state.arclength + h) if extrapolated else z + h * t
            J_chord = state.jacobian if state.chord_start else None
            correction = moore_penrose(residual_jacobian, residual, z_predicted, t, fun_tol, var_tol, max_corr,
                                       max_newton, J_chord, self._posterior)
            if correction.ok:
                t_new, det_t = correction.v, correction.det     # the corrector's tangent and det([J; t^T])
                if t_new is None:
                    t_new, det_t = tangent_det(correction.J, t)
                chord = correction.z - z
                length = norm(chord)
                cos_turn = t_new.dot(t)
                if cos_turn < self._min_tangent_cos:
                    reason = f"tangent turned by {np.degrees(np.arccos(np.clip(cos_turn, -1, 1))):.1f} deg"
                elif length > 2.0 * h + self._jump_slack:
                    reason = f"corrected point jumped {length:.2e} for step {h:.2e}"
                else:
                    corrected = self._corrected
                    corrected.correction = correction
                    corrected.tangent = t_new
                    corrected.det = det_t
                    corrected.chord = chord
                    corrected.length = length
                    corrected.extrapolated = extrapolated
                    return corrected
            else:
                reason = correction.reason
            if extrapolated or J_chord is not None:
                # the extrapolation / chord start failed: tangent and fresh Newton at the same step
                state.extrapolate = state.extrapolate and not extrapolated
                state.chord_start = False
                continue
            tries += 1
            settings = self.settings
            state.step_size = h = h * settings.step_decrease
            if h < settings.min_step or tries > settings.max_retries:
                system = self.system
                x, p = system.split(z)
                err = StepSizeTooSmallError(x=x, p=p, step=h, free_value=system.free_values(z),
                                            reason=f"{reason} (after {tries} attempts)")
                return StepOutcome(termination=TerminationReason.STEP_TOO_SMALL, error=err)

    def _crossings(self, state: StepState, corrected: _Corrected, crossed: list[tuple[SignChangeEvent, float, float]]
                   ) -> tuple[list[Crossing], Crossing | None]:
        """The located crossings in ``(z, z_new]`` of the ``crossed`` events (with their values at both
        ends): the non-terminal ones sorted by chord parameter (ties in event order), and the first
        terminal one (``None`` if none)."""
        z, z_new = state.z, corrected.correction.z
        ends = ((state.jacobian, state.tangent), (corrected.correction.J, corrected.tangent))
        crossings: list[Crossing] = []
        terminal = None
        for event, value, value_new in crossed:
            try:
                s, zs, Js, ts = self._locate(event.value_on_curve, z, z_new, value, value_new, ends=ends,
                                             full=event.full_jacobian)
            except (LocationError, ValueError, RuntimeError) as err:
                crossing = event.location_failed(err, Crossing(corrected.length, event.kind, z_new, ends[1][0],
                                                               ends[1][1]))
            else:
                crossing = event.located(s, zs, Js, ts)
            if crossing is None:
                continue
            if not crossing.terminal:
                crossings.append(crossing)
            elif terminal is None or crossing.s < terminal.s:
                terminal = crossing
        crossings.sort(key=lambda c: c.s)
        return crossings, terminal

    def _closed_at(self, state: StepState, corrected: _Corrected) -> float | None:
        """Chord parameter ``tau L`` where the step's chord ``z + tau c`` (``c = z_new - z``, ``L = |c|``,
        ``tau = clip((z_start - z).c / |c|^2, 0, 1)``) passes within ``closed_tol`` of the start point,
        ``|z + tau c - z_start| < closed_tol``, once the run has left the start's neighbourhood and with
        ``t_start . t_new > 0`` (``None``: it does not).  Keeps ``state.start_distance_bound`` a lower
        bound of ``|z_new - z_start|`` (``d_new >= d_old - L``, exact every few steps)."""
        closed_tol = self._closed_tol
        length = corrected.length
        tol = closed_tol if closed_tol is not None else 0.25 * length + self._jump_slack
        # |z_new - z_start|, or a lower bound of it by the triangle inequality while that keeps the
        # start point out of reach (distance > max(L + tol, 3 max(longest chord, L))): an exact
        # distance every few steps only
        distance = state.start_distance_bound - length
        left = state.left_start
        longest = state.longest_chord
        if not left or distance <= length + tol or distance <= 3.0 * (longest if longest > length else length):
            distance = norm(corrected.correction.z - state.z_start)
        state.start_distance_bound = distance
        if not (left and self._detect_closed):
            return None
        # the chord lies within its length of z_new: only then can it pass within tol of z_start
        if distance <= length + tol and state.t_start @ corrected.tangent > 0:
            z, chord, z_start = state.z, corrected.chord, state.z_start
            tau = min(max(float((z_start - z) @ chord) / float(chord @ chord), 0.0), 1.0)
            if norm(z + tau * chord - z_start) < tol:
                return tau * length
        return None

    def _accept(self, state: StepState, corrected: _Corrected, z_evaluated: np.ndarray, analysis_new: Analysis,
                values_new: list[float]) -> BranchPoint:
        """Make the step's point the state's accepted point (the system's :meth:`~CurveSystem.accept`,
        then a :meth:`~CurveSystem.remap` if it changes the discretisation) and set up the next step:
        ``s <- s + L`` (chord length), the extrapolation history and predictor choice, the chord start,
        and ``h <- min(h step_increase, max_step)`` after a correction of at most ``easy_iters``
        iterations."""
        correction = corrected.correction
        z_new, J_new, t_new, iterations = correction.z, correction.J, corrected.tangent, correction.iterations
        length = corrected.length
        arclength = state.arclength = state.arclength + length
        # a prediction already within var_tol / 4 of the curve: the next one is likely as good, and
        # then the posterior test accepts it outright (one evaluation) -- a chord start would
        # spend a residual and a solve on a correction it does not need
        state.chord_start = self._chord_start and not (
            self._posterior and correction.first_correction < self._quarter_var_tol)
        history = state.history
        if history is not None:
            history.push(z_new, arclength)
            if corrected.extrapolated:
                state.extrapolate = iterations <= 2     # worse than a tangent step typically is
            elif iterations > 1:
                state.extrapolate = True
        point = self._point(z_new, analysis_new, arclength)
        state.n_regular += 1
        self.system.accept(z_evaluated, J_new, t_new, analysis_new)
        state.z, state.tangent, state.jacobian, state.analysis = z_new, t_new, J_new, analysis_new
        state.event_values = values_new
        if self._remaps:
            mapping = self.system.remap(z_new)
            if mapping is not None:
                self._follow_remap(state, mapping)
        longest_chord = state.longest_chord
        if length > longest_chord:
            state.longest_chord = longest_chord = length
        if not state.left_start:
            state.left_start = state.start_distance_bound > 3.0 * longest_chord
        easy_iters, grow, max_step = self._step_growth
        if iterations <= easy_iters:
            state.step_size = min(state.step_size * grow, max_step)
        return point

    def _follow_remap(self, state: StepState, mapping: Callable[[np.ndarray], np.ndarray]) -> None:
        """A new discretisation of the same curve (e.g. an adapted collocation mesh): the point, the
        start point, the extrapolation history and the tangent follow it; Jacobian, analysis and the
        event values that depend on the discretisation are recomputed there."""
        system = self.system
        z = state.z = mapping(state.z)
        state.z_start, state.t_start = mapping(state.z_start), mapping(state.t_start)
        state.t_start /= norm(state.t_start)
        if state.history is not None:
            state.history.transform(mapping)
        _, J = system.residual_jacobian(z)
        t = tangent(J, mapping(state.tangent))
        state.jacobian, state.tangent = J, t
        analysis = state.analysis = system.analyse(z, J, t)
        state.event_values = [event.value(z, analysis) if event.reevaluated_after_remap else value
                              for event, value in zip(self.events, state.event_values)]
        state.start_distance_bound = 0.0

    def _run(self) -> Iterator[BranchPoint]:
        branch, settings = self.branch, self.settings
        state = self.start()
        yield self._add(state.first)
        try:
            while state.n_regular < settings.max_points:
                outcome = self.step(state)
                if outcome.points or outcome.termination is not None:
                    if outcome.error is not None:
                        self._end_early(outcome.error, outcome.termination, state.n_regular)
                        return
                    last = len(outcome.points) - 1
                    for i, (point, kind, data, message) in enumerate(outcome.points):
                        self._add(point, kind, data, message)
                        if i == last and outcome.termination is not None:
                            # the run ends with this point (a caller stopping at it still sees STOPPED)
                            branch.termination, branch.message = outcome.termination, outcome.message
                            branch.closed = branch.closed or outcome.closed
                        yield point
                    if outcome.termination is not None:
                        return
                yield self._add(outcome.accepted)
            branch.termination = TerminationReason.MAX_POINTS
            branch.message = f"maximum number of points ({settings.max_points}) reached"
            branch.points[-1].label = "EP"
        except GeneratorExit:
            branch.termination = TerminationReason.STOPPED
            branch.message = "stopped by the caller"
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
