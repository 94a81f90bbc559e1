"""CDPR stability domain: rays, stability boundary (fold/Hopf curve continuation), tension and workspace
feasibility, usable domain, interior certification, margin, cached artefact (layer above ``model`` and
``continuation``; no ROS here).

Monitor API: ``load_or_compute(params, kind, omega0, *, min_tension=0.0, settings=None, cache_dir=None,
max_entries=64, cancelled=None)`` → :class:`StabilityDomain` with ``domain_id``, ``margin(q_refs)``,
``margin_at(x, y)``, ``classify(q_ref)`` (O(log N), precomputed), ``polylines``, ``area``, ``certification``,
``parameters_flat()``, ``origin`` / ``verification`` / ``index_origin`` (how it was obtained, for the log);
raises :class:`DomainComputationCancelled` when ``cancelled()`` turns True between stages.  A cache entry
is verified against the request before use (:mod:`.verify`, :class:`CacheVerificationError`).
"""

import importlib

#: submodule -> the names it gives the package (imported on first use, PEP 562: importing
#: ``cdpr_stability.domain.kinds`` alone -- the gate, the scenario player -- loads no scipy)
_EXPORTS = {
    "artifact": ("DEFAULT_SETTINGS", "DomainComputationCancelled", "StabilityDomain", "canonical_inputs",
                 "compute_domain", "default_cache_dir", "domain_hash", "evict_least_recently_used",
                 "load_or_compute"),
    "boundary": ("BoundaryError", "Codim2Point", "StabilityBoundary", "compute_stability_boundary",
                 "polyline_radial", "ray_crossings"),
    "certify": ("Certification", "certify_interior", "certify_pointwise", "connected_equilibria"),
    "criticality": ("HopfArc", "hopf_arcs"),
    "cycles": ("NoHopfOnRayError", "RayCycle", "RayCycles", "ray_cycles"),
    "feasibility": ("RadialScan", "scan_feasibility"),
    "kinds": ("BoundaryKind",),
    "margin": ("MarginIndex", "RejectionReasons", "scan_rejection_radii"),
    "problems": ("EngineCurve", "ray_problem"),
    "rays": ("RayBranch", "RayCrossing", "continue_ray", "ray_oracle"),
    "usable": ("NonStarShapedDomainError", "UsableDomain", "compute_usable", "polygon_area", "solve_corner"),
    "verify": ("CacheVerificationError", "SpotCheck", "spot_check"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = [
    "BoundaryKind", "StabilityDomain", "load_or_compute", "compute_domain", "domain_hash", "canonical_inputs",
    "default_cache_dir", "DEFAULT_SETTINGS", "DomainComputationCancelled", "evict_least_recently_used",
    "CacheVerificationError", "SpotCheck", "spot_check",
    "RejectionReasons", "scan_rejection_radii",
    "StabilityBoundary", "Codim2Point", "compute_stability_boundary", "polyline_radial", "ray_crossings",
    "Certification", "certify_interior", "certify_pointwise", "connected_equilibria", "RadialScan", "scan_feasibility",
    "MarginIndex", "RayBranch", "RayCrossing", "continue_ray", "ray_oracle", "ray_problem", "EngineCurve",
    "UsableDomain", "compute_usable", "polygon_area", "NonStarShapedDomainError", "solve_corner", "BoundaryError",
    "HopfArc", "hopf_arcs", "NoHopfOnRayError", "RayCycle", "RayCycles", "ray_cycles",
]


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
