"""Reference gate policy on an analytic domain: a disc of radius 0.1 m (fold) cut by x <= 0.08 (tension)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_stability.gate import GatePolicy, Reason, ReferenceGate

FOLD, TENSION = 1, 4


class DiscDomain:
    """Usable set {|q| <= radius} ∩ {x <= cut} (0.1 m, 0.08 m); exact signed distance to its boundary."""

    domain_id = "disc"
    radius, cut = 0.1, 0.08

    def margin(self, q_refs):
        q = np.atleast_2d(q_refs)
        r = np.hypot(q[:, 0], q[:, 1])
        to_circle = self.radius - r
        to_line = self.cut - q[:, 0]
        circle_point = q / np.where(r > 0, r, 1.0)[:, None] * self.radius
        line_point = np.column_stack([np.full(len(q), self.cut), q[:, 1]])
        use_line = to_line < to_circle
        distance = np.where(use_line, to_line, to_circle)
        kinds = np.where(use_line, TENSION, FOLD)
        nearest = np.where(use_line[:, None], line_point, circle_point)
        return distance, kinds, nearest

    def classify(self, q_ref):
        x, y = q_ref
        if x > 0.08:
            return False, "tension_infeasible"
        if abs(x) > 0.5 or abs(y) > 0.5:
            return False, "outside_workspace"
        return bool(np.hypot(x, y) < 0.1), "inside" if np.hypot(x, y) < 0.1 else "outside_stable:fold"


def gate(**policy) -> ReferenceGate:
    g = ReferenceGate(GatePolicy(**policy))
    g.set_domain(DiscDomain())
    return g


def test_inside_request_is_accepted_and_applied():
    g = gate(safety_margin=0.01)
    decision = g.submit(0.03, 0.02, "cdpr_base", 0.0)
    assert decision.accepted and decision.reason is Reason.ACCEPTED
    assert decision.margin == pytest.approx(min(0.1 - math.hypot(0.03, 0.02), 0.08 - 0.03))
    assert g.reference_in_force == (0.03, 0.02)


@pytest.mark.parametrize(
    "x, y, frame, age, reason",
    [
        (math.nan, 0.0, "cdpr_base", 0.0, Reason.NOT_FINITE),
        (0.0, math.inf, "cdpr_base", 0.0, Reason.NOT_FINITE),
        (0.01, 0.0, "world", 0.0, Reason.WRONG_FRAME),
        (0.01, 0.0, "", 0.0, Reason.WRONG_FRAME),
        (0.01, 0.0, "cdpr_base", 5.0, Reason.STALE_STAMP),
        (0.01, 0.0, "cdpr_base", -5.0, Reason.STALE_STAMP),
        (0.0, 0.2, "cdpr_base", 0.0, Reason.OUTSIDE_STABLE_DOMAIN),
        (0.09, 0.0, "cdpr_base", 0.0, Reason.TENSION_INFEASIBLE),
        (0.0, 0.7, "cdpr_base", 0.0, Reason.OUTSIDE_WORKSPACE),
        (0.0, 0.095, "cdpr_base", 0.0, Reason.BELOW_SAFETY_MARGIN),
    ],
)
def test_each_rejection_reason_keeps_the_last_accepted_reference(x, y, frame, age, reason):
    g = gate(safety_margin=0.01, max_age_s=1.0)
    assert g.submit(0.02, 0.0, "cdpr_base", 0.0).accepted
    decision = g.submit(x, y, frame, age)
    assert not decision.accepted
    assert decision.reason is reason, decision.text
    assert decision.text
    assert g.reference_in_force == (0.02, 0.0)
    assert decision.reference_in_force == (0.02, 0.0)


def test_no_domain_rejects_everything():
    g = ReferenceGate(GatePolicy())
    decision = g.submit(0.0, 0.0, "cdpr_base", 0.0)
    assert decision.reason is Reason.DOMAIN_NOT_READY and not decision.accepted


def test_evaluate_does_not_apply():
    g = gate()
    assert g.evaluate(0.03, 0.0, "cdpr_base", 0.0).accepted
    assert g.reference_in_force == (0.0, 0.0)


def test_boundary_kind_of_the_rejection():
    g = gate()
    assert g.evaluate(0.0, -0.3, "cdpr_base", 0.0).boundary_kind == FOLD
    assert g.evaluate(0.09, 0.01, "cdpr_base", 0.0).boundary_kind == TENSION


@pytest.mark.parametrize("request_point", [(0.0, 0.3), (0.2, 0.0), (0.085, 0.02), (-0.07, -0.07)])
def test_clamp_moves_to_a_safe_point_near_the_boundary(request_point):
    g = gate(safety_margin=0.01, clamp=True)
    decision = g.submit(*request_point, "cdpr_base", 0.0)
    assert decision.clamped and not decision.accepted
    safe = np.array(decision.reference_in_force)
    distance = DiscDomain().margin(safe[None])[0][0]
    assert 0.01 <= distance <= 0.0125, distance
    assert g.reference_in_force == decision.reference_in_force


def test_clamp_never_applies_a_non_finite_request():
    g = gate(clamp=True)
    decision = g.submit(math.nan, 0.0, "cdpr_base", 0.0)
    assert not decision.clamped and g.reference_in_force == (0.0, 0.0)


@pytest.mark.parametrize("field, value", [("safety_margin", -0.1), ("safety_margin", math.nan), ("max_age_s", -1.0)])
def test_bad_policy_is_refused(field, value):
    with pytest.raises(ValueError, match=field):
        GatePolicy(**{field: value})


class ShrunkDisc(DiscDomain):
    """The disc domain after a change: radius 0.05 m (fold), the tension cut moved to x <= 0.03."""

    domain_id = "shrunk"
    radius, cut = 0.05, 0.03


def test_recheck_keeps_a_reference_that_is_still_safe():
    g = gate(safety_margin=0.01)
    assert g.submit(0.01, 0.0, "cdpr_base", 0.0).accepted
    g.set_domain(ShrunkDisc())
    assert g.recheck() is None
    assert g.reference_in_force == (0.01, 0.0)


@pytest.mark.parametrize("fallback", ["nearest_safe", "centre"])
def test_recheck_replaces_a_reference_the_new_domain_no_longer_admits(fallback):
    g = gate(safety_margin=0.01, fallback=fallback)
    assert g.submit(0.06, 0.0, "cdpr_base", 0.0).accepted
    g.set_domain(ShrunkDisc())
    decision = g.recheck()
    assert decision is not None and decision.reason is Reason.DOMAIN_CHANGED and decision.clamped
    assert decision.margin == pytest.approx(0.03 - 0.06)
    assert g.reference_in_force == decision.reference_in_force
    x, y = g.reference_in_force
    if fallback == "centre":
        assert (x, y) == (0.0, 0.0)
    else:
        # the safe point nearest to (0.06, 0) toward the centre: margin exactly the safety margin (x = 0.02)
        assert y == 0.0 and x == pytest.approx(0.02, abs=1e-9)
    margin = ShrunkDisc().margin(np.array([[x, y]]))[0][0]
    assert margin >= 0.01


def test_recheck_without_a_domain_keeps_the_reference():
    g = gate(safety_margin=0.01)
    assert g.submit(0.06, 0.0, "cdpr_base", 0.0).accepted
    g.set_domain(None)
    assert g.recheck() is None and g.reference_in_force == (0.06, 0.0)


def test_unknown_fallback_is_refused():
    with pytest.raises(ValueError, match="fallback"):
        GatePolicy(fallback="stay")


def test_an_integrity_fault_refuses_every_request_and_keeps_the_reference():
    g = gate(safety_margin=0.01)
    assert g.submit(0.02, 0.0, "cdpr_base", 0.0).accepted
    g.fault = "2 publishers on configuration"
    decision = g.submit(0.03, 0.0, "cdpr_base", 0.0)
    assert not decision.accepted and decision.reason is Reason.INTEGRITY_FAULT
    assert "2 publishers" in decision.text and g.reference_in_force == (0.02, 0.0)
    g.fault = ""
    assert g.submit(0.03, 0.0, "cdpr_base", 0.0).accepted


def test_a_stale_request_is_refused_but_measured():
    g = gate(safety_margin=0.01, max_age_s=1.0)
    decision = g.evaluate(0.03, 0.0, "cdpr_base", 5.0)
    assert decision.reason is Reason.STALE_STAMP and "5.000 s old" in decision.text
    assert decision.margin == pytest.approx(0.05) and decision.boundary_kind == TENSION
    assert "in the future" in g.evaluate(0.03, 0.0, "cdpr_base", -5.0).text


def test_a_zero_stamp_is_named_and_a_dry_run_ignores_the_stamp():
    g = gate(safety_margin=0.01, max_age_s=1.0)
    zero = g.evaluate(0.03, 0.0, "cdpr_base", None)
    assert zero.reason is Reason.STALE_STAMP and zero.text.startswith("zero stamp")
    assert g.stamp_problem(None).startswith("zero stamp") and g.stamp_problem(0.5) == ""
    dry = g.evaluate(0.03, 0.0, "cdpr_base", None, check_stamp=False)
    assert dry.accepted and g.reference_in_force == (0.0, 0.0)
    assert gate(max_age_s=0.0).stamp_problem(None) == ""     # the check disabled
