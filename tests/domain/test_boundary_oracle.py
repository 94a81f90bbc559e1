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
