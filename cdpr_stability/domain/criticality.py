"""Criticality of a Hopf stability boundary: which arcs are supercritical, which subcritical.

On a Hopf curve the first Lyapunov coefficient l1 (MatCont's scale, ``Re c1`` with ``<q,q> = 1``:
:mod:`cdpr_stability.continuation.normal_forms`; only its sign is used here) changes sign
only at generalised-Hopf points (GH, l1 = 0).  Between two consecutive GH points (by polar angle of
q_r) its sign is therefore constant, and one evaluation per arc classifies it:

* l1 < 0, **supercritical**: just past the boundary a small stable oscillation of amplitude
  ~ sqrt(μ/|l1|) appears -- the loss of stability is soft;
* l1 > 0, **subcritical**: an unstable cycle surrounds the equilibrium *inside* the domain and
  shrinks onto it at the boundary, so the basin of attraction shrinks too; past the boundary the
  motion leaves the neighbourhood -- a hard loss of stability, where a larger safety margin is wise.

l1 at the middle of each arc comes from an independent continuation along that ray
(:func:`~.rays.continue_ray`, the located H point's ``l1``), not from the boundary's own vertices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..model import ClosedLoop
from .rays import continue_ray


def criticality_of(l1: float) -> str:
    """``'supercritical'`` (l1 < 0), ``'subcritical'`` (l1 > 0), ``'undetermined'`` (l1 not a number)."""
    if not math.isfinite(l1):
        return "undetermined"
    return "subcritical" if l1 > 0 else "supercritical"


@dataclass(frozen=True)
class HopfArc:
    """Angles (rad, ``phi_from < phi_to``, ``phi_to - phi_from <= 2π``) of an arc of the Hopf boundary
    between consecutive GH points, and l1 at the boundary's crossing of its middle ray."""

    phi_from: float
    phi_to: float
    phi_mid: float
    r_mid: float
    l1: float

    @property
    def criticality(self) -> str:
        """``'supercritical'`` (l1 < 0), ``'subcritical'`` (l1 > 0) or ``'undetermined'`` (no H on the middle ray)."""
        return criticality_of(self.l1)

    def to_dict(self) -> dict:
        return {"from_deg": math.degrees(self.phi_from), "to_deg": math.degrees(self.phi_to),
                "mid_deg": math.degrees(self.phi_mid), "r_mid": self.r_mid, "l1": self.l1,
                "criticality": self.criticality}


def hopf_arcs(cl: ClosedLoop, gh_angles: list[float], *, r_max: float = 0.6) -> list[HopfArc]:
    """The arcs of ``cl``'s Hopf stability boundary cut at the GH points at polar angles ``gh_angles``
    (rad, any order and range), each with l1 at its middle ray (one arc, the whole circle from φ = 0,
    when there is no GH point)."""
    cuts = sorted(math.remainder(a, 2 * math.pi) for a in gh_angles)
    if not cuts:
        spans = [(0.0, 2 * math.pi)]
    else:
        spans = [(a, b) for a, b in zip(cuts, cuts[1:])] + [(cuts[-1], cuts[0] + 2 * math.pi)]
    arcs = []
    for lo, hi in spans:
        mid = 0.5 * (lo + hi) if cuts else 0.0
        ray = continue_ray(cl, math.remainder(mid, 2 * math.pi), r_max=r_max)
        first = ray.first_loss
        hopf = first is not None and first.kind.value == "H"
        arcs.append(HopfArc(lo, hi, mid, float(ray.first_loss_r) if hopf else math.nan,
                            float(first.data.get("l1", math.nan)) if hopf else math.nan))
    return arcs
