"""Condition 5 of the design-point check (model/design_point.py): a usable domain contains the disc of
r_min = MIN_RADIUS_FRACTION·L about the centre.  The plant refuses by it what the monitor could not serve.

Checked against an independent scan written here: along rays at other angles than the check's 32 (and on
the ray it reports), the equilibrium is continued from the centre on a uniform radial grid by a plain
Newton, judged by its eigenvalues, tensions and edge distances, and the first failure bisected; and against
geometry where the answer is analytic (a PID equilibrium is q = q_r, so it meets a triangle edge exactly at
the edge's distance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_stability.model import CDPRParams, ClosedLoop, distance_to_boundary
from cdpr_stability.model.design_point import (CENTRE_TENSION, DISC_RAYS, MIN_RADIUS_FRACTION, NEAR_CENTRE,
                                               check_design_point, minimum_radius)

#: angles of the independent scan [deg]: none is a multiple of 360/32 = 11.25
SCAN_DEGREES = (5.0, 37.0, 101.0, 163.0, 199.0, 263.0, 317.0)


def _newton(cl: ClosedLoop, x: np.ndarray, q: np.ndarray) -> np.ndarray | None:
    for _ in range(40):
        dx = np.linalg.solve(cl.jacobian_state(x, q), cl.rhs(x, q))
        x = x - dx
        if np.max(np.abs(dx)) <= 1e-15 + 1e-12 * np.max(np.abs(x)):
            return x
    return x if np.max(np.abs(cl.rhs(x, q))) <= 1e-10 else None


def _usable(cl: ClosedLoop, x: np.ndarray | None, q: np.ndarray) -> bool:
    return (x is not None and float(np.max(np.linalg.eigvals(cl.jacobian_state(x, q)).real)) < 0.0
            and float(np.min(cl.cable_tensions(x, q))) > 0.0
            and float(distance_to_boundary(x[:2], cl.params.winders_array)) > 0.0)


def first_failure(cl: ClosedLoop, degrees: float, r_max: float, n: int = 300) -> float:
    """The smallest radius on the ray at ``degrees`` where the equilibrium continued from the centre stops
    being usable (inf if it is usable up to ``r_max``), to 1e-6 relative."""
    u = np.array([math.cos(math.radians(degrees)), math.sin(math.radians(degrees))])
    x = _newton(cl, np.zeros(cl.n_states), np.zeros(2))
    r_ok = 0.0
    for r in np.linspace(r_max / n, r_max, n):
        x_new = _newton(cl, x, r * u)
        if not _usable(cl, x_new, r * u):
            lo, hi = r_ok, r
            while hi - lo > 1e-6 * hi:
                mid = 0.5 * (lo + hi)
                x_mid = _newton(cl, x, mid * u)
                if _usable(cl, x_mid, mid * u):
                    lo, x = mid, x_mid
                else:
                    hi = mid
            return hi
        r_ok, x = r, x_new
    return math.inf


REFUSED = {   # (params, controller, ω0): the domain is a disc of ~45 µm, ~0.7 µm
    "pid_slow": (CDPRParams(), "pid", 0.01),
    "pid_strong_pretension_light_platform": (CDPRParams(c_moy=10.0, m=0.1), "pid", 0.05),
}
ACCEPTED = {
    "paper_pid": (CDPRParams(), "pid", 0.5),
    "paper_pd": (CDPRParams(), "pd", 0.8),
    "strong_pretension_pid": (CDPRParams(c_moy=10.0), "pid", 0.5),    # a 0.57 mm domain
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_domain_smaller_than_the_disc_is_refused_where_the_independent_scan_fails(case):
    params, kind, omega0 = REFUSED[case]
    r_min = minimum_radius(params)
    assert r_min == pytest.approx(MIN_RADIUS_FRACTION * 1.0)            # the paper's winders are 1 m out
    check = check_design_point(params, kind, omega0)
    assert not check.usable and check.failed == NEAR_CENTRE
    failure = check.near_centre
    assert failure.what == "unstable" and 0.0 < failure.radius_usable < failure.radius < r_min
    assert failure.radius - failure.radius_usable <= 1e-3 * failure.radius
    degrees = math.degrees(failure.angle)
    assert degrees % (360.0 / DISC_RAYS) == pytest.approx(0.0, abs=1e-9)
    reason = check.reason
    assert reason.startswith(f"no usable domain near the centre: unstable at {failure.radius * 1e3:.3g} mm on the "
                             f"ray at {degrees:g}° (eigenvalue +") and "\n" not in reason, reason
    assert "disc of 0.1 mm about the centre" in reason
    cl = ClosedLoop(params, kind, omega0)
    # the independent scan on the reported ray finds the same first failure ...
    r_ind = first_failure(cl, degrees, 2.0 * r_min)
    assert abs(failure.radius - r_ind) <= 2e-3 * r_ind
    # ... and on rays between the check's it fails inside the disc as well (the domain is a small disc)
    assert all(first_failure(cl, d, 2.0 * r_min) < r_min for d in SCAN_DEGREES[:3])
    # the centre itself is usable: conditions 1-4 alone pass
    assert check_design_point(params, kind, omega0, min_radius=0.0).usable


@pytest.mark.parametrize("case", sorted(ACCEPTED))
def test_a_configuration_whose_domain_contains_the_disc_is_accepted(case):
    params, kind, omega0 = ACCEPTED[case]
    check = check_design_point(params, kind, omega0)
    assert check.usable and check.reason == "" and check.near_centre is None
    cl = ClosedLoop(params, kind, omega0)
    r_min = minimum_radius(params)
    assert all(first_failure(cl, d, 1.01 * r_min, n=20) == math.inf for d in SCAN_DEGREES)


def test_the_strong_pretension_domain_is_accepted_although_only_a_few_discs_wide():
    """C_moy = 10 N m, PID ω0 = 0.5: the independent scan loses stability at ~0.57 mm, 5.7 r_min (not a
    trivial acceptance), and a disc of 1 mm, larger than the domain, is refused where the scan fails."""
    params, kind, omega0 = ACCEPTED["strong_pretension_pid"]
    cl = ClosedLoop(params, kind, omega0)
    r_ind = min(first_failure(cl, d, 2e-3, n=100) for d in SCAN_DEGREES)
    assert 4e-4 < r_ind < 8e-4
    check = check_design_point(params, kind, omega0, min_radius=1e-3)
    assert check.failed == NEAR_CENTRE and check.near_centre.what == "unstable"
    on_ray = first_failure(cl, math.degrees(check.near_centre.angle), 2e-3, n=100)
    assert abs(check.near_centre.radius - on_ray) <= 2e-3 * on_ray
    # the smallest over the check's 32 rays is no larger than on any ray of the scan (+ the bisection's width)
    assert check.near_centre.radius <= r_ind * (1 + 2e-3)


def test_a_triangle_edge_inside_the_disc_is_refused_at_the_edges_distance():
    """Winders (±1, −δ), (0, 1): the origin is δ = 50 µm above the lower edge, inside the 0.1 mm disc.
    The PID equilibrium is q = q_r (the integral state cancels the static error), so on the ray at 270°
    it reaches the edge, where cable 3's tension vanishes (the other two are collinear), at exactly δ."""
    delta = 5e-5
    params = CDPRParams(winders=((1.0, -delta), (-1.0, -delta), (0.0, 1.0)))
    check = check_design_point(params, "pid", 0.5)
    assert check.failed == NEAR_CENTRE, check.reason
    failure = check.near_centre
    assert math.degrees(failure.angle) == pytest.approx(270.0)
    assert failure.radius_usable < delta * (1 + 1e-12) and failure.radius == pytest.approx(delta, rel=1.5e-3)
    assert failure.what in ("cable 3 slack", "the equilibrium leaves the winder triangle"), check.reason
    # a triangle with the edge 0.3 mm away is accepted
    assert check_design_point(CDPRParams(winders=((1.0, -3e-4), (-1.0, -3e-4), (0.0, 1.0))), "pid", 0.5).usable


def test_the_disc_is_checked_only_after_the_centre_and_can_be_switched_off():
    # a centre without pretension is refused by condition 4, before any disc is marched
    check = check_design_point(CDPRParams(c_moy=-0.05), "pid", 0.01)
    assert check.failed == CENTRE_TENSION and check.near_centre is None
    assert check_design_point(CDPRParams(), "pid", 0.01, min_radius=0.0).usable
    # a disc well inside the 45 µm domain passes
    assert check_design_point(CDPRParams(), "pid", 0.01, min_radius=2e-5).usable
