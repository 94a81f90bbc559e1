"""CDPRVectorField.f_and_jacobians against the separate f / jac_x / jac_p (and the ray problem's
combined callback against its separate ones)."""

import numpy as np
import pytest

from cdpr_stability.model import ClosedLoop, ControllerKind, vector_field


def _point(vf, rng):
    x = np.concatenate([rng.uniform(-0.2, 0.2, 2), rng.normal(0, 0.3, vf.n_states - 2)])
    p = vf.param_vector(rng.uniform(-0.15, 0.15, 2), rng.uniform(0.3, 0.9))
    p[3:] *= rng.uniform(0.9, 1.1, 6)
    return x, p


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_matches_separate_methods(kind):
    vf = vector_field(kind)
    ref = vector_field(kind)            # a separate instance: no shared caches
    rng = np.random.default_rng(5)
    for _ in range(4):
        x, p = _point(vf, rng)
        for free in (None, [0], [1], [0, 1], [1, 0], [2], [5, 0], [8, 3, 1]):
            f, A, P = vf.f_and_jacobians(x, p, free)
            np.testing.assert_allclose(f, ref.f(x, p), rtol=0, atol=1e-15)
            np.testing.assert_allclose(A, ref.jac_x(x, p), rtol=1e-14, atol=1e-15)
            cols = list(range(9)) if free is None else free
            np.testing.assert_allclose(P, ref.jac_p(x, p)[:, cols], rtol=1e-13, atol=1e-15)
            assert f.shape == (vf.n_states,) and A.shape == (vf.n_states,) * 2 and P.shape == (vf.n_states, len(cols))


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_matches_closed_loop_jacobians(kind):
    """Independent reference: the broadcasting closed loop's analytic Jacobians."""
    vf = vector_field(kind)
    cl = ClosedLoop(vf.base_params, kind, 0.6)
    x = np.linspace(-0.1, 0.1, vf.n_states)
    qr = np.array([0.03, -0.05])
    f, A, P = vf.f_and_jacobians(x, vf.param_vector(qr, 0.6), [0, 1])
    np.testing.assert_allclose(f, cl.rhs(x, qr), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(A, cl.jacobian_state(x, qr), rtol=1e-13, atol=1e-14)
    h = 1e-6
    fd = np.stack([(cl.rhs(x, qr + h * e) - cl.rhs(x, qr - h * e)) / (2 * h) for e in np.eye(2)], axis=1)
    np.testing.assert_allclose(P, fd, rtol=1e-6, atol=1e-8)


def test_caches_stay_consistent():
    vf = vector_field("pid")
    ref = vector_field("pid")
    rng = np.random.default_rng(9)
    x, p = _point(vf, rng)
    f, A, P = vf.f_and_jacobians(x, p, [0])
    A[:] = 7.0                          # the caller owns the returned arrays
    P[:] = 7.0
    np.testing.assert_allclose(vf.jac_x(x, p), ref.jac_x(x, p), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(vf.jac_p(x, p, free=[0, 1]), ref.jac_p(x, p, free=[0, 1]), rtol=1e-14, atol=1e-15)
    # a new physical parameter tuple is not served the last one's cable table
    p2 = p.copy()
    p2[3] *= 1.3
    np.testing.assert_allclose(vf.f(x, p2), ref.f(x, p2), rtol=0, atol=1e-15)
    np.testing.assert_allclose(vf.f_and_jacobians(x, p2, [0])[1], ref.jac_x(x, p2), rtol=1e-14, atol=1e-15)


def test_other_argument_types():
    vf = vector_field("pd")
    x = np.array([0.05, -0.02, 0.1, 0.0])
    p = vf.param_vector((0.04, 0.02), 0.8)
    f, A, P = vf.f_and_jacobians(x, p, [0, 2])
    for xx, pp in ((x.tolist(), p.tolist()), (np.vstack([x, x])[1], p), (x, p.tolist())):
        f2, A2, P2 = vf.f_and_jacobians(xx, pp, [0, 2])
        np.testing.assert_allclose(f2, f, rtol=0, atol=1e-15)
        np.testing.assert_allclose(A2, A, rtol=0, atol=1e-15)
        np.testing.assert_allclose(P2, P, rtol=0, atol=1e-15)
    f3, A3, P3 = vf.f_and_jacobians(x.astype(np.float32), p.astype(np.float32), [0, 2])   # converted to float64
    np.testing.assert_allclose(f3, vf.f(x.astype(np.float32), p.astype(np.float32)), rtol=0, atol=1e-15)
    assert f3.dtype == A3.dtype == P3.dtype == np.float64


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_ray_problem_combined_callback(kind):
    from cdpr_stability.domain.problems import RayProblem

    class Counted(RayProblem):
        calls = 0

        def f_and_jacobians(self, x, p, free=None):
            Counted.calls += 1
            return super().f_and_jacobians(x, p, free)

    cl = ClosedLoop(vector_field(kind).base_params, kind, 0.6)
    rp = Counted(cl, 0.7)
    pb = rp.problem(r0=0.05)
    x = np.linspace(-0.05, 0.05, cl.n_states)
    p = pb.p0.copy()
    for idx in ([0], [1], [0, 1], [2, 0], list(range(9))):
        f, A, P = rp.f_and_jacobians(x, p, idx)
        np.testing.assert_allclose(f, pb.f(x, p), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(A, rp.jac_x(x, p), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(P, np.asarray(rp.jac_p(x, p))[:, idx], rtol=1e-12, atol=1e-15)
        # the engine's problem is given the combined callback: one call of it serves its values unchanged
        before = Counted.calls
        for got, want in zip(pb.f_and_jacobians(x, p, idx), (f, A, P)):
            np.testing.assert_array_equal(got, want)
        assert Counted.calls == before + 1
