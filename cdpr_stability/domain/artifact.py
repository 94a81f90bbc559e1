"""StabilityDomain artefact: parameters, content hash, polylines + kinds, special points, certification,
the radial data of the rejection reasons; save/load (npz arrays + embedded JSON + the margin index's cell
arrays) and a hash-keyed, verified, size-bounded cache (:func:`load_or_compute`).

A cache entry is trusted only after :mod:`.verify` has checked it against the model of the REQUESTED
configuration (bounded read, identity, structure, a physical spot check of the boundary: ~20 ms); only then
is the margin index restored from its stored arrays (sealed by the polyline's fingerprint and the arrays'
digest, see :meth:`.margin.MarginIndex.from_state`) or, if those are unusable, rebuilt and the entry
rewritten.  An entry that fails verification is recomputed and overwritten.  Both are logged (logger
``cdpr_stability.domain``); ``StabilityDomain.origin`` says which happened.  The cache keeps at most
``max_entries`` entries (least recently used evicted), and a computation can be abandoned between its
stages (``cancelled`` → :class:`DomainComputationCancelled`) or stopped there when it has run past its
time budget (``time_budget_s`` → :class:`.errors.DomainTimeBudgetExceeded`).

A configuration without a usable domain is a typed error, not a zero-area domain
(:class:`.errors.NoUsableDomainError`, checked before any continuation where it can be): the centre is not a
usable design point (:func:`~cdpr_stability.model.design_point.check_design_point`: conditions 1-4), a centre
cable tension is not above ``min_tension``, or the domain does not contain the disc of
:data:`~cdpr_stability.model.design_point.MIN_RADIUS_FRACTION` of the farthest winder's distance about the
centre: the plant's condition 5, checked before any continuation, and the computed (or cached) domain's
inradius after it (a tension floor can make it smaller)."""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import cdpr_stability

from ..model import CDPRParams, ClosedLoop, ControllerKind
from ..model.design_point import NEAR_CENTRE, check_design_point, minimum_radius
from ..continuation import ContinuationError
from .boundary import BoundaryError, compute_stability_boundary
from .certify import Certification, certify_interior
from .errors import (CENTRE_TENSION, CENTRE_UNUSABLE, MIN_RADIUS, MIN_RADIUS_FRACTION, DomainTimeBudgetExceeded,
                     NoUsableDomainError)
from .kinds import ray_direction
from .margin import INSIDE, OUTSIDE_WORKSPACE, IndexStateError, MarginIndex, RejectionReasons, scan_rejection_radii
from .radial import compute_ray_domain, stability_reaches_workspace
from .symmetry import detect_symmetry
from .usable import NonStarShapedDomainError, compute_usable, polygon_area
from .verify import CacheVerificationError, check_identity, check_structure, read_npz_bounded, spot_check

DEFAULT_SETTINGS: dict[str, Any] = {"n_theta": 720, "boundary_step": None, "dr": 0.01, "certify_rays": 180,
                                    "certify_radial": 30, "certify_grid": 0.01, "detect_gh": True}
#: Settings that enter a domain's inputs (and hash) only when they differ from these defaults: the hashes
#: of the domains computed without them (recorded in bags, naming cache files) stay what they were.
#: ``certify_min_decay_rate`` [1/s]: an interior sample is a pocket unless −max Re λ exceeds it
#: (0: asymptotic stability; more demands that the whole interior decays at least that fast).
OPTIONAL_SETTINGS: dict[str, Any] = {"certify_min_decay_rate": 0.0}

#: npz key prefix of the margin index's state arrays.
_INDEX_KEY = "margin_index_"
#: a cache entry's file name: <sha256 domain_id>.npz (nothing else in the folder is ever deleted)
_ENTRY_NAME = re.compile(r"[0-9a-f]{64}\.npz")
_LOG = logging.getLogger(__name__)


class DomainComputationCancelled(Exception):
    """``cancelled()`` returned True between two stages of a domain computation: it was abandoned
    (nothing is stored)."""


def _check_cancelled(cancelled: Callable[[], bool] | None, stage: str) -> None:
    if cancelled is not None and cancelled():
        raise DomainComputationCancelled(f"domain computation cancelled before {stage}")


class _Stages:
    """Asked before each stage of a computation: ``cancelled()`` True raises
    :class:`DomainComputationCancelled`; past ``time_budget_s`` of wall time since construction (the
    monitor's wait, whatever else the machine runs) raises :class:`.errors.DomainTimeBudgetExceeded`."""

    def __init__(self, cancelled: Callable[[], bool] | None, time_budget_s: float | None) -> None:
        if time_budget_s is not None and not time_budget_s > 0.0:
            raise ValueError(f"time_budget_s must be > 0, got {time_budget_s!r}")
        self.cancelled, self.time_budget_s = cancelled, time_budget_s
        self.started = time.monotonic()

    def check(self, stage: str) -> None:
        _check_cancelled(self.cancelled, stage)
        spent = time.monotonic() - self.started
        if self.time_budget_s is not None and spent > self.time_budget_s:
            raise DomainTimeBudgetExceeded(f"domain computation stopped before {stage}: {spent:.3f} s spent, "
                                           f"more than its time budget of {self.time_budget_s:g} s")


def normalized_settings(settings: dict | None) -> dict:
    """DEFAULT_SETTINGS overridden by ``settings``; an :data:`OPTIONAL_SETTINGS` key only if it is not its default."""
    merged = dict(DEFAULT_SETTINGS, **(settings or {}))
    for name, default in OPTIONAL_SETTINGS.items():
        if name in merged and merged[name] == default:
            del merged[name]
    unknown = set(merged) - set(DEFAULT_SETTINGS) - set(OPTIONAL_SETTINGS)
    if unknown:
        raise ValueError(f"unknown domain settings: {', '.join(sorted(unknown))}")
    return merged


def check_centre(params: CDPRParams, kind, omega0: float, min_tension: float, min_radius: float | None = None) -> None:
    """Raise :class:`.errors.NoUsableDomainError` unless the centre is a usable design point (the five
    conditions of :func:`~cdpr_stability.model.design_point.check_design_point`, ``min_radius`` its disc)
    whose cable tensions T_k = Γ_k(x*, 0)/R all exceed ``min_tension`` [N]: every domain is continued from
    there (~3 ms; up to ~60 ms when the disc is at stake)."""
    check = check_design_point(params, kind, omega0, min_radius=min_radius)
    if check.failed == NEAR_CENTRE:   # the plant's own refusal, in its words
        raise NoUsableDomainError(MIN_RADIUS, check.reason)
    if not check.usable:
        raise NoUsableDomainError(CENTRE_UNUSABLE, f"the centre is not a usable design point: {check.reason}")
    low = [k for k, t in enumerate(check.tensions) if not t > min_tension]
    if low:
        values = ", ".join(f"T{k + 1} = {check.tensions[k]:.4g}" for k in low)
        raise NoUsableDomainError(CENTRE_TENSION, f"at the centre {values} N, not above min_tension "
                                                  f"{min_tension:g} N (the centre itself is tension infeasible)")


def inradius(vertices: np.ndarray) -> float:
    """min over the closed polygon's edges of the distance from the centre [m]: the radius of the largest
    disc about q = 0 inside it (its boundary, not only its vertices: a chord passes closer than its ends)."""
    a = np.asarray(vertices, dtype=float)
    if len(a) < 3:
        return 0.0
    b = np.roll(a, -1, axis=0)
    edge = b - a
    length2 = np.sum(edge * edge, axis=1)
    t = np.clip(np.divide(-np.sum(a * edge, axis=1), length2, out=np.zeros(len(a)), where=length2 > 0), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + t[:, None] * edge).T)))


def _require_radius(domain: "StabilityDomain", params: CDPRParams, min_radius: float | None) -> "StabilityDomain":
    """``domain`` if its inradius about the centre is at least ``min_radius`` [m] (default
    :func:`~cdpr_stability.model.design_point.minimum_radius`, the plant's disc), else NoUsableDomainError
    MIN_RADIUS with it."""
    threshold = minimum_radius(params) if min_radius is None else float(min_radius)
    radius = inradius(domain.vertices)
    if not radius >= threshold:
        raise NoUsableDomainError(
            MIN_RADIUS, f"the domain's inradius about the centre {radius * 1e3:.3g} mm (area {domain.area:.3g} m^2) "
                        f"is below the disc of {threshold * 1e3:.3g} mm a domain must contain ({MIN_RADIUS_FRACTION:g} "
                        f"of the farthest winder's distance)", domain=domain)
    return domain


def canonical_inputs(params: CDPRParams, kind, omega0: float, min_tension: float, settings: dict) -> dict:
    return {"params": params.to_dict(), "controller": ControllerKind(kind).value, "omega0": float(omega0),
            "min_tension": float(min_tension), "settings": dict(sorted(settings.items())),
            "code_version": cdpr_stability.__version__}


#: the separators of :func:`domain_hash`'s JSON, and those of :func:`.nodes.conversions.configuration_hash`
#: (json's default): each hash is carried by stored data (cache file names, recorded bags), so each keeps its own
COMPACT_JSON, SPACED_JSON = (",", ":"), (", ", ": ")


def canonical_hash(data: dict, separators: tuple[str, str] = COMPACT_JSON) -> str:
    """sha256 (64 hex) of the canonical JSON of ``data``: sorted keys, floats as ``repr``, ``separators``."""
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=separators).encode()).hexdigest()


def domain_hash(inputs: dict) -> str:
    """sha256 of the canonical JSON (sorted keys, repr floats) of all inputs."""
    return canonical_hash(inputs, COMPACT_JSON)


@dataclass
class StabilityDomain:
    """The usable domain of one (params, controller, ω0, Γ_min, settings).

    After construction: ``origin`` (how the domain came to be: "computed", "loaded from the cache, verified
    (...)", "recomputed: cache entry <path> failed verification: <why>"), ``verification`` (the outcome of
    :mod:`.verify` for a loaded entry, else "not verified (computed from the model)") and ``index_origin``
    ("built", "loaded", "rebuilt: <why>")."""

    inputs: dict
    domain_id: str
    theta: np.ndarray
    r: np.ndarray
    kinds: np.ndarray
    r_stable: np.ndarray
    r_tension: np.ndarray
    r_workspace: np.ndarray
    stable_kinds: np.ndarray
    stable_q_ref: np.ndarray        # stability-boundary polyline (continuation vertices)
    stable_q_eq: np.ndarray         # its image in the (x, y) plane of equilibrium positions
    stable_vertex_kinds: np.ndarray
    #: first violation of the tension / workspace along each ray past the stability boundary (inf: none),
    #: see :func:`.margin.scan_rejection_radii` — what :meth:`classify` compares |q| with
    r_tension_ray: np.ndarray
    r_workspace_ray: np.ndarray
    special_points: list[dict]
    certification: Certification
    info: dict = field(default_factory=dict)
    #: exact margin index of the usable boundary; built here unless given (restored from a cache file)
    index: MarginIndex | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        #: how the index came to be: "built", "loaded" (from the file) or "rebuilt: <why the stored one was not used>"
        self.index_origin = "built" if self.index is None else "loaded"
        if self.index is None:
            self.index = MarginIndex(self.vertices, self.kinds)
        self.origin = "computed"
        self.verification = "not verified (computed from the model)"
        self.reasons = RejectionReasons(self.theta, self.r_tension_ray, self.r_workspace_ray, self.stable_kinds,
                                        CDPRParams.from_dict(self.inputs["params"]).winders_array)

    # ---------------------------------------------------------------- geometry
    @property
    def vertices(self) -> np.ndarray:
        return self.r[:, None] * ray_direction(self.theta)

    @property
    def polylines(self) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        """[(vertices (N, 2), kinds (N,), closed)] — the usable domain's boundary (one closed polyline)."""
        return [(self.vertices, self.kinds.copy(), True)]

    @property
    def area(self) -> float:
        return polygon_area(self.vertices)

    @property
    def stable_area(self) -> float:
        return polygon_area(self.stable_q_ref)

    # ------------------------------------------------------------------ queries
    def margin(self, q_refs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(signed distance [m], BoundaryKind codes, nearest boundary points) for references (M, 2).
        Never raises or warns for float input: NaN for a non-finite reference, a large negative distance
        (−inf only past the float range) for a huge one, see :meth:`.margin.MarginIndex.query`."""
        return self.index.query(q_refs)

    def margin_at(self, x: float, y: float) -> tuple[float, int, tuple[float, float]]:
        """:meth:`margin` of the single reference (x, y) as Python scalars (same values, no arrays)."""
        d, kind, nx, ny = self.index.query_point(x, y)
        return d, kind, (nx, ny)

    def classify(self, q_ref) -> tuple[bool, str]:
        """(inside usable?, reason) from precomputed data in O(log N), a few µs, for any float input
        (no exception, no numpy warning; a non-finite reference is ``outside_workspace``).

        Outside U the reason has the precedence ``outside_workspace`` (q outside the winder triangle, or the
        equilibrium connected to the centre leaves it before |q|) > ``tension_infeasible`` (some Γ_k < Γ_min
        before |q|) > ``outside_stable:<kind>``, read off the radial functions r_W^ray, r_T^ray at the angle
        of q (:class:`.margin.RejectionReasons`; the continuation it replaces is
        ``classify_outside``, now the tests' slow reference in tests/domain/outside_reference.py)."""
        x, y = np.asarray(q_ref, dtype=float).reshape(2).tolist()
        if not (math.isfinite(x) and math.isfinite(y)):
            return False, OUTSIDE_WORKSPACE
        if self.index.inside_point(x, y):
            return True, INSIDE
        return False, self.reasons.reason(x, y)

    @property
    def gamma_min(self) -> float:
        """Minimum winding torque Γ_min = T_min·R [N m] for the minimum cable tension T_min [N]."""
        return float(self.inputs["min_tension"]) * float(self.inputs["params"]["radius"])

    def closed_loop(self) -> ClosedLoop:
        """The closed loop this domain was computed for (rebuilt from the inputs, cached)."""
        cl = getattr(self, "_cl", None)
        if cl is None:
            cl = ClosedLoop(CDPRParams.from_dict(self.inputs["params"]), self.inputs["controller"],
                            self.inputs["omega0"])
            self._cl = cl
        return cl

    def parameters_flat(self) -> tuple[list[str], list[float]]:
        p = self.inputs["params"]
        names = ["m", "inertia", "radius", "b", "xi", "c_moy"]
        vals = [float(p[n]) for n in names]
        for k, w in enumerate(p["winders"]):
            names += [f"winder{k + 1}_x", f"winder{k + 1}_y"]
            vals += [float(w[0]), float(w[1])]
        names += ["omega0", "min_tension", "controller_pid"]
        vals += [self.inputs["omega0"], self.inputs["min_tension"], 1.0 if self.inputs["controller"] == "pid" else 0.0]
        return names, vals

    # ----------------------------------------------------------------- storage
    #: the arrays on the θ grid (one value per boundary vertex) and those of the stability polyline
    _RADIAL = ("theta", "r", "kinds", "r_stable", "r_tension", "r_workspace", "stable_kinds", "r_tension_ray",
               "r_workspace_ray")
    _POLYLINE = ("stable_q_ref", "stable_q_eq", "stable_vertex_kinds")
    _ARRAYS = _RADIAL + _POLYLINE

    def save(self, path) -> Path:
        """Write ``path`` atomically: the domain's arrays, its metadata (JSON) and the margin index's state."""
        path = Path(path)
        meta = {"inputs": self.inputs, "domain_id": self.domain_id, "special_points": self.special_points,
                "certification": self.certification.to_dict(), "info": self.info}
        index = {_INDEX_KEY + k: v for k, v in self.index.state().items()}
        tmp = path.with_name(path.name + f".tmp{os.getpid()}.npz")
        np.savez(tmp, meta=np.array(json.dumps(meta)), **{k: getattr(self, k) for k in self._ARRAYS}, **index)
        os.replace(tmp, path)    # atomic: a concurrent reader never sees a half-written file
        return path

    @classmethod
    def load(cls, path, *, expected_inputs: dict | None = None, expected_id: str | None = None,
             verify: bool = True, rng: np.random.Generator | None = None) -> "StabilityDomain":
        """Read and verify a :meth:`save` file (:mod:`.verify`), then restore its margin index.

        Order: bounded read (sizes, dtypes, shapes before any array is read) → identity (stored inputs ==
        ``expected_inputs`` if given, hash(stored inputs) == stored domain_id == ``expected_id`` if given) →
        structure → physical spot check with the model of the (expected) inputs (``verify``) → only then the
        margin index: the stored one if it checks out (same polyline, intact, consistent), otherwise rebuilt
        (``index_origin`` says why, a warning is logged).  Raises :class:`.verify.CacheVerificationError`
        naming what failed; ``verification`` holds the outcome."""
        arrays = read_npz_bounded(path)
        try:
            meta = json.loads(str(arrays.pop("meta")))
            certification = Certification.from_dict(meta["certification"])
            special_points, info = list(meta["special_points"]), dict(meta.get("info", {}))
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise CacheVerificationError(f"unreadable metadata ({type(error).__name__}: {error})") from error
        check_identity(meta, expected_inputs, expected_id, domain_hash)
        check_structure(arrays, cls._RADIAL, cls._POLYLINE)
        inputs = expected_inputs if expected_inputs is not None else meta["inputs"]
        verification = "not verified (verify=False)"
        if verify:
            cl = ClosedLoop(CDPRParams.from_dict(inputs["params"]), inputs["controller"], inputs["omega0"])
            gamma_min = float(inputs["min_tension"]) * float(inputs["params"]["radius"])
            verification = str(spot_check(cl, gamma_min, arrays["theta"], arrays["r"], arrays["kinds"],
                                          arrays["r_stable"], rng=rng))
        fields_ = dict(inputs=meta["inputs"], domain_id=meta["domain_id"], special_points=special_points,
                       certification=certification, info=info, **{k: arrays[k] for k in cls._ARRAYS})
        state = {k[len(_INDEX_KEY):]: v for k, v in arrays.items() if k.startswith(_INDEX_KEY)}
        why = "the file has no margin index (older cache format)"
        dom = None
        if state:
            vertices = arrays["r"][:, None] * ray_direction(arrays["theta"])
            try:
                dom = cls(**fields_, index=MarginIndex.from_state(vertices, arrays["kinds"], state))
            except (IndexStateError, ValueError, TypeError, KeyError) as error:
                why = f"its margin index is unusable: {error}"
        if dom is None:
            t0 = time.perf_counter()
            dom = cls(**fields_)
            dom.index_origin = f"rebuilt: {why}"
            _LOG.warning("cached domain %s: %s; rebuilt the margin index in %.2f s", path, why,
                         time.perf_counter() - t0)
        dom.verification = verification
        dom.origin = f"loaded from the cache, {verification}"
        return dom


def compute_domain(params: CDPRParams, kind, omega0: float, *, min_tension: float = 0.0,
                   settings: dict | None = None, cancelled: Callable[[], bool] | None = None,
                   time_budget_s: float | None = None, min_radius: float | None = None) -> StabilityDomain:
    """Centre check → boundary (continuation, else rays) → usable radial function → rejection radii →
    certification → artefact → inradius check.

    Raises :class:`.errors.NoUsableDomainError` when there is none (:func:`check_centre` before any
    continuation, the plant's disc of radius ``min_radius`` [m] included, default :func:`minimum_radius`;
    the domain's inradius about the centre below it, after it; 0: neither).  Before each
    stage ``cancelled()`` True raises :class:`DomainComputationCancelled`, and more than ``time_budget_s``
    [s] of wall time since the call raises :class:`.errors.DomainTimeBudgetExceeded` (None: no budget)."""
    stages = _Stages(cancelled, time_budget_s)
    stages.check("the stability boundary")
    settings = normalized_settings(settings)
    check_centre(params, kind, omega0, min_tension, min_radius)
    return _require_radius(_compute(params, kind, omega0, min_tension, settings, stages), params, min_radius)


def _compute(params: CDPRParams, kind, omega0: float, min_tension: float, settings: dict, stages: _Stages
             ) -> StabilityDomain:
    inputs = canonical_inputs(params, kind, omega0, min_tension, settings)
    gamma_min = min_tension * params.radius     # N -> N m
    tol_decay = float(settings.get("certify_min_decay_rate", OPTIONAL_SETTINGS["certify_min_decay_rate"]))
    t0 = time.perf_counter()
    closed_loop = ClosedLoop(params, kind, omega0)
    try:
        reaches = stability_reaches_workspace(closed_loop)
        if reaches is not None:
            raise BoundaryError(reaches)
        boundary = compute_stability_boundary(closed_loop, step=settings["boundary_step"],
                                              detect_gh=settings["detect_gh"])
        if not boundary.star_shaped:
            raise NonStarShapedDomainError("the stability boundary is not star-shaped about the centre")
    except (BoundaryError, ContinuationError, NonStarShapedDomainError) as error:
        # no closed stability curve inside the triangle (none before a tension / workspace limit, a curve
        # leaving the triangle, a branch running into a winder, the engine's run failing on the way, its
        # Jacobian check at a near-singular start): the domain from rays from the centre
        return _compute_from_rays(params, kind, omega0, inputs, closed_loop, gamma_min, settings, t0, error,
                                  stages, tol_decay)
    t1 = time.perf_counter()
    stages.check("the usable domain")
    usable, _scan = compute_usable(closed_loop, boundary, n_theta=settings["n_theta"], gamma_min=gamma_min,
                                   dr=settings["dr"])
    t2 = time.perf_counter()
    stages.check("the rejection radii")
    r_tension_ray, r_workspace_ray = scan_rejection_radii(closed_loop, usable.theta, gamma_min, dr=settings["dr"],
                                                          symmetry=boundary.symmetry)
    t3 = time.perf_counter()
    stages.check("the certification")
    certification = certify_interior(closed_loop, usable.vertices, n_rays=settings["certify_rays"],
                                     n_radial=settings["certify_radial"], grid_step=settings["certify_grid"],
                                     tol_decay=tol_decay)
    t4 = time.perf_counter()
    special_points = [c.to_dict() for c in boundary.codim2]
    info = {"boundary_curve": boundary.curve_kind, "boundary_closed": boundary.closed,
            "star_shaped": boundary.star_shaped, "n_boundary_vertices": len(boundary.z),
            "time_boundary_s": t1 - t0, "time_usable_s": t2 - t1, "time_reasons_s": t3 - t2,
            "time_certify_s": t4 - t3, "time_total_s": t4 - t0, "boundary_traced": boundary.info.get("traced"),
            "engine_points": boundary.info.get("engine_points"), "n_corners": int(len(usable.corners))}
    return StabilityDomain(inputs, domain_hash(inputs), usable.theta, usable.r, usable.kinds, usable.r_stable,
                           usable.r_tension, usable.r_workspace, usable.stable_kinds, boundary.q_ref, boundary.q_eq,
                           boundary.kinds, r_tension_ray, r_workspace_ray, special_points, certification, info)


def _compute_from_rays(params, kind, omega0, inputs, closed_loop, gamma_min, settings, t0, why, stages,
                       tol_decay) -> StabilityDomain:
    """The ray-built usable domain (:mod:`.radial`): r*(θ) = the first loss of stability, tension or
    workspace limit along each ray, its kind what binds; then the same rejection radii and interior
    certification as the traced path.  ``info["boundary_curve"] = "rays"`` and ``info["rays_because"]``
    say why the traced path was not used; there are no codim-2 points (none is traced)."""
    from .certify import connected_equilibria

    rd = compute_ray_domain(closed_loop, n_theta=settings["n_theta"], gamma_min=gamma_min, dr=settings["dr"])
    t1 = time.perf_counter()
    stages.check("the rejection radii")
    sym = detect_symmetry(closed_loop)
    # a ray the rays domain marched clear to the cap (tension and workspace held at every march point,
    # steps ≤ dr) has no rejection radius (inf): only the others are marched again
    r_tension_ray, r_workspace_ray = np.full(len(rd.theta), np.inf), np.full(len(rd.theta), np.inf)
    again = np.flatnonzero(~rd.clear)
    if again.size:
        r_tension_ray[again], r_workspace_ray[again] = scan_rejection_radii(
            closed_loop, rd.theta[again], gamma_min, dr=settings["dr"], symmetry=sym)
    t2 = time.perf_counter()
    stages.check("the certification")
    vertices = rd.r[:, None] * ray_direction(rd.theta)
    certification = certify_interior(closed_loop, vertices, n_rays=settings["certify_rays"],
                                     n_radial=settings["certify_radial"], grid_step=settings["certify_grid"],
                                     tol_decay=tol_decay)
    t3 = time.perf_counter()
    q_stable = rd.r_stable_cap[:, None] * ray_direction(rd.theta)
    X, _ok = connected_equilibria(closed_loop, q_stable * (1 - 1e-9), n_steps=12)
    info = {"boundary_curve": "rays", "rays_because": f"{type(why).__name__}: {why}", "boundary_closed": True,
            "star_shaped": True, "n_boundary_vertices": int(len(rd.theta)), "time_boundary_s": t1 - t0,
            "time_usable_s": 0.0, "time_reasons_s": t2 - t1, "time_certify_s": t3 - t2,
            "time_total_s": t3 - t0, "boundary_traced": "rays", "engine_points": 0, "n_corners": 0}
    return StabilityDomain(inputs, domain_hash(inputs), rd.theta, rd.r, rd.kinds, rd.r_stable, rd.r_tension,
                           rd.r_workspace, rd.stable_kinds, q_stable, X[:, 0:2].copy(), rd.stable_kinds.copy(),
                           r_tension_ray, r_workspace_ray, [], certification, info)


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cdpr_stability"


def load_or_compute(params: CDPRParams, kind, omega0: float, *, min_tension: float = 0.0,
                    settings: dict | None = None, cache_dir=None, max_entries: int | None = 64,
                    cancelled: Callable[[], bool] | None = None, time_budget_s: float | None = None,
                    min_radius: float | None = None) -> StabilityDomain:
    """Load ``<cache_dir>/<domain_id>.npz`` if present and verified against the request, else compute and store it.

    An entry is used only if :meth:`StabilityDomain.load` verifies it against the canonical inputs of THIS
    request (identity, structure, physical spot check); otherwise a WARNING names what failed and the domain
    is recomputed and the entry overwritten.  An entry whose margin index had to be rebuilt is rewritten.
    A hit refreshes the entry's mtime; after a store at most ``max_entries`` entries (``<sha256>.npz``
    files; None: no bound) are kept, the least recently used deleted.  ``cancelled()`` is asked between
    the stages (and before the store): True raises :class:`DomainComputationCancelled`, nothing is stored;
    ``time_budget_s`` and ``min_radius`` as :func:`compute_domain` (a cached domain below ``min_radius`` is refused
    the same way, :class:`.errors.NoUsableDomainError`, nothing is stored for one computed).
    ``origin`` / ``verification`` of the result say what happened."""
    settings = normalized_settings(settings)
    inputs = canonical_inputs(params, kind, omega0, min_tension, settings)
    domain_id = domain_hash(inputs)
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = folder / f"{domain_id}.npz"
    origin = "computed (no cache entry)"
    if path.exists():
        try:
            domain = StabilityDomain.load(path, expected_inputs=inputs, expected_id=domain_id)
        except CacheVerificationError as error:
            _LOG.warning("cached domain %s failed verification: %s; recomputing the domain", path, error)
            origin = f"recomputed: cache entry {path} failed verification: {error}"
        except Exception as error:   # anything else a hostile file may provoke: recompute (it is only a cache)
            _LOG.warning("cached domain %s failed verification: unexpected %s: %s; recomputing the domain",
                         path, type(error).__name__, error)
            origin = f"recomputed: cache entry {path} failed verification: {type(error).__name__}: {error}"
        else:
            _touch(path)
            if domain.index_origin != "loaded":
                _save_quietly(domain, path)
            return _require_radius(domain, params, min_radius)
    domain = compute_domain(params, kind, omega0, min_tension=min_tension, settings=settings, cancelled=cancelled,
                            time_budget_s=time_budget_s, min_radius=min_radius)
    domain.origin = origin
    _check_cancelled(cancelled, "storing the domain")
    folder.mkdir(parents=True, exist_ok=True)
    domain.save(path)
    if max_entries is not None:
        evict_least_recently_used(folder, max_entries, keep=path)
    return domain


def evict_least_recently_used(cache_dir, max_entries: int, *, keep: Path | None = None) -> list[Path]:
    """Delete the least recently used cache entries (``<sha256>.npz``, oldest mtime first) until at most
    ``max_entries`` remain; ``keep`` (the entry just stored) and files that are not entries are never
    deleted, an entry deleted concurrently is skipped.  Returns the deleted paths."""
    entries = []
    for p in Path(cache_dir).iterdir():
        if _ENTRY_NAME.fullmatch(p.name) and (keep is None or p.name != Path(keep).name):
            try:
                entries.append((p.stat().st_mtime_ns, p.name, p))
            except FileNotFoundError:
                continue
    entries.sort()
    deleted = []
    room = max(int(max_entries), 0) - (keep is not None)
    for _, _, p in entries[:max(len(entries) - room, 0)]:
        try:
            p.unlink()
            deleted.append(p)
        except FileNotFoundError:
            continue
    return deleted


def _touch(path: Path) -> None:
    """Mark a cache entry as just used (its mtime is the LRU key); a read-only cache is left alone."""
    try:
        os.utime(path)
    except OSError:
        pass


def _save_quietly(dom: StabilityDomain, path: Path) -> None:
    """Rewrite a cache entry in the current format; a read-only cache stays usable, only slower to load."""
    try:
        dom.save(path)
        _LOG.info("cached domain %s rewritten with its margin index", path)
    except OSError as error:
        _LOG.warning("cannot rewrite cached domain %s (%s); the next load rebuilds its index again", path, error)
