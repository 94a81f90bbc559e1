"""Criticality of the PID Hopf boundary: arcs between GH points, classified by the sign of l1."""

import math

import numpy as np
import pytest

from cdpr_stability.domain.criticality import hopf_arcs
from cdpr_stability.domain.rays import continue_ray


@pytest.fixture(scope="module")
def gh_angles(domains):
    return [sp["data"]["phi"] for sp in domains["pid"].special_points if sp["kind"] == "GH"]


@pytest.fixture(scope="module")
def arcs(loops, gh_angles):
    return hopf_arcs(loops["pid"], gh_angles)


def _l1(cl, phi):
    ray = continue_ray(cl, phi, r_max=0.3)
    assert ray.first_loss is not None and ray.first_loss.kind.value == "H"
    return ray.first_loss.data["l1"]


def test_the_arcs_cover_the_circle_and_alternate(arcs, gh_angles):
    assert len(gh_angles) == 6 and len(arcs) == 6
    assert sum(a.phi_to - a.phi_from for a in arcs) == pytest.approx(2 * math.pi, abs=1e-12)
    kinds = [a.criticality for a in arcs]
    assert all(k != kinds[i - 1] for i, k in enumerate(kinds))           # l1 changes sign at every GH
    assert kinds.count("subcritical") == 3


def test_the_subcritical_arcs_are_the_three_symmetric_ones_nearest_the_centre(arcs):
    sub = [a for a in arcs if a.criticality == "subcritical"]
    sup = [a for a in arcs if a.criticality == "supercritical"]
    mids = sorted(math.degrees(a.phi_mid) % 360 for a in sub)
    assert mids == pytest.approx([90.0, 210.0, 330.0], abs=1e-9)         # D3 symmetry of the closed loop
    for group in (sub, sup):
        assert np.ptp([a.phi_to - a.phi_from for a in group]) < 1e-9
        assert np.ptp([a.l1 for a in group]) < 1e-6 * max(abs(a.l1) for a in group)
    assert max(a.r_mid for a in sub) < min(a.r_mid for a in sup)


def test_l1_changes_sign_across_each_gh_point(loops, gh_angles):
    """Independently of the arcs' middle rays: just before and just after each GH angle."""
    cl = loops["pid"]
    for phi in gh_angles:
        before, after = _l1(cl, phi - math.radians(1.0)), _l1(cl, phi + math.radians(1.0))
        assert before * after < 0, (math.degrees(phi), before, after)


def test_without_gh_points_one_arc_has_the_sign_of_the_zero_ray(loops):
    (arc,) = hopf_arcs(loops["pid"], [])
    assert arc.phi_to - arc.phi_from == pytest.approx(2 * math.pi)
    assert arc.l1 == pytest.approx(_l1(loops["pid"], 0.0), rel=1e-9) and arc.criticality == "supercritical"
