"""The generic parametrised vector field used by the continuation engine."""

import numpy as np
import pytest

from cdpr_stability.model import PARAM_NAMES, CDPRParams, ClosedLoop, ControllerKind, vector_field


def test_param_names_and_vector():
    vf = vector_field("pd", CDPRParams())
    assert vf.param_names == ("x_r", "y_r", "omega0", "m", "inertia", "radius", "b", "xi", "c_moy") == PARAM_NAMES
    p = vf.param_vector((0.1, -0.2), 0.8)
    np.testing.assert_allclose(p, [0.1, -0.2, 0.8, 1.0, 50e-6, 0.05, 0.7, 0.7, 0.05])
    assert vf.params_from_vector(p) == CDPRParams()
    assert vf.n_states == 4 and vector_field("pid").n_states == 6


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_matches_closed_loop(kind):
    params = CDPRParams(m=1.3, c_moy=0.07)
    vf = vector_field(kind, params)
    cl = ClosedLoop(params, kind, 0.6)
    rng = np.random.default_rng(7)
    x = rng.uniform(-0.2, 0.2, cl.n_states)
    qr = np.array([0.04, 0.09])
    p = vf.param_vector(qr, 0.6)
    np.testing.assert_allclose(vf.f(x, p), cl.rhs(x, qr), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(vf.jac_x(x, p), cl.jacobian_state(x, qr), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_jac_p_matches_central_differences(kind):
    vf = vector_field(kind)
    rng = np.random.default_rng(11)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-0.25, 0.25, 2), rng.normal(0, 0.3, vf.n_states - 2)])
        p = vf.param_vector(rng.uniform(-0.2, 0.2, 2), rng.uniform(0.2, 1.0))
        p[3:] *= rng.uniform(0.8, 1.2, 6)  # off the defaults, so every parameter matters
        Jp = vf.jac_p(x, p)
        assert Jp.shape == (vf.n_states, 9)
        for j in range(9):
            h = 1e-5 * max(abs(p[j]), 1e-2)  # relative step: inertia is 5e-5
            e = np.zeros(9)
            e[j] = h
            fd = (vf.f(x, p + e) - vf.f(x, p - e)) / (2 * h)
            np.testing.assert_allclose(Jp[:, j], fd, rtol=1e-5, atol=1e-8 * (1 + np.max(np.abs(fd))),
                                       err_msg=PARAM_NAMES[j])


def test_jac_x_matches_finite_differences():
    vf = vector_field("pid")
    x = np.array([0.12, -0.05, 0.2, 0.1, 0.3, -0.4])
    p = vf.param_vector((0.1, 0.0), 0.5)
    h = 1e-6
    fd = np.stack([(vf.f(x + h * e, p) - vf.f(x - h * e, p)) / (2 * h) for e in np.eye(6)], axis=1)
    np.testing.assert_allclose(vf.jac_x(x, p), fd, rtol=1e-6, atol=1e-7)


def test_design_is_cached_per_parameter_tuple():
    vf = vector_field("pd")
    p = vf.param_vector((0.0, 0.0), 0.8)
    x = np.zeros(4)
    vf.f(x, p)
    g = vf.gains(p)
    p2 = p.copy()
    p2[0:2] = (0.1, 0.2)  # reference moves, design stays
    assert vf.gains(p2) is g
    p2[2] = 0.5
    assert vf.gains(p2) is not g


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_jac_p_free_columns_equal_full(kind):
    vf = vector_field(kind)
    rng = np.random.default_rng(5)
    x = rng.uniform(-0.2, 0.2, vf.n_states)
    p = vf.param_vector((0.05, -0.08), 0.7)
    full = vf.jac_p(x, p)
    for free in ([0, 1], [2], [1, 5, 8], [8, 0]):
        np.testing.assert_array_equal(vf.jac_p(x, p, free=free), full[:, free])
    # cached designs stay valid at another state / reference (only p[2:] keys the design)
    x2, p2 = x + 0.01, p.copy()
    p2[0:2] = (0.1, 0.1)
    np.testing.assert_allclose(vf.jac_p(x2, p2, free=[2, 4]), vector_field(kind).jac_p(x2, p2)[:, [2, 4]],
                               rtol=1e-13, atol=1e-13)


def test_jac_x_is_a_fresh_array():
    vf = vector_field("pid")
    x, p = np.full(6, 0.01), vf.param_vector((0.1, 0.0), 0.5)
    A = vf.jac_x(x, p)
    A[:] = 0.0
    assert np.any(vf.jac_x(x, p) != 0.0)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_fast_jacobians_equal_the_array_jacobians(kind):
    vf = vector_field(kind, CDPRParams(m=1.2, b=0.6))
    rng = np.random.default_rng(21)
    for _ in range(20):
        x = np.concatenate([rng.uniform(-0.25, 0.25, 2), rng.normal(0, 0.5, vf.n_states - 2)])
        p = vf.param_vector(rng.uniform(-0.2, 0.2, 2), rng.uniform(0.3, 1.5))
        A, B = vf.equations(p).jacobians(x, p[0:2])
        np.testing.assert_allclose(vf.jac_x(x, p), A, rtol=1e-12, atol=1e-12 * np.max(np.abs(A)))
        np.testing.assert_allclose(vf.jac_p(x, p, free=[0, 1]), B, rtol=1e-12, atol=1e-12 * np.max(np.abs(B)))


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_fast_rhs_equals_the_array_rhs(kind):
    vf = vector_field(kind, CDPRParams(m=1.2, b=0.6))
    rng = np.random.default_rng(22)
    for _ in range(20):
        x = np.concatenate([rng.uniform(-0.25, 0.25, 2), rng.normal(0, 0.5, vf.n_states - 2)])
        p = vf.param_vector(rng.uniform(-0.2, 0.2, 2), rng.uniform(0.3, 1.5))
        ref = vf.equations(p).rhs(x[None], p[0:2])[0]
        np.testing.assert_allclose(vf.f(x, p), ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(ref)))
    # batched states still go through the array path
    X = np.stack([x, 2 * x])
    np.testing.assert_allclose(vf.f(X, p)[1], vf.f(2 * x, p), rtol=1e-13, atol=1e-15)
