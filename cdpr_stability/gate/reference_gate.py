"""Decide whether a requested reference q_r may be forwarded to the plant.

A request is accepted iff it is finite, in the workspace frame, fresh, the monitor has no integrity
fault, a domain matching the plant is ready, and its signed margin to the usable-domain boundary is
at least the safety margin:  margin(q_r) >= safety_margin.  Otherwise it is rejected with the first
failing reason and the reference in force is unchanged (or, in clamp mode, moved to the nearest safe
point).

When the domain or the policy changes, :meth:`ReferenceGate.recheck` judges the reference in force
again; one that is no longer safe is replaced by the fallback (:data:`FALLBACKS`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..domain.kinds import KIND_NAMES


class Reason(enum.IntEnum):
    """Values equal the ReferenceVerdict.REASON_* constants."""

    ACCEPTED = 0
    OUTSIDE_STABLE_DOMAIN = 1
    TENSION_INFEASIBLE = 2
    OUTSIDE_WORKSPACE = 3
    NOT_FINITE = 4
    WRONG_FRAME = 5
    STALE_STAMP = 6
    DOMAIN_NOT_READY = 7
    BELOW_SAFETY_MARGIN = 8
    DOMAIN_CHANGED = 9
    INTEGRITY_FAULT = 10


#: What replaces a reference in force that a new domain (or safety margin) no longer admits:
#: ``nearest_safe``: the point nearest to it on the segment from it to the centre with
#: margin >= safety margin (bisection; the centre itself if even that is not safe);
#: ``centre``: the centre, the design point of the controller.
FALLBACKS = ("nearest_safe", "centre")

# BoundaryKind codes (cdpr_stability.domain / BoundaryKind.msg).
# StabilityDomain.classify reasons -> verdict reasons (anything "outside_stable:<kind>" is unstable).
_REASON_OF_CLASS = {"tension_infeasible": Reason.TENSION_INFEASIBLE, "outside_workspace": Reason.OUTSIDE_WORKSPACE}


def _metres(value: float) -> str:
    """A distance for a reason text: 0.0731, or 1.41e+308 / inf far away (never a 309-digit number)."""
    return f"{value:.4f}" if abs(value) < 1e4 else f"{value:.3g}"


class DomainView(Protocol):
    """What the gate needs of a StabilityDomain.

    A domain may also offer ``margin_at(x, y) -> (margin, kind, (nearest x, nearest y))``, the same values
    for one point as Python scalars; the gate then uses it (no array round trip per request)."""

    domain_id: str

    def margin(self, q_refs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def classify(self, q_ref: np.ndarray) -> tuple[bool, str]: ...


@dataclass(frozen=True)
class GatePolicy:
    safety_margin: float = 0.01  # m: accepted references are at least this far inside
    frame_id: str = "cdpr_base"
    max_age_s: float = 0.0  # s: older stamps are stale; 0 disables the check
    clamp: bool = False  # move a refused finite request to the nearest safe point instead
    fallback: str = "nearest_safe"  # one of FALLBACKS

    def __post_init__(self) -> None:
        if self.fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {', '.join(FALLBACKS)}, got {self.fallback!r}")
        if not (math.isfinite(self.safety_margin) and self.safety_margin >= 0.0):
            raise ValueError(f"safety_margin must be finite and >= 0, got {self.safety_margin!r}")
        if not (math.isfinite(self.max_age_s) and self.max_age_s >= 0.0):
            raise ValueError(f"max_age_s must be finite and >= 0, got {self.max_age_s!r}")


@dataclass(frozen=True)
class Decision:
    accepted: bool
    reason: Reason
    text: str
    margin: float  # m, signed margin of the request (NaN when not evaluated)
    boundary_kind: int  # BoundaryKind code of the nearest boundary
    nearest_point: tuple[float, float]
    reference_in_force: tuple[float, float]
    clamped: bool = False
    domain_id: str = ""


class ReferenceGate:
    """Holds the reference in force; ``evaluate`` decides, ``submit`` decides and applies."""

    def __init__(self, policy: GatePolicy, initial_reference: tuple[float, float] = (0.0, 0.0)) -> None:
        self.policy = policy
        self.reference_in_force = (float(initial_reference[0]), float(initial_reference[1]))
        self.domain = None
        #: Non-empty while the monitor cannot trust its inputs (rogue publisher, second monitor,
        #: contradicting configuration): every request is then refused with INTEGRITY_FAULT.
        self.fault = ""

    @property
    def domain(self) -> DomainView | None:
        return self._domain

    @domain.setter
    def domain(self, domain: DomainView | None) -> None:
        self._domain = domain
        self._margin_at = getattr(domain, "margin_at", None)   # resolved once per domain, not per request

    def set_domain(self, domain: DomainView | None) -> None:
        """None while no domain matching the plant is ready: every request is then refused."""
        self.domain = domain

    def submit(self, x: float, y: float, frame_id: str, age_s: float | None) -> Decision:
        decision = self.evaluate(x, y, frame_id, age_s)
        if decision.accepted or decision.clamped:
            self.reference_in_force = decision.reference_in_force
        return decision

    def stamp_problem(self, age_s: float | None) -> str:
        """'' if a request of this age [s] is fresh (or the check is disabled), else why not; None: zero stamp."""
        if self.policy.max_age_s <= 0.0:
            return ""
        if age_s is None:
            return "zero stamp (the request carries no time)"
        if not -self.policy.max_age_s <= age_s <= self.policy.max_age_s:
            when = f"{age_s:.3f} s old" if age_s >= 0 else f"{-age_s:.3f} s in the future"
            return f"stamp is {when} (allowed {self.policy.max_age_s} s)"
        return ""

    def evaluate(self, x: float, y: float, frame_id: str, age_s: float | None, *, check_stamp: bool = True
                 ) -> Decision:
        """The decision on a request, without changing the reference in force; ``age_s`` None is a zero
        stamp.  ``check_stamp`` False judges the point regardless of its stamp (a dry run's question)."""
        domain_id = self.domain.domain_id if self.domain is not None else ""
        if not (math.isfinite(x) and math.isfinite(y)):
            return self._refuse(Reason.NOT_FINITE, f"non-finite reference ({x}, {y})", domain_id)
        if frame_id != self.policy.frame_id:
            return self._refuse(Reason.WRONG_FRAME, f"frame '{frame_id}' is not '{self.policy.frame_id}'", domain_id)
        stale = self.stamp_problem(age_s) if check_stamp else ""
        if stale:
            # still measured: the requester learns where the point stands, only its stamp is refused
            if self.domain is not None and not self.fault:
                margin, kind, nearest = self._margin(x, y)
                return Decision(False, Reason.STALE_STAMP, stale, margin, kind, nearest, self.reference_in_force,
                                domain_id=domain_id)
            return self._refuse(Reason.STALE_STAMP, stale, domain_id)
        if self.fault:
            return self._refuse(Reason.INTEGRITY_FAULT, f"fail-safe: {self.fault}", domain_id)
        if self.domain is None:
            return self._refuse(Reason.DOMAIN_NOT_READY, "no stability domain for the plant's configuration yet",
                                domain_id)
        margin, kind, nearest = self._margin(x, y)
        if margin >= self.policy.safety_margin:
            return Decision(True, Reason.ACCEPTED, f"accepted, margin {margin:.4f} m", margin, kind, nearest,
                            (float(x), float(y)), domain_id=domain_id)
        if margin > 0.0:
            reason = Reason.BELOW_SAFETY_MARGIN
            text = (f"inside, but {margin:.4f} m from the {KIND_NAMES[kind]} boundary "
                    f"(safety margin {self.policy.safety_margin} m)")
        else:
            _, violated = self.domain.classify(np.array([x, y]))
            reason = _REASON_OF_CLASS.get(violated, Reason.OUTSIDE_STABLE_DOMAIN)
            text = (f"{violated.replace('_', ' ').replace(':', ': ')}; {_metres(-margin)} m outside the usable domain, "
                    f"nearest boundary: {KIND_NAMES[kind]}")
        if self.policy.clamp:
            safe = self._nearest_safe_point(np.array([x, y]), np.array(nearest))
            if safe is not None:
                return Decision(False, reason, text + "; clamped to the nearest safe point", margin, kind, nearest,
                                safe, clamped=True, domain_id=domain_id)
        return Decision(False, reason, text, margin, kind, nearest, self.reference_in_force, domain_id=domain_id)

    def recheck(self) -> Decision | None:
        """Judge the reference in force against the current domain and policy.

        None if it is still safe (margin >= safety margin) or no domain is ready (nothing to judge
        against: it stays).  Otherwise the fallback becomes the reference in force and the returned
        decision (reason DOMAIN_CHANGED, ``clamped``) says what replaced what and why."""
        if self.domain is None:
            return None
        old = self.reference_in_force
        margin, kind, nearest = self._margin(*old)
        if margin >= self.policy.safety_margin:
            return None
        new = self._fallback_point(np.array(old))
        self.reference_in_force = new
        text = (f"domain changed: the reference in force ({old[0]:.4f}, {old[1]:.4f}) has margin {margin:.4f} m "
                f"(< safety margin {self.policy.safety_margin} m); fallback {self.policy.fallback}: "
                f"({new[0]:.4f}, {new[1]:.4f})")
        return Decision(False, Reason.DOMAIN_CHANGED, text, margin, kind, nearest, new, clamped=True,
                        domain_id=self.domain.domain_id)

    def _fallback_point(self, unsafe: np.ndarray) -> tuple[float, float]:
        """The policy's fallback for the unsafe point ``unsafe`` (see :data:`FALLBACKS`)."""
        centre = np.zeros(2)
        if self.policy.fallback == "centre" or self._margin(0.0, 0.0)[0] < self.policy.safety_margin:
            return (0.0, 0.0)
        return self._safe_end(unsafe, centre, 50)

    def _safe_end(self, unsafe: np.ndarray, safe: np.ndarray, steps: int) -> tuple[float, float]:
        """Bisection on the segment [unsafe, safe] (margin(safe) >= safety margin > margin(unsafe)): the safe
        end of the last bracket, i.e. a point with margin >= safety margin within |safe − unsafe|/2^steps of
        the crossing nearest to ``unsafe``'s side."""
        lo, hi = unsafe, safe
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            if self._margin(*mid)[0] >= self.policy.safety_margin:
                hi = mid
            else:
                lo = mid
        return (float(hi[0]), float(hi[1]))

    def _margin(self, x: float, y: float) -> tuple[float, int, tuple[float, float]]:
        """(signed margin, boundary kind, nearest boundary point) of the request (x, y)."""
        if self._margin_at is not None:
            d, kind, (nx, ny) = self._margin_at(x, y)
            return float(d), int(kind), (float(nx), float(ny))
        distance, kinds, nearest = self.domain.margin(np.array([[x, y]]))
        return float(distance[0]), int(kinds[0]), (float(nearest[0, 0]), float(nearest[0, 1]))

    def _nearest_safe_point(self, request: np.ndarray, nearest: np.ndarray) -> tuple[float, float] | None:
        """The boundary's nearest point moved inward by the safety margin, q_s = p_b + s·n_in.

        The inward normal is taken toward the reference in force (known safe); bisection on
        the segment [q_s, reference in force] guarantees margin(q) >= safety margin.
        """
        target = self.policy.safety_margin * 1.05 + 1e-6
        inward = np.array(self.reference_in_force) - nearest
        norm = float(np.hypot(*inward))
        if norm == 0.0:
            return None
        candidate = nearest + inward / norm * min(target, norm)
        safe = np.array(self.reference_in_force)
        if self._margin(*candidate)[0] >= self.policy.safety_margin:
            return (float(candidate[0]), float(candidate[1]))
        if self._margin(*safe)[0] < self.policy.safety_margin:
            return None
        return self._safe_end(candidate, safe, 40)

    def _refuse(self, reason: Reason, text: str, domain_id: str) -> Decision:
        return Decision(False, reason, text, float("nan"), 0, (float("nan"), float("nan")), self.reference_in_force,
                        domain_id=domain_id)
