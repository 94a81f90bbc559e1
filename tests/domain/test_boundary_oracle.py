"""Two-parameter continuation boundary vs the independent ray bisection (eigenvalue sign change)."""

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind, compute_stability_boundary, ray_oracle


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_boundary_matches_ray_bisection(loops, kind):
    cl = loops[kind]
    b = compute_stability_boundary(cl, detect_gh=False)
    assert b.closed and b.star_shaped
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False) + 0.1
    for phi in np.concatenate([angles, [np.pi / 2, -np.pi / 2]]):
        orc = ray_oracle(cl, phi, tol=1e-10)
        z = b.point_on_ray(phi)
        r_cont = float(np.hypot(*z[b.n_states:]))
        assert abs(r_cont - orc.r) < 1e-6, (kind, phi, r_cont, orc.r)
        # the polyline itself (no refinement) is within its interpolation error
        assert abs(b.radial(np.array([phi]))[0] - orc.r) < 5e-5
        # and the oracle's kind agrees with the curve's kind (PD cusp rays: branch point)
        if kind == "pid":
            assert orc.kind is BoundaryKind.HOPF
        else:
            assert orc.kind in (BoundaryKind.FOLD, BoundaryKind.BRANCH_POINT)


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_symmetric_sector_equals_full_curve(loops, kind):
    """One D3 sector unfolded == the whole closed curve traced by the engine (same codim-2 points)."""
    cl = loops[kind]
    bs = compute_stability_boundary(cl, detect_gh=(kind == "pid"))
    bf = compute_stability_boundary(cl, detect_gh=(kind == "pid"), use_symmetry=False)
    assert bs.info["traced"] == "sector" and bf.info["traced"] == "full"
    for phi in np.linspace(0, 2 * np.pi, 7, endpoint=False) + 0.05:
        rs, rf = (float(np.hypot(*b.point_on_ray(phi)[b.n_states:])) for b in (bs, bf))
        assert abs(rs - rf) < 1e-9
    key = lambda b: sorted((float(c.data["phi"]), c.kind) for c in b.codim2)
    ks, kf = key(bs), key(bf)
    assert [k for _, k in ks] == [k for _, k in kf]
    assert np.max(np.abs(np.array([p for p, _ in ks]) - np.array([p for p, _ in kf]))) < 1e-7
    assert [c.kind for c in bs.codim2].count("GH" if kind == "pid" else "CP") == (6 if kind == "pid" else 3)
    if kind == "pd":
        # the cusp coefficient is invariant under the D3 symmetry (a rotation of the state, orthogonal):
        # the three cusps of the full curve, computed independently, share one c
        cs = [c.data["c"] for c in bf.codim2 if c.kind == "CP"]
        assert len(cs) == 3 and all(np.isfinite(cs)) and abs(cs[0]) > 1e-3
        assert max(cs) - min(cs) < 1e-7 * abs(cs[0])


def test_pd_low_omega_boundary_is_star_shaped(params):
    """PD ω0 = 0.1 (domain ~30x smaller): the engine's fold curve is one closed star-shaped curve with three
    cusps (the 'six cusps, not star-shaped' of the first version was its tracer going round twice)."""
    from cdpr_stability.model import ClosedLoop
    cl = ClosedLoop(params, "pd", 0.1)
    b = compute_stability_boundary(cl)
    assert b.star_shaped and [c.kind for c in b.codim2] == ["CP"] * 3
    for phi in (0.3, 1.2, 2.0):
        orc = ray_oracle(cl, phi, dr=1e-4, tol=1e-12)
        z = b.point_on_ray(phi)
        x, q = z[:b.n_states], z[b.n_states:]
        # the curve point is an exact fold; the oracle accepts Newton residuals up to 1e-9 (absolute),
        # which at this scale (r ≈ 1.4e-3) lets it go ~1e-8 past the fold: compare relatively
        assert np.max(np.abs(cl.rhs(x, q))) < 1e-14 and np.min(np.abs(cl.eigenvalues(x, q))) < 1e-10
        assert abs(float(np.hypot(*q)) - orc.r) < 2e-5 * orc.r
