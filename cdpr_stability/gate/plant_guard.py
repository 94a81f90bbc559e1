"""The plant's own check of the reference it is sent (defence in depth behind the monitor's gate).

A reference message is followed only if
  (a) the monitor node of the plant's namespace is the one and only publisher of ``reference``, and
  (b) it lies inside the latest usable domain that monitor published for the configuration the plant
      runs now:  margin(q_r) >= 0 on that domain's boundary, with the monitor's own margin code
      (:class:`~cdpr_stability.domain.MarginIndex`).
Anything else is not followed and the last good reference stays in force; the verdict says why.  A
reference whose publisher is not identified yet (discovery lag) or whose domain has not arrived yet is
*pending*: judged again when the graph or the domain changes, never followed before.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..domain import MarginIndex
from .integrity import PublisherRule

#: A domain message with more vertices than this is refused (bounded memory and index build time).
MAX_DOMAIN_VERTICES = 200_000


class ReferenceStatus(enum.IntEnum):
    """Values equal the PlantState.REFERENCE_* constants."""

    FOLLOWED = 0
    PENDING = 1
    IGNORED_PUBLISHER = 2
    IGNORED_OUTSIDE = 3
    IGNORED_NOT_FINITE = 4


@dataclass(frozen=True)
class GuardDomain:
    """A monitor's usable domain as the plant holds it: for which configuration, and its margin index."""

    config_hash: str
    domain_id: str
    index: MarginIndex

    @classmethod
    def build(cls, config_hash: str, domain_id: str, vertices: np.ndarray, kinds: Sequence[int]) -> "GuardDomain":
        """Index of the closed boundary polyline ``vertices`` (N, 2); raises ValueError on an unusable one."""
        V = np.asarray(vertices, dtype=float)
        if V.ndim != 2 or V.shape[1] != 2 or not 3 <= len(V) <= MAX_DOMAIN_VERTICES or len(kinds) != len(V):
            raise ValueError(f"a domain boundary needs 3..{MAX_DOMAIN_VERTICES} vertices with one kind each, "
                             f"got {V.shape} vertices and {len(kinds)} kinds")
        if not np.all(np.isfinite(V)):
            raise ValueError("the domain boundary has non-finite vertices")
        return cls(config_hash, domain_id, MarginIndex(V, np.asarray(kinds, dtype=np.int64)))


@dataclass(frozen=True)
class Judgement:
    status: ReferenceStatus
    text: str

    @property
    def follow(self) -> bool:
        return self.status is ReferenceStatus.FOLLOWED

    @property
    def pending(self) -> bool:
        return self.status is ReferenceStatus.PENDING


class PlantReferenceGuard:
    """Judges reference messages for a plant: ``judge(x, y, publishers, config_hash)``."""

    def __init__(self, monitor: str) -> None:
        self.rule = PublisherRule("reference", monitor)
        self.domain_rule = PublisherRule("domain", monitor)
        self.domain: GuardDomain | None = None

    def domain_source(self, publishers: Sequence[str]) -> str | None:
        """Whether a domain message may be indexed, given the publishers of ``domain``: '' yes, None not yet
        (its publisher is not identified yet: judge it again), else why it is ignored."""
        violation = self.domain_rule.violation(publishers)
        if violation and self.domain_rule.only_unidentified(publishers):
            return None
        return violation

    def judge(self, x: float, y: float, publishers: Sequence[str], config_hash: str) -> Judgement:
        """The fate of the reference (x, y) given the publishers of ``reference`` (fully qualified node
        names, one per writer) and the configuration hash the plant runs now."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return Judgement(ReferenceStatus.IGNORED_NOT_FINITE, f"ignored a non-finite reference ({x}, {y})")
        violation = self.rule.violation(publishers)
        if violation:
            if self.rule.only_unidentified(publishers):
                return Judgement(ReferenceStatus.PENDING, f"pending: {violation}")
            return Judgement(ReferenceStatus.IGNORED_PUBLISHER, f"ignored ({x:.4f}, {y:.4f}): {violation}")
        if not publishers:
            # the writer left between sending and our check: its sample cannot be attributed any more
            return Judgement(ReferenceStatus.IGNORED_PUBLISHER,
                             f"ignored ({x:.4f}, {y:.4f}): its publisher left before it could be identified")
        domain = self.domain
        if domain is None or domain.config_hash != config_hash:
            return Judgement(ReferenceStatus.PENDING,
                             f"pending: no domain from {self.rule.owner} for configuration {config_hash} yet")
        try:
            margin = float(domain.index.query_point(x, y)[0])
        except (ArithmeticError, ValueError):   # e.g. |q| ~ 1e308: far outside in any case
            margin = -math.inf
        if not margin >= 0.0:
            return Judgement(ReferenceStatus.IGNORED_OUTSIDE,
                             f"ignored ({x:.4f}, {y:.4f}): {-margin:.4f} m outside domain {domain.domain_id[:12]}")
        return Judgement(ReferenceStatus.FOLLOWED,
                         f"following ({x:.4f}, {y:.4f}), margin {margin:.4f} m in domain {domain.domain_id[:12]}")
