"""classify precedence outside the usable domain; exact corners where the binding constraint switches."""

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind, compute_domain, ray_oracle, scan_feasibility


def test_classify_precedence(domains):
    for kind, d in domains.items():
        assert d.classify([0.0, 0.0]) == (True, "inside")
        # far outside the winder triangle: the workspace reason wins over everything else
        assert d.classify([3.0, 0.0]) == (False, "outside_workspace"), kind
        assert d.classify([0.0, -2.0]) == (False, "outside_workspace"), kind
        # just beyond the stability boundary, tensions fine, inside the triangle
        ins, reason = d.classify([0.2, 0.0])
        assert not ins and reason == ("outside_stable:hopf" if kind == "pid" else "outside_stable:fold")
    # PID on +x: the equilibrium is q = q_r; cable 3 goes slack at x_r = 1/√3 (the triangle's edge):
    # between the Hopf boundary and the edge, beyond 1/√3 tension fails... and beyond the edge workspace wins
    pid = domains["pid"]
    assert pid.classify([0.45, 0.0]) == (False, "outside_stable:hopf")
    assert pid.classify([0.59, 0.0]) == (False, "outside_workspace")


@pytest.fixture(scope="module")
def tension_domains(params):
    return {k: compute_domain(params, k, w, min_tension=0.9) for k, w in (("pid", 0.5), ("pd", 0.8))}


def test_classify_tension_precedence(tension_domains):
    d = tension_domains["pid"]
    i = int(np.flatnonzero(d.kinds == BoundaryKind.TENSION)[0])
    q = 1.02 * d.vertices[i]
    assert d.classify(q) == (False, "tension_infeasible")
    # beyond both the tension and the Hopf boundaries (inside the triangle): tension still wins
    assert d.classify(q * 2.5) == (False, "tension_infeasible")
    assert d.classify([3.0, 0.0]) == (False, "outside_workspace")


def _oracle_corner(cl, gamma_min, t0, t1):
    """θ* in [t0, t1] where the ray oracle's r_S equals the ray scan's r_T (bisection)."""
    def h(t):
        rs = ray_oracle(cl, t, tol=1e-11).r
        rt = scan_feasibility(cl, np.array([t]), r_cap=1.2 * rs, gamma_min=gamma_min, tol=1e-12).r_tension[0]
        return min(rt, 10.0) - rs, rs
    h0 = h(t0)[0]
    for _ in range(34):
        tm = 0.5 * (t0 + t1)
        hm, rs = h(tm)
        if np.sign(hm) == np.sign(h0):
            t0, h0 = tm, hm
        else:
            t1 = tm
    return rs * np.array([np.cos(tm), np.sin(tm)])


def test_pid_tension_hopf_corner_exact(tension_domains, loops):
    d = tension_domains["pid"]
    kinds = set(np.unique(d.kinds))
    assert kinds == {BoundaryKind.HOPF, BoundaryKind.TENSION}      # tension binds on part of the boundary
    assert d.info["n_corners"] == 6
    V = d.vertices
    sw = np.flatnonzero(d.kinds != np.roll(d.kinds, 1))             # vertex where the kind switches
    assert len(sw) == 6
    for j in sw[:2]:                      # one corner of the traced sector and one of its mirror image
        # the corner is one of the two vertices around the switch (a corner vertex carries either kind)
        tc = float(np.arctan2(V[j, 1], V[j, 0]))
        ref = _oracle_corner(loops["pid"], 0.9 * 0.05, tc - 0.01, tc + 0.01)
        dist = min(np.hypot(*(V[j] - ref)), np.hypot(*(V[j - 1] - ref)))
        assert dist < 1e-6, (V[j - 1], V[j], ref)
        assert {int(d.kinds[j - 1]), int(d.kinds[j])} == {int(BoundaryKind.HOPF), int(BoundaryKind.TENSION)}


def test_non_star_shaped_boundary_is_refused(loops):
    """A boundary a ray crosses more than once is detected, and no radial domain is produced from it
    (typed error: the monitor then has no domain and refuses every reference)."""
    import dataclasses

    from cdpr_stability.domain import NonStarShapedDomainError, compute_stability_boundary, compute_usable, ray_crossings

    t = np.linspace(-np.pi, np.pi, 400, endpoint=False)
    r = 0.1 * (1 + 0.6 * np.sin(3 * t + 2.5 * np.cos(t)))          # a spiral-ish, non-star-shaped curve
    th = t + 1.2 * np.sin(2 * t)
    V = r[:, None] * np.stack([np.cos(th), np.sin(th)], axis=-1)
    assert np.any(ray_crossings(V, np.linspace(-np.pi, np.pi, 721)) > 1)
    b = compute_stability_boundary(loops["pd"])
    bad = dataclasses.replace(b, star_shaped=False)
    with pytest.raises(NonStarShapedDomainError, match="not star-shaped"):
        compute_usable(loops["pd"], bad)
