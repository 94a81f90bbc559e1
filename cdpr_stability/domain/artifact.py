"""StabilityDomain artefact: parameters, content hash, polylines + kinds, special points, certification;
save/load (npz arrays + embedded JSON + the margin index's cell arrays) and a hash-keyed cache
(:func:`load_or_compute`).

A cache hit is a file read: the margin index is restored from its stored arrays (sealed by the polyline's
fingerprint and the arrays' digest, see :meth:`.margin.MarginIndex.from_state`) instead of being rebuilt.
An entry without a usable index (older format, tampered arrays) keeps its domain, rebuilds the index and
is rewritten; an unreadable entry is recomputed.  Both are logged (logger ``cdpr_stability.domain``)."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import cdpr_stability

from ..model import CDPRParams, ClosedLoop, ControllerKind
from .boundary import compute_stability_boundary
from .certify import Certification, certify_interior
from .kinds import ray_direction
from .margin import IndexStateError, MarginIndex, classify_outside
from .usable import compute_usable, polygon_area

DEFAULT_SETTINGS: dict[str, Any] = {"n_theta": 720, "boundary_step": None, "dr": 0.01, "certify_rays": 180,
                                    "certify_radial": 30, "certify_grid": 0.01, "detect_gh": True}

#: Counts calls of :func:`compute_domain` (lets tests prove a cache hit did not recompute).
COMPUTE_CALLS = {"n": 0}
#: npz key prefix of the margin index's state arrays.
_INDEX_KEY = "margin_index_"
_LOG = logging.getLogger(__name__)


def canonical_inputs(params: CDPRParams, kind, omega0: float, min_tension: float, settings: dict) -> dict:
    return {"params": params.to_dict(), "controller": ControllerKind(kind).value, "omega0": float(omega0),
            "min_tension": float(min_tension), "settings": dict(sorted(settings.items())),
            "code_version": cdpr_stability.__version__}


def domain_hash(inputs: dict) -> str:
    """sha256 of the canonical JSON (sorted keys, repr floats) of all inputs."""
    return hashlib.sha256(json.dumps(inputs, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@dataclass
class StabilityDomain:
    """The usable domain of one (params, controller, ω0, Γ_min, settings)."""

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
        """(signed distance [m], BoundaryKind codes, nearest boundary points) for references (M, 2)."""
        return self.index.query(q_refs)

    def margin_at(self, x: float, y: float) -> tuple[float, int, tuple[float, float]]:
        """:meth:`margin` of the single reference (x, y) as Python scalars (same values, no arrays)."""
        d, kind, nx, ny = self.index.query_point(x, y)
        return d, kind, (nx, ny)

    def classify(self, q_ref) -> tuple[bool, str]:
        """(inside usable?, reason).  Outside U the reason has the precedence
        ``outside_workspace`` (the equilibrium position is outside the winder triangle) >
        ``tension_infeasible`` > ``outside_stable:<kind>``, decided along the ray of q_ref by following the
        equilibrium connected to the centre (see :func:`.margin.classify_outside`)."""
        q = np.asarray(q_ref, dtype=float).reshape(2)
        if not np.all(np.isfinite(q)):
            return False, "outside_workspace"
        if bool(self.index.inside(q[None])[0]):
            return True, "inside"
        th = float(np.arctan2(q[1], q[0]))
        i = int(np.argmin(np.abs((self.theta - th + np.pi) % (2 * np.pi) - np.pi)))
        dr = min(0.004, 0.02 * float(np.max(self.r)))
        return False, classify_outside(self.closed_loop(), q, self.gamma_min, int(self.stable_kinds[i]), dr=dr)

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
    _ARRAYS = ("theta", "r", "kinds", "r_stable", "r_tension", "r_workspace", "stable_kinds", "stable_q_ref",
               "stable_q_eq", "stable_vertex_kinds")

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
    def load(cls, path) -> "StabilityDomain":
        """Read a :meth:`save` file.  The stored margin index is used if it checks out (same polyline, intact,
        consistent); otherwise it is rebuilt, ``index_origin`` says why and a warning is logged.  Raises if the
        domain itself cannot be read."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in cls._ARRAYS}
            state = {k[len(_INDEX_KEY):]: z[k] for k in z.files if k.startswith(_INDEX_KEY)}
        fields_ = dict(inputs=meta["inputs"], domain_id=meta["domain_id"], special_points=meta["special_points"],
                       certification=Certification.from_dict(meta["certification"]), info=meta.get("info", {}),
                       **arrays)
        why = "the file has no margin index (older cache format)"
        if state:
            vertices = arrays["r"][:, None] * ray_direction(arrays["theta"])
            try:
                return cls(**fields_, index=MarginIndex.from_state(vertices, arrays["kinds"], state))
            except (IndexStateError, ValueError, TypeError, KeyError) as error:
                why = f"its margin index is unusable: {error}"
        t0 = time.perf_counter()
        dom = cls(**fields_)
        dom.index_origin = f"rebuilt: {why}"
        _LOG.warning("cached domain %s: %s; rebuilt the margin index in %.2f s", path, why, time.perf_counter() - t0)
        return dom


def compute_domain(params: CDPRParams, kind, omega0: float, *, min_tension: float = 0.0,
                   settings: dict | None = None) -> StabilityDomain:
    """Boundary (continuation) → usable radial function → certification → artefact."""
    COMPUTE_CALLS["n"] += 1
    st = dict(DEFAULT_SETTINGS, **(settings or {}))
    inputs = canonical_inputs(params, kind, omega0, min_tension, st)
    t0 = time.perf_counter()
    cl = ClosedLoop(params, kind, omega0)
    b = compute_stability_boundary(cl, step=st["boundary_step"], detect_gh=st["detect_gh"])
    t1 = time.perf_counter()
    u, _scan = compute_usable(cl, b, n_theta=st["n_theta"], gamma_min=min_tension * params.radius,  # N -> N m
                              dr=st["dr"])
    t2 = time.perf_counter()
    cert = certify_interior(cl, u.vertices, n_rays=st["certify_rays"], n_radial=st["certify_radial"],
                            grid_step=st["certify_grid"])
    t3 = time.perf_counter()
    sps = [c.to_dict() for c in b.codim2]
    info = {"boundary_curve": b.curve_kind, "boundary_closed": b.closed, "star_shaped": b.star_shaped,
            "n_boundary_vertices": len(b.z), "time_boundary_s": t1 - t0, "time_usable_s": t2 - t1,
            "time_certify_s": t3 - t2, "time_total_s": t3 - t0, "boundary_traced": b.info.get("traced"),
            "engine_points": b.info.get("engine_points"), "n_corners": int(len(u.corners))}
    return StabilityDomain(inputs, domain_hash(inputs), u.theta, u.r, u.kinds, u.r_stable, u.r_tension,
                           u.r_workspace, u.stable_kinds, b.q_ref, b.q_eq, b.kinds, sps, cert, info)


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cdpr_stability"


def load_or_compute(params: CDPRParams, kind, omega0: float, *, min_tension: float = 0.0,
                    settings: dict | None = None, cache_dir=None) -> StabilityDomain:
    """Load ``<cache_dir>/<domain_id>.npz`` if present, else compute and store it.

    An entry whose margin index had to be rebuilt is rewritten (the next load is a plain read again); an
    unreadable entry or one holding another domain is recomputed and overwritten, with a warning."""
    st = dict(DEFAULT_SETTINGS, **(settings or {}))
    did = domain_hash(canonical_inputs(params, kind, omega0, min_tension, st))
    cdir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cdir / f"{did}.npz"
    if path.exists():
        try:
            dom = StabilityDomain.load(path)
        except Exception as error:   # corrupt or truncated entry: recompute (it is only a cache)
            _LOG.warning("cached domain %s is unreadable (%s: %s); recomputing the domain",
                         path, type(error).__name__, error)
        else:
            if dom.domain_id == did:
                if dom.index_origin != "loaded":
                    _save_quietly(dom, path)
                return dom
            _LOG.warning("cached domain %s holds domain %s; recomputing the domain", path, dom.domain_id)
    dom = compute_domain(params, kind, omega0, min_tension=min_tension, settings=st)
    cdir.mkdir(parents=True, exist_ok=True)
    dom.save(path)
    return dom


def _save_quietly(dom: StabilityDomain, path: Path) -> None:
    """Rewrite a cache entry in the current format; a read-only cache stays usable, only slower to load."""
    try:
        dom.save(path)
        _LOG.info("cached domain %s rewritten with its margin index", path)
    except OSError as error:
        _LOG.warning("cannot rewrite cached domain %s (%s); the next load rebuilds its index again", path, error)
