"""The design-point check (model/design_point.py): analytic cases at the centre, q_r = 0."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.model import CDPRParams, ClosedLoop, ControllerKind
from cdpr_stability.model.design_point import NEAR_CENTRE, check_design_point

KINDS = (ControllerKind.PD, ControllerKind.PID)


@pytest.mark.parametrize("kind", KINDS)
def test_table_one_passes_with_the_designed_poles_and_the_pretension(kind, same_spectrum):
    params = CDPRParams()
    check = check_design_point(params, kind, 0.5)
    assert check.usable and check.reason == ""
    np.testing.assert_allclose(check.equilibrium, 0.0, atol=1e-10)
    # Γ_c = C_moy·1 for the paper's triangle: every cable carries C_moy / R = 1 N
    np.testing.assert_allclose(check.tensions, params.c_moy / params.radius, rtol=1e-12)
    same_spectrum(check.eigenvalues, ClosedLoop(params, kind, 0.5).design.designed_poles(), atol=1e-8)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("c_moy", [-0.05, -1e-6, -10.0])
def test_a_negative_mean_torque_gives_negative_tensions_and_is_refused(kind, c_moy):
    params = CDPRParams(c_moy=c_moy)
    check = check_design_point(params, kind, 0.5)
    assert not check.usable
    # the centre is still an equilibrium and still stable (poles placed by design): only the tension fails
    np.testing.assert_allclose(check.equilibrium, 0.0, atol=1e-10)
    assert np.max(check.eigenvalues.real) < 0.0
    np.testing.assert_allclose(check.tensions, c_moy / params.radius, rtol=1e-12)
    assert check.reason.startswith("cables 1, 2, 3 tensions at the centre "), check.reason
    assert f"{c_moy / params.radius:.3g} N" in check.reason and f"c_moy {c_moy:g} N m" in check.reason
    assert "\n" not in check.reason


def test_zero_mean_torque_is_no_pretension():
    check = check_design_point(CDPRParams(c_moy=0.0), "pid", 0.5)
    assert not check.usable and "cables 1, 2, 3 tensions at the centre 0, 0, 0 N" in check.reason
    np.testing.assert_array_equal(check.tensions, 0.0)


def test_the_reason_uses_the_callers_names():
    check = check_design_point(CDPRParams(c_moy=-0.05), "pd", 0.8, names={"c_moy": "mean_torque"})
    assert "mean_torque -0.05 N m gives no positive pretension" in check.reason and "c_moy" not in check.reason


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("omega0", np.geomspace(0.01, 20.0, 9))
def test_every_omega0_of_the_plant_range_passes_at_the_centre(kind, omega0):
    """Poles placed by design: the slowest is −ξω0 (PD: the pair's real part; PID: it and −γ = −ξω0).
    Conditions 1-4 (``min_radius=0``): the disc about the centre (condition 5) refuses the slowest loops,
    whose domain is smaller than it (tests/model/test_design_point_disc.py)."""
    params = CDPRParams()
    check = check_design_point(params, kind, omega0, min_radius=0.0)
    assert check.usable, check.reason
    assert np.max(check.eigenvalues.real) == pytest.approx(-params.xi * omega0, rel=1e-6)
    full = check_design_point(params, kind, omega0)
    assert full.usable or (omega0 < 0.1 and full.failed == NEAR_CENTRE), full.reason


@pytest.mark.parametrize("seed", range(20))
def test_the_centre_tensions_have_the_sign_of_the_mean_torque_for_any_triangle_around_the_origin(seed):
    """Γ_c = C_moy Π·1 with Π the projection onto null(J0ᵀ), spanned by a positive vector when the origin is
    strictly inside: positive C_moy passes, negative C_moy is refused, for random layouts."""
    rng = np.random.default_rng(seed)
    while True:
        angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, 3))
        gaps = np.diff(np.r_[angles, angles[0] + 2.0 * np.pi])
        if np.all(gaps < np.pi - 0.05):   # the origin strictly inside (every gap below a half-turn)
            break
    winders = np.c_[np.cos(angles), np.sin(angles)] * rng.uniform(0.2, 2.0, (3, 1))
    for c_moy, usable in ((0.05, True), (-0.05, False)):
        params = CDPRParams(c_moy=c_moy, winders=winders)
        check = check_design_point(params, "pid", 0.5)
        assert check.usable is usable, check.reason
        assert np.all(np.sign(check.tensions) == np.sign(c_moy))
        J0 = -winders / np.hypot(*winders.T)[:, None] / params.radius
        np.testing.assert_allclose(J0.T @ (check.tensions * params.radius), 0.0, atol=1e-12)  # balance at rest


def test_a_controller_that_cannot_be_synthesised_is_refused_with_the_models_reason():
    check = check_design_point(CDPRParams(), "pid", 0.0)
    assert not check.usable and check.reason.startswith("the controller cannot be synthesised: omega0")
    assert not check_design_point(CDPRParams(), "lqr", 0.5).usable
