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

from .artifact import (DEFAULT_SETTINGS, DomainComputationCancelled, StabilityDomain, canonical_inputs,
                       compute_domain, default_cache_dir, domain_hash, evict_least_recently_used, load_or_compute)
from .boundary import (BoundaryError, Codim2Point, StabilityBoundary, compute_stability_boundary, polyline_radial,
                       ray_crossings)
from .certify import Certification, certify_interior, certify_pointwise, connected_equilibria
from .criticality import HopfArc, hopf_arcs
from .cycles import NoHopfOnRayError, RayCycle, RayCycles, ray_cycles
from .feasibility import RadialScan, scan_feasibility
from .kinds import BoundaryKind
from .margin import MarginIndex, RejectionReasons, scan_rejection_radii
from .problems import EngineCurve, ray_problem
from .rays import RayBranch, RayCrossing, continue_ray, ray_oracle
from .usable import NonStarShapedDomainError, UsableDomain, compute_usable, polygon_area, solve_corner
from .verify import CacheVerificationError, SpotCheck, spot_check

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
