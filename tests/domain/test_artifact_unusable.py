"""Issue 18: a configuration without a usable domain is a typed error, never a zero-area domain; a stricter
interior certification fails for real; a computation past its time budget stops with a typed error.

Checked against what the model gives analytically or independently of the domain code: the centre
tensions of the paper's equilateral triangle are C_moy / R (Γ_c = C_moy·Π·1 and Π·1 = 1 by symmetry),
the decay rate at the centre is ξω0 (the poles placed there are −ξω0 ± jω0√(1−ξ²), PID also −ξω0), and the
tiny PID ω0 = 0.01 rad/s domain is bounded by the independent ray march of test_domain_every_configuration."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdpr_stability.domain.artifact as artifact
from cdpr_stability.domain import (DEFAULT_SETTINGS, BoundaryKind, canonical_inputs, compute_domain, domain_hash,
                                   load_or_compute, polyline_radial)
from cdpr_stability.domain.artifact import minimum_area, normalized_settings
from cdpr_stability.domain.errors import (AREA, CENTRE_TENSION, CENTRE_UNUSABLE, MIN_RADIUS_FRACTION,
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
    assert domain.area > minimum_area(params) and domain.certification.certified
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


def test_a_domain_smaller_than_the_minimum_disc_is_no_usable_domain(params, tmp_path):
    """PID ω0 = 0.01 rad/s: r* ~ 45 µm on every ray; the minimum is a disc of 1e-4 · 1 m = 0.1 mm."""
    threshold = minimum_area(params)
    assert threshold == pytest.approx(math.pi * (MIN_RADIUS_FRACTION * 1.0) ** 2)    # the winders are 1 m out
    with pytest.raises(NoUsableDomainError, match="^no usable domain: the domain's area") as caught:
        compute_domain(params, "pid", 0.01)
    error = caught.value
    assert error.cause == AREA and 0 < error.domain.area < threshold
    # independently: along rays from the centre the connected equilibrium stops being usable well inside
    # the minimum disc, and where the domain says
    ind = Independent(ClosedLoop(params, "pid", 0.01))
    radius = MIN_RADIUS_FRACTION * 1.0
    for phi in np.radians([0.0, 50.0, 135.0, -100.0]):
        r_ind = ind.first_failure(float(phi), 2 * radius)
        assert r_ind < radius
        r_dom = float(polyline_radial(error.domain.vertices, np.array([phi]))[0])
        assert abs(r_dom - r_ind) <= 2e-3 * r_ind
    # the threshold is the only reason: without it the same domain is returned; the cache keeps nothing
    assert compute_domain(params, "pid", 0.01, min_area=0.0).area == pytest.approx(error.domain.area, rel=1e-12)
    with pytest.raises(NoUsableDomainError, match="area"):
        load_or_compute(params, "pid", 0.01, cache_dir=tmp_path)
    assert not list(tmp_path.glob("*.npz"))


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
