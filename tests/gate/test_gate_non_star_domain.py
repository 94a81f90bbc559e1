"""The reference gate on a usable domain that is not star-shaped about the centre (issue 18).

Domain: the square [−0.1, 0.1]² minus a slot x ∈ [0.03, 0.04], y ≥ −0.03 cut from the top edge, as a
MarginIndex (general simple-polygon path).  The ray from the centre along +x crosses the slot and enters
the domain again beyond it, so a radial inside test cannot tell the slot from what lies past it.  The
expected margins are analytic: distance to the nearest of the square's edges and the slot's walls."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.domain import MarginIndex
from cdpr_stability.gate import GatePolicy, Reason, ReferenceGate

FOLD = 1
SLOT = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [0.04, 0.1], [0.04, -0.03], [0.03, -0.03],
                 [0.03, 0.1], [-0.1, 0.1]])


class SlotDomain:
    """A DomainView over a MarginIndex, as StabilityDomain offers it: margin, margin_at, classify."""

    domain_id = "slot"

    def __init__(self) -> None:
        self.index = MarginIndex(SLOT, np.full(len(SLOT), FOLD, np.int64))

    def margin(self, q_refs):
        return self.index.query(q_refs)

    def margin_at(self, x, y):
        d, kind, nx, ny = self.index.query_point(x, y)
        return d, kind, (nx, ny)

    def classify(self, q_ref):
        x, y = np.asarray(q_ref, dtype=float).reshape(2).tolist()
        return (True, "inside") if self.index.inside_point(x, y) else (False, "outside_stable:fold")


@pytest.fixture
def gate() -> ReferenceGate:
    g = ReferenceGate(GatePolicy(safety_margin=0.01))
    g.set_domain(SlotDomain())
    return g


def test_the_domain_is_not_star_shaped():
    assert not SlotDomain().index.star_shaped


@pytest.mark.parametrize("x, y, margin", [(0.035, 0.0, -0.005), (0.035, 0.06, -0.005), (0.0349, -0.02, -0.0049)])
def test_a_point_in_the_notch_is_refused(gate, x, y, margin):
    assert gate.submit(0.0, 0.0, "cdpr_base", 0.0).accepted
    decision = gate.submit(x, y, "cdpr_base", 0.0)
    assert not decision.accepted and decision.reason is Reason.OUTSIDE_STABLE_DOMAIN, decision.text
    assert decision.margin == pytest.approx(margin, abs=1e-15)
    assert gate.reference_in_force == (0.0, 0.0)


@pytest.mark.parametrize("x, y, margin", [(0.07, 0.0, 0.03), (0.07, 0.05, 0.03), (0.065, -0.02, 0.025)])
def test_a_point_beyond_the_notch_is_accepted(gate, x, y, margin):
    decision = gate.submit(x, y, "cdpr_base", 0.0)
    assert decision.accepted and decision.reason is Reason.ACCEPTED, decision.text
    assert decision.margin == pytest.approx(margin, abs=1e-15)
    assert gate.reference_in_force == (x, y)


def test_near_the_slot_bottom_below_the_safety_margin(gate):
    """Below the slot's end (y = −0.03), 0.005 m under it: inside but closer than the safety margin."""
    decision = gate.submit(0.035, -0.035, "cdpr_base", 0.0)
    assert not decision.accepted and decision.reason is Reason.BELOW_SAFETY_MARGIN, decision.text
    assert decision.margin == pytest.approx(0.005, abs=1e-15)


def test_clamp_from_the_notch_lands_on_a_safe_point(gate):
    g = ReferenceGate(GatePolicy(safety_margin=0.01, clamp=True))
    g.set_domain(SlotDomain())
    decision = g.submit(0.035, 0.0, "cdpr_base", 0.0)
    assert decision.clamped and not decision.accepted
    x, y = decision.reference_in_force
    assert g.domain.margin_at(x, y)[0] >= 0.01
