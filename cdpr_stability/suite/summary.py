"""Tally of the monitor's verdicts for a scenario run, and its JSON summary (no rclpy)."""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cdpr_stability.domain.kinds import KIND_NAMES
from cdpr_stability.gate import Reason


def reason_name(code: int) -> str:
    try:
        return Reason(int(code)).name
    except ValueError:
        return f"REASON_{int(code)}"


def finite_or_none(value: float | None) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass
class VerdictTally:
    """Counts verdicts by reason and reports when the (accepted, reason) outcome changes."""

    requests: int = 0
    by_reason: Counter = field(default_factory=Counter)
    last_outcome: tuple[bool, int, bool] | None = None
    min_margin: float | None = None
    last_margin: dict[str, Any] | None = None
    final_position: tuple[float, float] | None = None
    final_reference: tuple[float, float] | None = None

    @property
    def verdicts(self) -> int:
        return sum(self.by_reason.values())

    @property
    def accepted(self) -> int:
        return self.by_reason.get(Reason.ACCEPTED.name, 0)

    def add_verdict(self, accepted: bool, reason: int, clamped: bool = False) -> bool:
        """Record one verdict; True if its outcome differs from the previous one."""
        self.by_reason[reason_name(reason)] += 1
        outcome = (bool(accepted), int(reason), bool(clamped))
        changed = outcome != self.last_outcome
        self.last_outcome = outcome
        return changed

    def add_margin(self, margin: float, inside: bool, kind: int, reference: tuple[float, float], domain_id: str) -> None:
        self.last_margin = {
            "margin": finite_or_none(margin),
            "inside": bool(inside),
            "nearest_kind": KIND_NAMES.get(int(kind), str(kind)),
            "reference": [float(reference[0]), float(reference[1])],
            "domain_id": domain_id,
        }
        if math.isfinite(margin) and domain_id:
            self.min_margin = margin if self.min_margin is None else min(self.min_margin, margin)

    def summary(self, **extra: Any) -> dict[str, Any]:
        out = {
            "requests_published": self.requests,
            "verdicts": self.verdicts,
            "accepted": self.accepted,
            "rejected": self.verdicts - self.accepted,
            "by_reason": dict(sorted(self.by_reason.items())),
            "last_margin": self.last_margin,
            "min_margin": finite_or_none(self.min_margin),
            "final_position": list(self.final_position) if self.final_position else None,
            "final_reference": list(self.final_reference) if self.final_reference else None,
        }
        out.update(extra)
        return out


def write_summary(path: str | Path, summary: dict[str, Any]) -> None:
    """Write the summary as strict JSON (non-finite numbers must already be None)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)
