"""Issue 18: a configuration without a usable domain is a typed error, never a zero-area domain; a stricter
interior certification fails for real; a computation past its time budget stops with a typed error.

Checked against what the model gives analytically or independently of the domain code: the centre
tensions of the paper's equilateral triangle are C_moy / R (Γ_c = C_moy·Π·1 and Π·1 = 1 by symmetry),
the decay rate at the centre is ξω0 (the poles placed there are −ξω0 ± jω0√(1−ξ²), PID also −ξω0), the
tiny PID ω0 = 0.01 rad/s domain is bounded by the independent ray march of test_domain_every_configuration,
and a tension floor just below the centre's 1 N gives the tension-limited domain of the statics alone (a PID
equilibrium is q = q_r, and its tensions are the cables' balance, Lami's theorem: geometry and 1ᵀΓ = 3 C_moy)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdpr_stability.domain.artifact as artifact
from cdpr_stability.domain import (DEFAULT_SETTINGS, BoundaryKind, canonical_inputs, compute_domain, domain_hash,
                                   load_or_compute, polyline_radial)
from cdpr_stability.domain.artifact import inradius, minimum_radius, normalized_settings
from cdpr_stability.domain.errors import (CENTRE_TENSION, CENTRE_UNUSABLE, MIN_RADIUS, MIN_RADIUS_FRACTION,
                                          DomainTimeBudgetExceeded, NoUsableDomainError)
from cdpr_stability.model import CDPRParams, ClosedLoop
from test_domain_every_configuration import Independent


def _no_continuation(monkeypatch) -> None:
    """Fail the test if any stage past the centre check starts."""
    def fail(*_a, **_k):
        raise AssertionError("a domain stage ran although the centre already has no usable domain")
    for name in ("stability_reaches_workspace", "compute_stability_boundary", "compute_ray_domain"):
        monkeypatch.setattr(artifact, name, fail)


def test_a_centre_not_above_min_tension_is_no_usable_domain_before_any_continuation(params, tmp_path, monkeypatch):
    centre_tension = params.c_moy / params.radius          # 1 N: Γ_c = C_moy·1 on the equilateral triangle
    assert centre_tension == pytest.approx(1.0)
    _no_continuation(monkeypatch)
    with pytest.raises(NoUsableDomainError) as caught:
        compute_domain(params, "pid", 0.5, min_tension=5.0)
    error = caught.value
    assert error.cause == CENTRE_TENSION and error.domain is None
    text = str(error)
    assert text.startswith("no usable domain: at the centre T1 = 1, T2 = 1, T3 = 1 N, not above min_tension 5 N")
    assert "\n" not in text
    with pytest.raises(NoUsableDomainError, match="min_tension 5 N"):
        load_or_compute(params, "pd", 0.8, min_tension=5.0, cache_dir=tmp_path)
    assert not list(tmp_path.glob("*.npz"))                # nothing stored


def test_a_floor_just_below_the_centre_tension_still_gives_a_domain(params):
    domain = compute_domain(params, "pid", 0.5, min_tension=0.9)
    assert inradius(domain.vertices) > minimum_radius(params) and domain.certification.certified
    # the tension floor binds somewhere: T_k along the boundary's tension pieces is the floor (independent)
    cl = ClosedLoop(params, "pid", 0.5)
    tension = np.flatnonzero(domain.kinds == BoundaryKind.TENSION)
    assert tension.size
    ind = Independent(cl)
    q = domain.vertices[tension[tension.size // 2]]
    x = ind._newton(q * 0.5, np.zeros(cl.n_states))
    x = ind._newton(q, x)
    assert np.min(cl.cable_tensions(x, q)) == pytest.approx(0.9, abs=2e-3)


def test_a_centre_that_is_not_stable_is_no_usable_domain(monkeypatch):
    # the paper's triangle scaled to 1e-16 m: the design's cancellation is lost in round-off (README, plant)
    tiny = CDPRParams(winders=tuple((1e-16 * x, 1e-16 * y) for x, y in CDPRParams().winders))
    cl = ClosedLoop(tiny, "pid", 0.5)
    worst = float(np.max(np.linalg.eigvals(cl.jacobian_state(np.zeros(cl.n_states), np.zeros(2))).real))
    assert worst > 0.0                                      # the model's own centre is unstable
    _no_continuation(monkeypatch)
    with pytest.raises(NoUsableDomainError, match="^no usable domain: the centre is not a usable design point: "
                                                  "the centre equilibrium is not asymptotically stable") as caught:
        compute_domain(tiny, "pid", 0.5)
    assert caught.value.cause == CENTRE_UNUSABLE


def test_a_domain_smaller_than_the_minimum_disc_is_no_usable_domain_before_any_continuation(params, tmp_path,
                                                                                           monkeypatch):
    """PID ω0 = 0.01 rad/s: r* ~ 45 µm on every ray; the minimum is a disc of 1e-4 · 1 m = 0.1 mm, checked
    by the plant's own disc check (model/design_point.py, condition 5) before any continuation."""
    assert minimum_radius(params) == pytest.approx(MIN_RADIUS_FRACTION * 1.0)     # the winders are 1 m out
    with monkeypatch.context() as patch:
        _no_continuation(patch)
        with pytest.raises(NoUsableDomainError, match="^no usable domain near the centre: unstable at 0.045") as caught:
            compute_domain(params, "pid", 0.01)
    error = caught.value
    assert error.cause == MIN_RADIUS and error.domain is None and "\n" not in str(error)
    # the same domain computed without the disc: independently, along rays from the centre the connected
    # equilibrium stops being usable well inside the minimum disc, and where the domain says
    domain = compute_domain(params, "pid", 0.01, min_radius=0.0)
    ind = Independent(ClosedLoop(params, "pid", 0.01))
    radius = MIN_RADIUS_FRACTION * 1.0
    for phi in np.radians([0.0, 50.0, 135.0, -100.0]):
        r_ind = ind.first_failure(float(phi), 2 * radius)
        assert r_ind < radius
        r_dom = float(polyline_radial(domain.vertices, np.array([phi]))[0])
        assert abs(r_dom - r_ind) <= 2e-3 * r_ind
    # a cached domain is judged by its inradius (the cache key does not hold the disc): stored without the
    # disc, refused with it, the domain attached
    load_or_compute(params, "pid", 0.01, cache_dir=tmp_path, min_radius=0.0)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    with pytest.raises(NoUsableDomainError, match="^no usable domain: the domain's inradius about the centre "
                                                  "0.045[0-9] mm .* is below the disc of 0.1 mm") as caught:
        load_or_compute(params, "pid", 0.01, cache_dir=tmp_path)
    assert caught.value.cause == MIN_RADIUS and caught.value.domain.domain_id == domain.domain_id
    assert inradius(caught.value.domain.vertices) == pytest.approx(float(np.min(domain.r)), rel=1e-3)


def _lami_tensions(params: CDPRParams, q: np.ndarray) -> np.ndarray:
    """The tensions of a PID equilibrium at q (q = q_r): the platform at rest balances the three cable pulls,
    Σ T_k u_k = 0 (Lami: T_k ∝ the cross product of the other two directions), and the controller adds
    only torques in range(J0), orthogonal to 1 on the paper's triangle, so Σ T_k = 3 C_moy / R."""
    u = (q - params.winders_array) / np.linalg.norm(q - params.winders_array, axis=1)[:, None]
    n = np.array([u[(k + 1) % 3, 0] * u[(k + 2) % 3, 1] - u[(k + 1) % 3, 1] * u[(k + 2) % 3, 0] for k in range(3)])
    return 3.0 * params.c_moy / params.radius * n / n.sum()


@pytest.mark.parametrize("floor_below", [5e-5, 2e-4])
def test_a_tension_floor_that_leaves_less_than_the_disc_is_no_usable_domain(params, floor_below):
    """min_tension = 1 N − δ: the domain is where every Lami tension exceeds it, to first order the triangle
    g_k·q > −δ with |g_k| = |∇T_k| at the centre: inradius δ/|g_k|, area 3√3 (δ/|g_k|)².  50 µm is below the
    0.1 mm disc (refused after the computation, the plant's check knows no floor); 0.2 mm is served."""
    assert np.allclose(_lami_tensions(params, np.zeros(2)), 1.0)
    h = 1e-6
    gradients = np.array([(_lami_tensions(params, h * e) - _lami_tensions(params, -h * e)) / (2 * h)
                          for e in np.eye(2)]).T                           # rows ∇T_k
    slope = np.linalg.norm(gradients, axis=1)
    assert np.allclose(slope, slope[0])                                     # the triangle's symmetry
    expected = floor_below / slope[0]
    if expected < minimum_radius(params):
        with pytest.raises(NoUsableDomainError, match="^no usable domain: the domain's inradius") as caught:
            compute_domain(params, "pid", 0.5, min_tension=1.0 - floor_below)
        assert caught.value.cause == MIN_RADIUS
        domain = caught.value.domain
    else:
        domain = compute_domain(params, "pid", 0.5, min_tension=1.0 - floor_below)
    assert inradius(domain.vertices) == pytest.approx(expected, rel=2e-3)
    assert domain.area == pytest.approx(3.0 * math.sqrt(3.0) * expected ** 2, rel=5e-3)
    assert set(domain.kinds) == {BoundaryKind.TENSION}


def test_a_stricter_decay_rate_fails_the_certification_for_real(params, domains):
    assert domains["pid"].certification.certified
    strict = compute_domain(params, "pid", 0.5, settings={"certify_min_decay_rate": 0.01})
    cert = strict.certification
    assert not cert.certified and len(cert.pockets) > 0
    # the same domain, only judged more strictly
    assert np.array_equal(strict.r, domains["pid"].r)
    assert cert.min_decay_rate == pytest.approx(domains["pid"].certification.min_decay_rate, rel=1e-12)
    # each pocket checked here: the equilibrium continued from the centre decays no faster than 0.01 1/s
    cl = ClosedLoop(params, "pid", 0.5)
    ind = Independent(cl)
    for q in cert.pockets[np.linspace(0, len(cert.pockets) - 1, 5).astype(int)]:
        x = np.zeros(cl.n_states)
        for s in np.linspace(0.1, 1.0, 10):
            x = ind._newton(s * q, x)
        assert -np.max(np.linalg.eigvals(cl.jacobian_state(x, q)).real) <= 0.01
    # the centre (decay rate ξω0 = 0.35 1/s) is not a pocket
    assert not np.any(np.all(cert.pockets == 0.0, axis=1))
    assert 0.7 * 0.5 > 0.01
    # the stricter setting is in the hash; its default leaves the hashes recorded in bags unchanged
    default = domain_hash(canonical_inputs(params, "pid", 0.5, 0.0, DEFAULT_SETTINGS))
    assert strict.domain_id != default == domains["pid"].domain_id
    assert domain_hash(canonical_inputs(params, "pid", 0.5, 0.0,
                                        normalized_settings({"certify_min_decay_rate": 0.0}))) == default
    with pytest.raises(ValueError, match="unknown domain settings: certify_min_decay"):
        normalized_settings({"certify_min_decay": 0.01})


def test_a_computation_past_its_time_budget_stops_with_a_typed_error(params, tmp_path):
    with pytest.raises(DomainTimeBudgetExceeded,
                       match=r"^domain computation stopped before the .*: [0-9.]+ s spent, more than its time "
                             r"budget of 0.001 s$"):
        load_or_compute(params, "pid", 0.5, cache_dir=tmp_path, time_budget_s=1e-3)
    assert not tmp_path.exists() or not list(tmp_path.glob("*.npz"))
    with pytest.raises(ValueError, match="time_budget_s must be > 0"):
        compute_domain(params, "pid", 0.5, time_budget_s=0.0)
    # a budget the computation stays within changes nothing
    assert load_or_compute(params, "pid", 0.5, cache_dir=tmp_path, time_budget_s=60.0).certification.certified
