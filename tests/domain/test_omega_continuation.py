"""(ω0, r) continuation of the first instability along fixed directions, against the ray oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind, ray_oracle
from cdpr_stability.domain.omega_continuation import CurveEnd, continue_omega_ray, paper_claim_verdict
from cdpr_stability.model import CDPRParams, ClosedLoop

P = CDPRParams()


@pytest.fixture(scope="module")
def pid_curves():
    return {deg: continue_omega_ray(P, "pid", math.radians(deg)) for deg in (0.0, 90.0)}


@pytest.mark.parametrize("omega0", [0.2, 0.33, 0.5, 0.61])
def test_pid_hopf_curve_agrees_with_oracle(pid_curves, omega0):
    cur = pid_curves[0.0]
    assert cur.curve_kind == "hopf" and cur.omega0[0] == pytest.approx(0.2) and cur.omega0[-1] == pytest.approx(0.65)
    o = ray_oracle(ClosedLoop(P, "pid", omega0), 0.0, tol=1e-12)
    assert o.kind is BoundaryKind.HOPF
    assert abs(cur.r_at(omega0) - o.r) < 1e-6


def test_pid_codim2_points_and_verdict(pid_curves):
    assert pid_curves[0.0].codim2 == []
    gh = pid_curves[90.0].codim2
    assert [c.kind for c in gh] == ["GH"]           # Bautin point on the +y ray
    c = gh[0]
    assert 0.50 < c.omega0 < 0.54 and c.q_ref == pytest.approx([0.0, c.r], abs=1e-9)
    # l1 changes sign there: subcritical below (the paper's ω0 = 0.5), supercritical above
    from cdpr_stability.domain import continue_ray
    l1 = [continue_ray(ClosedLoop(P, "pid", w), math.pi / 2, r_max=0.2).first_loss.data["l1"]
          for w in (c.omega0 - 0.02, c.omega0 + 0.02)]
    assert l1[0] > 0 > l1[1]
    v = paper_claim_verdict(list(pid_curves.values()))
    assert v["claim"] == "HH" and not v["confirmed"]
    for low in v["low_end"]:
        assert low["r"] > 0.015 and low["second_pair_max_real_over_omega0"] < -0.5   # far from a second ±iω pair


def test_pd_fold_and_branch_point_curves():
    fold = continue_omega_ray(P, "pd", 0.0)
    bp = continue_omega_ray(P, "pd", math.pi / 2)
    assert fold.curve_kind == "fold" and bp.curve_kind == "branch_point"
    # the fold over the whole range; the line of pitchforks (resumed on the mirror line where the engine
    # stopped) around the study ω0 at least, its ends typed where it stops short (the stop depends on the
    # last bits of the model: omega_boundary then goes on with the ray oracle)
    assert fold.omega0[0] == pytest.approx(0.1) and fold.omega0[-1] == pytest.approx(1.0)
    assert bp.omega0[0] < 0.8 < bp.omega0[-1]
    for end in bp.ends:
        assert end.reason is CurveEnd.OMEGA0_BOUND or end.detail
    np.testing.assert_allclose(bp.states[:, 0], 0.0, atol=1e-3)      # on the +y ray's mirror line
    for cur, phi in ((fold, 0.0), (bp, math.pi / 2)):
        for w in (0.15, 0.9):
            if not cur.omega0[0] <= w <= cur.omega0[-1]:
                continue
            o = ray_oracle(ClosedLoop(P, "pd", w), phi, tol=1e-12)
            assert abs(cur.r_at(w) - o.r) < 1e-6
    assert fold.codim2 == [] and bp.codim2 == []
    v = paper_claim_verdict([fold, bp])
    assert v["claim"] == "CP" and not v["confirmed"]
    low = fold.low_end()
    assert low["omega0"] == pytest.approx(0.1) and abs(low["fold_coefficient_a"]) > 1   # a nondegenerate fold
    assert 1.9 < low["power_law"]["k"] < 2.1                                            # r* ∝ ω0²
