"""classify from precomputed radial data (RejectionReasons): agrees with the continuation reference
(classify_outside_batch, what classify did per request before) on dense grids of outside points, does no
continuation at all, and answers any float input without an exception or a numpy warning.

Allowed disagreements (counted and bounded):
- the angular band |θ − θ_s| < BAND (0.01 rad ≈ 1.2 θ-grid cells of 2π/720) around every switch θ_s of
  the radial data: of the boundary kind, of the stability kind (a BP ray), or of whether r_T^ray / r_W^ray
  is finite (between two grid vertices the precomputed reason takes the nearer vertex's side);
- only for the PD with Γ_min = 0.9 N, where the tension boundary runs within a few 0.1 mm inside the fold
  over whole arcs: rays where the tension window [r_T, r_S] is shorter than the reference's step dr (the
  reference steps over it and never sees the violation; the precomputed r_T is bisected to 1e-10).
"""

from __future__ import annotations

import math
import time
import warnings
from collections import Counter

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind, compute_domain
from outside_reference import classify_outside, classify_outside_batch

BAND = 0.01
REASONS = {"outside_workspace", "tension_infeasible", "outside_stable:fold", "outside_stable:hopf",
           "outside_stable:branch_point"}


@pytest.fixture(scope="module")
def tension_domains(params):
    """Γ_min = 0.9 N: tension binds on 72 % of the PID boundary (Hopf elsewhere), 89 % of the PD's."""
    return {"pid_tension": compute_domain(params, "pid", 0.5, min_tension=0.9),
            "pd_tension": compute_domain(params, "pd", 0.8, min_tension=0.9)}


def _all_domains(domains, tension_domains):
    return {**domains, **tension_domains}


def _nearest_vertex(d, Q):
    th = np.arctan2(Q[:, 1], Q[:, 0])
    return np.argmin(np.abs((d.theta[None, :] - th[:, None] + np.pi) % (2 * np.pi) - np.pi), axis=1)


def _reference(d, Q):
    """The continuation reference exactly as classify called it (step, stable kind of the nearest vertex)."""
    dr = min(0.004, 0.02 * float(np.max(d.r)))
    return classify_outside_batch(d.closed_loop(), Q, d.gamma_min, d.stable_kinds[_nearest_vertex(d, Q)], dr=dr), dr


def _outside_points(d, rng):
    g = np.linspace(-1.1, 1.1, 45)
    grid = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    V = d.vertices
    near = V[rng.integers(0, len(V), 1500)] * rng.uniform(1.0, 1.3, (1500, 1))   # just outside the boundary
    P = np.vstack([grid, near])
    return P[~d.index.inside(P)]


def _switch_angles(d):
    def switches(a):
        return d.theta[a != np.roll(a, 1)]
    return np.concatenate([switches(d.kinds), switches(d.stable_kinds), switches(np.isfinite(d.r_tension_ray)),
                           switches(np.isfinite(d.r_workspace_ray))])


def _near(angles, targets, band):
    if not len(targets):
        return np.zeros(len(angles), dtype=bool)
    gap = np.abs((angles[:, None] - targets[None, :] + np.pi) % (2 * np.pi) - np.pi)
    return np.min(gap, axis=1) < band


@pytest.mark.parametrize("case", ["pid", "pd", "pid_tension", "pd_tension"])
def test_precomputed_classify_agrees_with_the_continuation_reference(domains, tension_domains, case):
    d = _all_domains(domains, tension_domains)[case]
    Q = _outside_points(d, np.random.default_rng(5))
    ref, dr = _reference(d, Q)
    new = [d.classify(q) for q in Q]
    assert all(not inside for inside, _ in new)
    new = [reason for _, reason in new]
    assert set(new) <= REASONS
    differ = np.array([a != b for a, b in zip(ref, new)])
    th = np.arctan2(Q[:, 1], Q[:, 0])
    allowed = _near(th, _switch_angles(d), BAND)
    if case == "pd_tension":
        i = _nearest_vertex(d, Q)
        window = np.minimum(d.r_stable, d.r_workspace_ray) - d.r_tension_ray
        allowed |= (window[i] < dr) | (window[(i + 1) % len(d.theta)] < dr) | (window[i - 1] < dr)
    print(f"\n{case}: {len(Q)} outside points, reference {dict(Counter(ref))}; {int(differ.sum())} disagreements, "
          f"{int((differ & ~allowed).sum())} outside the allowed bands")
    assert not np.any(differ & ~allowed), [(Q[k], ref[k], new[k]) for k in np.flatnonzero(differ & ~allowed)[:5]]
    # the bands are narrow: they hold few of the points, and the reasons really vary over the grid
    assert differ.sum() <= (0.07 if case == "pd_tension" else 0.01) * len(Q)
    assert len(set(ref)) >= 2


def test_batched_reference_is_the_per_request_continuation(domains):
    """Each row of classify_outside_batch is what the per-request classify_outside returns."""
    d = domains["pd"]
    Q = np.array([[0.2, 0.0], [0.0, 0.6], [-0.25, -0.3], [0.7, 0.1], [0.05, 0.34]])
    dr = min(0.004, 0.02 * float(np.max(d.r)))
    kinds = d.stable_kinds[_nearest_vertex(d, Q)]
    batch = classify_outside_batch(d.closed_loop(), Q, d.gamma_min, kinds, dr=dr)
    assert batch == [classify_outside(d.closed_loop(), q, d.gamma_min, int(k), dr=dr) for q, k in zip(Q, kinds)]


def test_classify_does_no_continuation_and_no_equilibrium_solve(domains, tension_domains, monkeypatch):
    """Timing-independent: every continuation / Newton / ODE entry point raises, classify still answers
    (and answers what it answered before)."""
    import cdpr_stability.domain._batch as batch
    import cdpr_stability.domain.certify as certify
    import cdpr_stability.domain.feasibility as feasibility
    import cdpr_stability.model.closed_loop as closed_loop
    import cdpr_stability.model.geometry as geometry
    import scipy.integrate

    cases = _all_domains(domains, tension_domains)
    rng = np.random.default_rng(8)
    Q = rng.uniform(-1.2, 1.2, (400, 2))
    before = {k: [d.classify(q) for q in Q] for k, d in cases.items()}

    def forbidden(*_args, **_kwargs):
        raise AssertionError("classify ran a continuation / an equilibrium solve / an ODE")

    for module, name in ((batch, "batch_newton"), (batch, "batch_jacobian"), (certify, "connected_equilibria"),
                         (feasibility, "scan_feasibility"), (geometry, "edge_distances"),
                         (scipy.integrate, "solve_ivp")):
        monkeypatch.setattr(module, name, forbidden)
    for name in ("rhs", "solve_equilibrium", "jacobians", "winding_torques"):
        monkeypatch.setattr(closed_loop.ClosedLoop, name, forbidden)
    for k, d in cases.items():
        assert [d.classify(q) for q in Q] == before[k], k


ABSURD = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, 0.1, -0.3, 1.0, 1e10, 1e154, 1e200,
          1e308, -1e308, 1.7976931348623157e308, -1.7976931348623157e308, math.inf, -math.inf, math.nan]


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_absurd_inputs_answer_promptly_without_exception_or_warning(domains, kind):
    d = domains[kind]
    Q = np.array([(x, y) for x in ABSURD for y in ABSURD])
    with warnings.catch_warnings(), np.errstate(all="raise", under="ignore"):   # numpy's default for underflow
        warnings.simplefilter("error")
        t0 = time.perf_counter()
        verdicts = [d.classify(q) for q in Q] + [d.classify(list(q)) for q in Q[:20]]
        margins = [d.margin_at(x, y) for x, y in Q]
        sd, kinds, near = d.margin(Q)
        elapsed = time.perf_counter() - t0
    assert elapsed < 2.0        # 2 × 361 classify + 361 margin_at + 1 margin; a continuation would take minutes
    for (x, y), (inside, reason), (m, k, _) in zip(Q, verdicts, margins):
        finite = math.isfinite(x) and math.isfinite(y)
        assert isinstance(inside, bool) and (reason == "inside") == inside
        assert reason in REASONS | {"inside"}
        if not finite:
            assert reason == "outside_workspace" and math.isnan(m) and k == int(BoundaryKind.NONE)
        elif math.hypot(x, y) > 1.0:     # beyond the winders: outside the triangle, a large negative margin
            assert reason == "outside_workspace" and m < -0.5 and not math.isnan(m)
        elif math.hypot(x, y) < 1e-3:
            assert inside and m > 0
    # the vectorised margin gives the same signed distances as the scalar one
    assert np.array_equal(sd, np.array([m for m, _, _ in margins]), equal_nan=True)
    assert d.margin_at(1e308, 0.0)[0] == -1e308 and d.margin_at(-1e308, 1e308)[0] < -1e308
    assert d.margin_at(1.7976931348623157e308, 1.7976931348623157e308)[0] == -math.inf


def test_huge_reference_margin_is_continuous_with_the_far_path(domains):
    """Past 1e6 R the margin is computed on the point scaled back to 1e6 R: it continues the exact far path
    (relative difference ~1e-12) and the nearest point is the same boundary point."""
    d = domains["pid"]
    big = d.index._r_huge
    for ang in np.linspace(-np.pi, np.pi, 13):
        e = np.array([np.cos(ang), np.sin(ang)])
        m0, k0, n0 = d.margin_at(*(0.999 * big * e))
        m1, k1, n1 = d.margin_at(*(1.001 * big * e))
        assert k0 == k1 and np.allclose(n0, n1, atol=1e-6 * d.index.rmax)
        assert abs(m1 / m0 - 1.001 / 0.999) < 1e-9
