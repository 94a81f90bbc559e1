"""Cable geometry: Jacobian rows, J̇q̇, workspace tests."""

import math

import numpy as np

from cdpr_stability.model import (CDPRParams, cable_vectors, distance_to_boundary, edge_distances, inside_workspace,
                                  jdot_qdot, kinematic_jacobian)

W = CDPRParams().winders_array
R = 0.05


def test_jacobian_is_gradient_of_theta():
    q = np.array([0.13, -0.21])
    J = kinematic_jacobian(q, W, R)
    h = 1e-7
    num = np.stack([(cable_vectors(q + h * e, W)[0] - cable_vectors(q - h * e, W)[0]) / (2 * h * R)
                    for e in np.eye(2)], axis=1)
    np.testing.assert_allclose(J, num, atol=1e-7)


def test_jdot_qdot_is_time_derivative_of_J():
    q, v = np.array([0.1, 0.2]), np.array([0.3, -0.4])
    h = 1e-6
    jd = (kinematic_jacobian(q + h * v, W, R) - kinematic_jacobian(q - h * v, W, R)) / (2 * h) @ v
    np.testing.assert_allclose(jdot_qdot(q, v, W, R), jd, rtol=1e-7)


def test_geometry_broadcasts():
    qs = np.random.default_rng(1).uniform(-0.3, 0.3, (5, 4, 2))
    d, u = cable_vectors(qs, W)
    assert d.shape == (5, 4, 3) and u.shape == (5, 4, 3, 2)
    np.testing.assert_allclose(np.sum(u * u, axis=-1), 1.0)
    assert edge_distances(qs, W).shape == (5, 4, 3)


def test_workspace():
    assert inside_workspace((0.0, 0.0), W)
    assert math.isclose(float(distance_to_boundary((0.0, 0.0), W)), 0.5)
    assert not inside_workspace((0.0, 0.0), W, margin=0.6)
    x_edge = 1 / math.sqrt(3)
    assert inside_workspace((x_edge - 1e-9, 0.0), W)
    assert not inside_workspace((x_edge, 0.0), W)
    assert not inside_workspace((0.0, 0.6), W)
    assert not inside_workspace(W[0], W)
    # Entry k is the edge opposite A_k: the +x edge A1A3 is opposite A2.
    e = edge_distances((x_edge, 0.0), W)
    assert abs(e[1]) < 1e-12 and e[0] > 0 and e[2] > 0
    np.testing.assert_array_equal(inside_workspace(np.array([[0.0, 0.0], [1.0, 1.0]]), W), [True, False])
