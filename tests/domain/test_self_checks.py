"""MODEL.md self-checks on rays, with the engine's one-parameter continuation and the oracle."""

import numpy as np

from cdpr_stability.domain import BoundaryKind, continue_ray, ray_oracle, scan_feasibility


def test_first_instability_semi_axes(loops):
    for kind, cl in loops.items():
        for phi in (0.0, np.pi, np.pi / 2, -np.pi / 2):
            rb = continue_ray(cl, phi)
            orc = ray_oracle(cl, phi, tol=1e-9)
            assert abs(rb.first_loss_r - orc.r) < 1e-6
            assert rb.first_loss_kind is orc.kind
            if kind == "pd" and phi == np.pi / 2:
                assert orc.kind is BoundaryKind.BRANCH_POINT and 0.28 < orc.r < 0.33
            else:
                assert 0.1 < orc.r < 0.14, (kind, phi, orc.r)
                assert orc.kind is (BoundaryKind.HOPF if kind == "pid" else BoundaryKind.FOLD)


def test_pid_hopf_supercritical_on_x_axis(loops):
    rb = continue_ray(loops["pid"], 0.0)
    assert rb.first_loss.kind.value == "H" and rb.first_loss.data["l1"] < 0


def test_pd_equilibrium_bends_toward_nearer_winder(loops):
    orc = ray_oracle(loops["pd"], 0.0, tol=1e-8)
    x, y = orc.state[:2]
    # on +x the nearer winder is A1 = (√3/2, 1/2): the equilibrium is pulled up and out
    assert y > 0.05 and x > orc.r


def test_pid_tension_zero_on_triangle_edge(loops):
    s = scan_feasibility(loops["pid"], np.array([0.0]), r_cap=0.7)
    assert abs(s.r_tension[0] - 1 / np.sqrt(3)) < 1e-8


def test_newton_jacobian_fast_for_closed_loop_complex_step_for_subclass(loops):
    """batch Newton: the batched analytic ∂f/∂x for an exact ClosedLoop, the complex step through rhs
    for a subclass (whose rhs may differ from the analytic Jacobian)."""
    from cdpr_stability.domain._batch import batch_jacobian, newton_jacobian
    from cdpr_stability.model import ClosedLoop

    class Damped(ClosedLoop):
        def rhs(self, state, q_ref, *, unilateral=False):
            return super().rhs(state, q_ref, unilateral=unilateral) - 0.5 * np.asarray(state)

    rng = np.random.default_rng(4)
    for cl in loops.values():
        X, Q = rng.uniform(-0.1, 0.1, (30, cl.n_states)), rng.uniform(-0.1, 0.1, (30, 2))
        np.testing.assert_allclose(newton_jacobian(cl, X, Q), batch_jacobian(cl, X, Q), rtol=1e-12, atol=1e-12)
        sub = Damped(cl.params, cl.kind, cl.omega0)
        np.testing.assert_array_equal(newton_jacobian(sub, X, Q), batch_jacobian(sub, X, Q))


def test_pd_scan_finds_the_branch_end_at_the_fold(loops):
    """The scan's end search (K-section of the last bracket) stops at the fold the oracle finds."""
    cl = loops["pd"]
    th = np.array([0.2, 0.75, 1.3, 2.9, -1.0])
    s = scan_feasibility(cl, th, r_cap=0.5, dr=0.01)
    for t, r_end in zip(th, s.r_end):
        orc = ray_oracle(cl, t, tol=1e-11)
        assert orc.kind is BoundaryKind.FOLD
        assert abs(r_end - orc.r) < 1e-7, (t, r_end, orc.r)


def test_boundary_start_is_refined_onto_the_curve_independent_of_rounding(loops):
    """The engine starts from the exact curve point on the start ray: the same (to the curve system's
    rounding floor) whether the model runs its scalar fast path or the numpy formulas (a subclass), although
    the oracle's last stable state near a fold differs by ~√tol between the two."""
    from cdpr_stability.domain.boundary import _refine_start
    from cdpr_stability.domain.symmetry import detect_symmetry
    from cdpr_stability.model import ClosedLoop

    class Generic(ClosedLoop):
        def rhs(self, state, q_ref, *, unilateral=False):
            return super().rhs(state, q_ref, unilateral=unilateral)

    for kind, cl in loops.items():
        curve = "hopf" if kind == "pid" else "fold"
        phi = 0.5 * sum(detect_symmetry(cl).sector)
        ref = Generic(cl.params, cl.kind, cl.omega0)
        outs = []
        for c in (cl, ref):
            info = {}
            st = _refine_start(c, curve, ray_oracle(c, phi, tol=1e-9), info)
            assert info["start_refined"] == 1.0
            outs.append(np.concatenate([st.state, st.q_ref]))
        assert np.max(np.abs(outs[0] - outs[1])) < 1e-10, kind
        assert abs(np.arctan2(outs[0][-1], outs[0][-2]) - phi) < 1e-14     # on the start ray
