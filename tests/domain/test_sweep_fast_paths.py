"""The ω0 sweep's shortcuts give the results of the marches they replace: the usable domain decided in
closed form on the traced curve's equilibria (no tension floor, the equilibria well inside the triangle)
equals the marched scan's, the premise of that closed form (at every equilibrium the cables balance and
the torques sum to 3 C_moy) holds on equilibria solved independently, and the traced curve answers the
precheck "stability reaches the workspace" only where the precheck's own march says it does not."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cdpr_stability.domain import sweep, usable
from cdpr_stability.domain.boundary import compute_stability_boundary
from cdpr_stability.domain.certify import connected_equilibria
from cdpr_stability.domain.kinds import BoundaryKind
from cdpr_stability.domain.radial import stability_reaches_workspace
from cdpr_stability.model import CDPRParams, ClosedLoop
from cdpr_stability.model.geometry import cable_vectors, edge_distances

#: traced levels across both sweeps' ranges (PID [0.2, 0.65], PD [0.1, 1.0)); PD 0.95 has the +y
#: branch point 2 cm inside the triangle's edge
TRACED = [("pid", 0.2), ("pid", 0.65), ("pd", 0.1), ("pd", 0.5), ("pd", 0.95)]


@pytest.fixture(scope="module")
def boundaries():
    out = {}
    for kind, w in TRACED + [("pd", 1.0)]:
        cl = ClosedLoop(CDPRParams(), kind, w)
        out[(kind, w)] = (cl, compute_stability_boundary(cl, detect_gh=False))
    return out


@pytest.mark.parametrize("case", TRACED)
def test_the_closed_form_usable_domain_is_the_marched_one(boundaries, monkeypatch, case):
    cl, b = boundaries[case]
    assert usable.clipping_impossible(cl, b, 0.0)
    fast, fast_scan = usable.compute_usable(cl, b, n_theta=sweep.N_THETA, dr=sweep.DR)
    monkeypatch.setattr(usable, "clipping_impossible", lambda *a: False)
    marched, scan = usable.compute_usable(cl, b, n_theta=sweep.N_THETA, dr=sweep.DR)
    # the march finds no violation before r_S on any ray: the same grid, radii and kinds, to the bit
    assert np.all(np.isinf(scan.r_tension)) and np.all(np.isinf(scan.r_workspace))
    for name in ("theta", "r", "kinds", "r_stable", "r_tension", "r_workspace", "stable_kinds"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(marched, name), err_msg=name)
    assert usable.polygon_area(fast.vertices) == pytest.approx(usable.polygon_area(marched.vertices), rel=1e-12)
    np.testing.assert_array_equal(fast_scan.r_end, usable.polyline_radial(b.q_ref, fast_scan.theta))


def test_the_premise_cables_balance_and_the_torques_sum_to_three_c_moy():
    """Solved independently (homotopy from the centre) at references across the PD domain: the force
    balance Σ Γ_k u_k = 0 and Σ Γ_k = 3 C_moy (the designed P has its range orthogonal to 1), so every
    Γ_k is positive exactly inside the triangle."""
    params = CDPRParams()
    cl = ClosedLoop(params, "pd", 0.8)
    rng = np.random.default_rng(7)
    r, phi = 0.1 * np.sqrt(rng.uniform(size=32)), rng.uniform(-np.pi, np.pi, size=32)  # S holds r < 0.14
    Q = r[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    X, ok = connected_equilibria(cl, Q, n_steps=12)
    assert ok.all() and np.max(np.abs(cl.rhs(X, Q))) < 1e-10
    G = cl.winding_torques(X, Q)
    _d, u = cable_vectors(X[:, 0:2], cl.winders)
    np.testing.assert_allclose(np.einsum("nk,nkj->nj", G, u), 0.0, atol=1e-12)
    np.testing.assert_allclose(G.sum(axis=1), 3 * params.c_moy, rtol=1e-12)
    assert np.all(G > 0) and np.all(edge_distances(X[:, 0:2], cl.winders) > 0)
    assert usable.torque_sum_is_constant(cl)


class _LeaningTorques(ClosedLoop):
    """Torques whose sum grows with x: the closed form must not be used (a cable could slack inside)."""

    def winding_torques(self, state, q_ref, *, unilateral=False):
        state = np.asarray(state, float)
        return super().winding_torques(state, q_ref) + 0.01 * state[..., 0:1]


def test_the_closed_form_is_refused_where_it_does_not_hold(boundaries):
    cl, b = boundaries[("pd", 0.5)]
    assert usable.clipping_impossible(cl, b, 0.0) and usable.clipping_impossible(cl, b, -1e-3)
    assert not usable.clipping_impossible(cl, b, 1e-3)                  # a tension floor: marched
    leaning = _LeaningTorques(CDPRParams(), "pd", 0.5)
    assert not usable.torque_sum_is_constant(leaning) and not usable.clipping_impossible(leaning, b, 0.0)
    assert not usable.torque_sum_is_constant(ClosedLoop(CDPRParams(c_moy=-0.05), "pd", 0.5))
    # equilibria pushed out radially until the nearest is one vertex step from an edge (edge_j(s x) =
    # c + s (edge_j(x) − c), c the centre's distance): inside the triangle, but within the margin
    size = float(np.max(np.hypot(*cl.winders.T)))
    step = float(np.max(np.hypot(*(np.roll(b.q_eq, -1, axis=0) - b.q_eq).T)))
    c = float(edge_distances(np.zeros(2), cl.winders)[0])
    w = float(np.min(edge_distances(b.q_eq, cl.winders)))
    near = dataclasses.replace(b, q_eq=b.q_eq * (c - step) / (c - w))
    assert np.min(edge_distances(near.q_eq, cl.winders)) == pytest.approx(step, rel=1e-9)
    assert not usable.clipping_impossible(cl, near, 0.0)


def test_a_tension_floor_still_clips_the_traced_level():
    """min_tension 0.9 N (the centre has 1 N) on the PID ω0 = 0.5 level: the rays are marched and the
    tension floor binds on part of the boundary."""
    (lv,) = sweep.sweep_omega0(CDPRParams(), "pid", [0.5], max_workers=1, min_tension=0.9)
    assert lv["path"] == "traced" and "tension" in lv["boundary_kinds"]
    assert set(lv["boundary_kinds"]) == {"hopf", "tension"} and lv["usable_area"] < 0.9 * lv["area"]


def test_the_curve_answers_the_precheck_only_where_its_march_agrees(boundaries):
    """PD: below ω0 ≈ 0.97 the +y branch point is inside the triangle (the curve answers: no ray stays
    stable to the workspace); at 1.0 it is beyond the edge y = 1/2 and the march finds +y stable up to
    the workspace's limit: the level takes the rays, with the march's reason."""
    for case in TRACED:
        cl, b = boundaries[case]
        assert sweep.curve_inside_workspace(cl, b) and stability_reaches_workspace(cl) is None, case
    cl, b = boundaries[("pd", 1.0)]
    assert b.closed and b.star_shaped and not sweep.curve_inside_workspace(cl, b)
    reaches = stability_reaches_workspace(cl)
    assert reaches is not None and "90.00°" in reaches
    lv = sweep._level_domain(cl, 0.0)
    assert lv["path"] == "rays" and lv["rays_because"] == f"BoundaryError: {reaches}"
    assert int(BoundaryKind.WORKSPACE) in set(lv["usable_kinds"].tolist())
