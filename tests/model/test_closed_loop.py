"""Closed-loop dynamics: designed poles, Jacobians, symmetry, equilibria, tensions."""

import math

import numpy as np
import pytest

from cdpr_stability.model import (CDPRParams, ClosedLoop, ControllerKind, EquilibriumNotFoundError,
                                  plant_acceleration, rotation_matrix)

P = CDPRParams()
ZERO = np.zeros(2)


def _cs_jac(fun, x, h=1e-30):
    """Complex-step Jacobian of fun at x."""
    cols = []
    for j in range(x.size):
        xc = x.astype(complex)
        xc[j] += 1j * h
        cols.append(np.imag(fun(xc)) / h)
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("kind", list(ControllerKind))
@pytest.mark.parametrize("omega0", [0.1, 0.5, 0.8, 1.0, 2.0])
def test_centre_has_designed_poles(kind, omega0, same_spectrum):
    cl = ClosedLoop(P, kind, omega0)
    x = cl.solve_equilibrium(ZERO)
    np.testing.assert_allclose(x, 0.0, atol=1e-12)  # centre, at rest, zero integral
    np.testing.assert_allclose(cl.rhs(np.zeros(cl.n_states), ZERO), 0.0, atol=1e-15)
    eig = cl.eigenvalues(np.zeros(cl.n_states), ZERO)
    xi = P.xi
    pair = [complex(-xi * omega0, s * omega0 * math.sqrt(1 - xi**2)) for s in (1, -1)]
    expected = pair * 2 + ([complex(-xi * omega0)] * 2 if kind is ControllerKind.PID else [])
    same_spectrum(eig, expected, 1e-10)
    same_spectrum(cl.design.designed_poles(), expected, 1e-12)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_analytic_jacobians_match_complex_step(kind):
    cl = ClosedLoop(P, kind, 0.7)
    rng = np.random.default_rng(42)
    for _ in range(20):
        x = np.concatenate([rng.uniform(-0.3, 0.3, 2), rng.normal(0, 0.5, cl.n_states - 2)])
        r = rng.uniform(-0.3, 0.3, 2)
        A, B = cl.jacobians(x, r)
        np.testing.assert_allclose(A, _cs_jac(lambda z: cl.rhs(z, r), x), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(B, _cs_jac(lambda z: cl.rhs(x, z), r), rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(A, cl.jacobian_state(x, r))
        np.testing.assert_array_equal(B, cl.jacobian_reference(x, r))
        # And against central differences (the complex step itself is checked independently).
        h = 1e-6
        fd = np.stack([(cl.rhs(x + h * e, r) - cl.rhs(x - h * e, r)) / (2 * h) for e in np.eye(x.size)], axis=1)
        np.testing.assert_allclose(A, fd, rtol=1e-6, atol=1e-7)


def test_rhs_broadcasts():
    cl = ClosedLoop(P, "pid", 0.5)
    rng = np.random.default_rng(3)
    xs = rng.uniform(-0.2, 0.2, (7, 6))
    r = np.array([0.05, -0.02])
    batch = cl.rhs(xs, r)
    np.testing.assert_allclose(batch, np.stack([cl.rhs(x, r) for x in xs]), rtol=1e-14, atol=1e-15)
    assert cl.winding_torques(xs, r).shape == (7, 3)


MIRROR = np.diag([-1.0, 1.0])


@pytest.mark.parametrize("transform", [rotation_matrix(2 * math.pi / 3), rotation_matrix(-2 * math.pi / 3), MIRROR,
                                       MIRROR @ rotation_matrix(2 * math.pi / 3)])
@pytest.mark.parametrize("kind,omega0", [("pd", 0.8), ("pid", 0.5)])
def test_dihedral_symmetry(transform, kind, omega0, same_spectrum):
    cl = ClosedLoop(P, kind, omega0)
    qr = np.array([0.07, 0.03])
    x = cl.solve_equilibrium(qr)
    qr2 = transform @ qr
    x2 = cl.solve_equilibrium(qr2)
    T = np.kron(np.eye(cl.n_states // 2), transform)  # positions, velocities, integrals all transform alike
    np.testing.assert_allclose(x2, T @ x, atol=1e-10)
    same_spectrum(cl.eigenvalues(x2, qr2), cl.eigenvalues(x, qr), 1e-9)


def test_constant_tension_alone_makes_the_centre_stable():
    """Γ = C_moy·1 without controller: centre is an equilibrium and its linearisation is stable."""
    gam = P.c_moy * np.ones(3)

    def f(s):
        return np.concatenate([s[2:4], plant_acceleration(P, s[0:2], s[2:4], gam)])

    s0 = np.zeros(4)
    np.testing.assert_allclose(f(s0), 0.0, atol=1e-15)
    eig = np.linalg.eigvals(_cs_jac(f, s0))
    assert np.all(eig.real < 0)
    # The position block is −M0⁻¹ K0 with the tension stiffness K0 = 1.5 (C_moy/R) I₂.
    m0 = P.m + 1.5 * P.inertia / P.radius**2
    K = -_cs_jac(f, s0)[2:4, 0:2] * m0
    np.testing.assert_allclose(K, 1.5 * P.c_moy / P.radius * np.eye(2), atol=1e-12)


def test_pushing_cables_would_be_unstable():
    """The paper's +JᵀΓ sign (cables push) makes the centre a saddle: confirms the sign correction."""
    gam = -P.c_moy * np.ones(3)  # same magnitude, opposite sign = pushing
    def f(s):
        return np.concatenate([s[2:4], plant_acceleration(P, s[0:2], s[2:4], gam)])
    assert np.max(np.linalg.eigvals(_cs_jac(f, np.zeros(4))).real) > 0


def test_pd_equilibrium_bends_toward_nearer_winder():
    cl = ClosedLoop(P, "pd", 0.8)
    w = P.winders_array
    for xr in (0.02, 0.05, 0.1):
        qr = np.array([xr, 0.0])
        q = cl.solve_equilibrium(qr)[:2]
        assert q[1] > 0.0  # off the ray...
        near = w[np.argmin(np.sum((w - qr) ** 2, axis=1))]
        np.testing.assert_allclose(near, w[0])
        assert np.dot(q - qr, near - qr) > 0.0  # ...toward A1, the nearer winder
    # Bending grows with the distance from the centre.
    ys = [cl.solve_equilibrium((xr, 0.0))[1] for xr in (0.02, 0.05, 0.1)]
    assert ys[0] < ys[1] < ys[2]
    # On the +y symmetry axis the equilibrium stays on the axis.
    q = cl.solve_equilibrium((0.0, 0.08))[:2]
    assert abs(q[0]) < 1e-12 and q[1] != pytest.approx(0.08)


def test_pid_equilibrium_is_reference_and_guess_is_exact():
    cl = ClosedLoop(P, "pid", 0.5)
    for qr in [(0.1, 0.0), (-0.2, 0.1), (0.05, -0.3)]:
        x = cl.equilibrium_guess(qr)
        np.testing.assert_allclose(cl.rhs(x, qr), 0.0, atol=1e-13)
        np.testing.assert_allclose(x[:4], [*qr, 0, 0])


def test_pid_tension_changes_sign_at_the_triangle_edge():
    cl = ClosedLoop(P, "pid", 0.5)
    x_edge = 1 / math.sqrt(3)
    t_in = cl.cable_tensions(cl.equilibrium_guess((x_edge - 0.01, 0.0)), (x_edge - 0.01, 0.0))
    t_on = cl.cable_tensions(cl.equilibrium_guess((x_edge, 0.0)), (x_edge, 0.0))
    t_out = cl.cable_tensions(cl.equilibrium_guess((x_edge + 0.01, 0.0)), (x_edge + 0.01, 0.0))
    # Cable 2 (winder A2, opposite the edge A1A3) is the one that goes slack.
    assert np.all(t_in > 0)
    assert abs(t_on[1]) < 1e-9
    assert t_out[1] < 0 and t_out[0] > 0 and t_out[2] > 0


def test_tensions_are_torques_over_radius():
    cl = ClosedLoop(P, "pd", 0.8)
    x = np.array([0.1, 0.05, 0.2, -0.1])
    np.testing.assert_allclose(cl.cable_tensions(x, ZERO), cl.winding_torques(x, ZERO) / P.radius)
    np.testing.assert_allclose(cl.winding_torques(np.zeros(4), ZERO), P.c_moy)


def test_unilateral_cable_carries_no_negative_tension():
    cl = ClosedLoop(P, "pd", 0.8)
    x = np.array([0.0, 0.0, 6.0, 0.0])  # fast motion: the damping term commands a negative torque
    qr = ZERO
    gam = cl.winding_torques(x, qr)
    assert np.any(gam < 0)
    clipped = cl.winding_torques(x, qr, unilateral=True)
    np.testing.assert_array_equal(clipped, np.maximum(gam, 0.0))
    assert np.all(cl.cable_tensions(x, qr, unilateral=True)[gam < 0] == 0.0)
    a = plant_acceleration(P, x[:2], x[2:], np.maximum(gam, 0.0))
    np.testing.assert_allclose(cl.rhs(x, qr, unilateral=True)[2:4], a, rtol=1e-14)
    assert not np.allclose(cl.rhs(x, qr)[2:4], a)


def test_solve_equilibrium_failure_is_typed():
    cl = ClosedLoop(P, "pd", 0.8)
    with pytest.raises(EquilibriumNotFoundError) as exc:
        cl.solve_equilibrium((0.3, 0.0), max_iter=3)
    assert exc.value.last_state is not None


def test_pid_loses_stability_by_hopf_on_the_x_ray():
    """MODEL.md: first loss of stability at |q_r| ≈ 0.1–0.14, by a Hopf (complex pair) for the PID."""
    cl = ClosedLoop(P, "pid", 0.5)
    stable = cl.eigenvalues(cl.equilibrium_guess((0.1, 0.0)), (0.1, 0.0))
    unstable = cl.eigenvalues(cl.equilibrium_guess((0.14, 0.0)), (0.14, 0.0))
    assert np.max(stable.real) < 0
    lead = unstable[np.argmax(unstable.real)]
    assert lead.real > 0 and abs(lead.imag) > 0.1


def test_pd_equilibrium_branch_folds_on_the_x_ray():
    """Following the PD equilibrium along +x, it stays stable up to 0.1 and ceases to exist (fold)
    before 0.14: natural-parameter Newton continuation cannot pass it."""
    cl = ClosedLoop(P, "pd", 0.8)
    x = np.zeros(4)
    last_ok = 0.0
    for xr in np.arange(0.002, 0.14, 0.002):
        try:
            x = cl.solve_equilibrium((xr, 0.0), x)
        except EquilibriumNotFoundError:
            break
        if xr <= 0.1:
            assert np.max(cl.eigenvalues(x, (xr, 0.0)).real) < 0
        last_ok = xr
    assert 0.1 < last_ok < 0.138
