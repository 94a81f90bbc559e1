"""Issue 18: the boundary r*(ω0) along a ray goes through the change of its binding kind (a stability curve
→ the workspace limit), says why each piece ends, and agrees with an independent march written in the
tests (``Independent`` of test_domain_every_configuration: the model's scalar Newton continued from the
centre with warm starts and step halving, eigenvalues, winding torques, the triangle from the winders'
coordinates; no continuation, no domain code) to 2e-3 relative, on both sides of the switch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_domain_every_configuration import Independent

from cdpr_stability.domain import BoundaryKind
from cdpr_stability.domain.omega_boundary import omega_boundary
from cdpr_stability.domain.omega_continuation import CurveEnd, continue_omega_ray
from cdpr_stability.model import CDPRParams, ClosedLoop

P = CDPRParams()
#: Table I's triangle: A1 = (√3/2, 1/2), A2 = (−√3/2, 1/2), A3 = (0, −1): the +y ray leaves it on the edge
#: y = 1/2, the +x ray on the edge A1A3 at x = 1/√3
EXIT = {90.0: 0.5, 0.0: 1 / math.sqrt(3)}


def independent_r(controller: str, omega0: float, deg: float, gamma_min: float = 0.0) -> float:
    cl = ClosedLoop(P, controller, omega0)
    return Independent(cl, gamma_min).first_failure(math.radians(deg), 1.2)


def check_pieces_cover_the_range(ob, lo: float, hi: float) -> None:
    assert ob.pieces[0].omega0[0] == pytest.approx(lo) and ob.pieces[-1].omega0[-1] == pytest.approx(hi)
    for a, b, sw in zip(ob.pieces, ob.pieces[1:], ob.switches):
        # consecutive pieces meet at their switch, r* continuous there
        assert a.omega0[-1] == pytest.approx(sw.omega0, abs=1e-9) == b.omega0[0]
        assert a.r[-1] == pytest.approx(sw.r, rel=1e-3) and b.r[0] == pytest.approx(sw.r, rel=1e-3)
        assert (sw.before, sw.after) == (a.kind, b.kind)
        assert a.ends[1].reason is sw.reason
    for p in ob.pieces:
        assert np.all(np.diff(p.omega0) >= 0)


@pytest.fixture(scope="module")
def pd_plus_y():
    return omega_boundary(P, "pd", math.pi / 2, omega0_range=(0.5, 1.5))


def test_the_pd_line_of_pitchforks_that_stopped_at_0913_says_why_and_the_boundary_goes_on(pd_plus_y):
    """The +y curve of the PD (the one that stopped at ω0 = 0.913, step_too_small, unreported): its end is
    typed -- the workspace where its reference reaches the edge y = 1/2 (ω0 ≈ 0.97), or, where the engine's
    run drifts off the mirror line first (its stop depends on the last bits of the model), that engine
    stop, below the edge -- and the boundary r*(ω0) goes on to the edge and past it either way."""
    cur = continue_omega_ray(P, "pd", math.pi / 2)          # the paper's range, 0.1 to 1.0
    for end, bound in zip(cur.ends, (0.1, 1.0)):
        assert isinstance(end.reason, CurveEnd)
        if end.reason is CurveEnd.WORKSPACE:
            assert end.detail == "reference_edge" and 0.95 < end.omega0 < 0.99
            assert end.r == pytest.approx(EXIT[90.0], rel=1e-3)
        elif end.reason is CurveEnd.OMEGA0_BOUND:
            assert end.omega0 == pytest.approx(bound)
        else:                                                # an engine stop, said so, inside the triangle
            assert end.reason in (CurveEnd.STEP_TOO_SMALL, CurveEnd.MAX_POINTS, CurveEnd.ENGINE)
            assert end.r < EXIT[90.0] and end.detail
    assert cur.to_dict()["ends"]["high"]["reason"] == cur.ends[1].reason.value
    sw = pd_plus_y.switches[0]
    assert sw.reason is CurveEnd.WORKSPACE and sw.detail == "reference_edge" and 0.95 < sw.omega0 < 0.99


def test_pd_plus_y_branch_point_then_workspace_agrees_with_the_independent_march(pd_plus_y):
    ob = pd_plus_y
    check_pieces_cover_the_range(ob, 0.5, 1.5)
    assert [p.kind for p in ob.pieces] == [BoundaryKind.BRANCH_POINT, BoundaryKind.WORKSPACE]
    sw = ob.switches[0]
    assert sw.located in ("curve", "bisection")
    # exactly on the edge where a margin's zero on the curve locates it, within the bracket otherwise
    assert sw.r == pytest.approx(EXIT[90.0], rel=1e-9 if sw.located == "curve" else 2e-3)
    assert "branch point → workspace at ω0 = 0.9" in sw.text()
    # on both sides of the switch, r* from the independent march; the piece's own samples too
    bp = ob.pieces[0]
    for w in (0.6, float(bp.omega0[len(bp.omega0) // 2]), sw.omega0 - 0.02, sw.omega0 + 0.02, 1.4):
        r_ind = independent_r("pd", w, 90.0)
        assert abs(ob.r_at(w) - r_ind) <= 2e-3 * r_ind, (w, ob.r_at(w), r_ind)
    k = len(bp.omega0) // 2
    r_ind = independent_r("pd", float(bp.omega0[k]), 90.0)
    assert abs(bp.r[k] - r_ind) <= 2e-3 * r_ind
    # below the switch stability binds (r* < the edge), above it the edge
    assert independent_r("pd", sw.omega0 - 0.02, 90.0) < EXIT[90.0] * (1 - 1e-2)
    assert independent_r("pd", sw.omega0 + 0.02, 90.0) == pytest.approx(EXIT[90.0], rel=2e-3)


def test_pd_plus_x_fold_runs_into_a_winder_then_the_reference_reaches_the_edge():
    """PD 0°: the fold's equilibrium runs into the winder A1 at ω0 ≈ 1.13 (a workspace end: the model is
    singular there), then r* is the r where the branch reaches A1, then the reference's exit 1/√3."""
    ob = omega_boundary(P, "pd", 0.0, omega0_range=(0.6, 2.0))
    check_pieces_cover_the_range(ob, 0.6, 2.0)
    assert [p.kind for p in ob.pieces] == [BoundaryKind.FOLD, BoundaryKind.WORKSPACE]
    sw = ob.switches[0]
    assert sw.reason is CurveEnd.WORKSPACE and sw.detail == "winder" and 1.10 < sw.omega0 < 1.16
    assert ob.pieces[0].source == "continuation"
    assert ob.pieces[1].limits == ["winder", "reference_edge"]
    # the piece's own samples and r* between them, on both sides of the switch, against the march here
    fold, ws = ob.pieces
    for w in (fold.omega0[len(fold.omega0) // 2], fold.omega0[-2], ws.omega0[1], 1.2, 1.6):
        r_ind = independent_r("pd", float(w), 0.0)
        assert abs(ob.r_at(float(w)) - r_ind) <= 2e-3 * r_ind, (w, ob.r_at(float(w)), r_ind)
    assert ws.r[-1] == pytest.approx(EXIT[0.0], rel=1e-9)


def test_pid_hopf_curve_meets_the_edge_at_one_over_root_three():
    """PID: the equilibrium is the reference, so the Hopf curve on +x stops bounding exactly where r = 1/√3
    (the reference on the edge A1A3, where cable 2 also goes slack): workspace from there on."""
    ob = omega_boundary(P, "pid", 0.0, omega0_range=(0.6, 1.5), levels=7)
    check_pieces_cover_the_range(ob, 0.6, 1.5)
    assert [p.kind for p in ob.pieces] == [BoundaryKind.HOPF, BoundaryKind.WORKSPACE]
    sw = ob.switches[0]
    assert sw.reason is CurveEnd.WORKSPACE and sw.r == pytest.approx(EXIT[0.0], rel=1e-9)
    for w in (0.7, sw.omega0 - 0.01, sw.omega0 + 0.01):
        r_ind = independent_r("pid", w, 0.0)
        assert abs(ob.r_at(w) - r_ind) <= 2e-3 * r_ind, (w, ob.r_at(w), r_ind)
    d = ob.to_dict()
    assert d["kinds"] == ["hopf", "workspace"] and d["switches"][0]["from"] == "hopf"
    assert d["pieces"][0]["ends"]["high"]["reason"] == "workspace"


def test_a_tension_floor_binds_where_stability_does_not():
    """A cable floor of 0.5 N (the centre's tensions are C_moy/R = 1 N): r* is the tension limit at high
    ω0 (PID: the equilibrium is the reference, so that limit does not move with ω0)."""
    ob = omega_boundary(P, "pid", 0.0, omega0_range=(0.3, 1.2), min_tension=0.5, levels=7)
    check_pieces_cover_the_range(ob, 0.3, 1.2)
    kinds = [p.kind for p in ob.pieces]
    assert kinds[-1] is BoundaryKind.TENSION and BoundaryKind.HOPF in kinds
    tension = ob.pieces[-1]
    assert np.ptp(tension.r) <= 1e-6 * tension.r[0]
    gamma_min = 0.5 * P.radius
    for w in (0.35, float(tension.omega0[0]) + 0.02, 1.1):
        r_ind = independent_r("pid", w, 0.0, gamma_min)
        assert abs(ob.r_at(w) - r_ind) <= 2e-3 * r_ind, (w, ob.r_at(w), r_ind)
