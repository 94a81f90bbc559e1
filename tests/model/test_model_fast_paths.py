"""The scalar-Python fast path (one real state) against the broadcasting reference formulas."""

import numpy as np
import pytest

from cdpr_stability.model import CDPRParams, ClosedLoop, ControllerKind
from cdpr_stability.model.closed_loop import jacobians_raw, rhs_raw
from cdpr_stability.model.fast_paths import cable_table, fjac_flat, fjac_scalar, rhs_scalar

PARAMS = CDPRParams(m=1.3, inertia=6e-5, b=0.8, c_moy=0.07,
                    winders=((-0.5, -0.3), (0.6, -0.25), (0.05, 0.55)))   # asymmetric: every term matters


def _samples(cl, rng, k=20):
    for _ in range(k):
        x = np.concatenate([rng.uniform(-0.25, 0.25, 2), rng.normal(0, 0.5, cl.n_states - 2)])
        yield x, rng.uniform(-0.25, 0.25, 2)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_scalar_functions_equal_reference(kind):
    cl = ClosedLoop(PARAMS, kind, 0.6)
    g = cl.design.gains
    tab = cable_table(g, cl.winders)
    phys = (PARAMS.m, PARAMS.inertia, PARAMS.radius, PARAMS.b)
    for x, q in _samples(cl, np.random.default_rng(3)):
        f_ref = rhs_raw(x, q, g, *phys, cl.winders)
        A_ref, B_ref = jacobians_raw(x, q, g, *phys, cl.winders)
        f1 = rhs_scalar(x.tolist(), q[0], q[1], tab, *phys, kind is ControllerKind.PID)
        f2, A, B = fjac_scalar(x.tolist(), q[0], q[1], tab, *phys, kind is ControllerKind.PID)
        sc = 1.0 + np.max(np.abs(A_ref))
        np.testing.assert_allclose(f1, f_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(f_ref))))
        np.testing.assert_allclose(f2, f_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(f_ref))))
        np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-14 * sc)
        np.testing.assert_allclose(B, B_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(B_ref))))
        assert A.shape == A_ref.shape and B.shape == B_ref.shape
        f3, J = fjac_flat(x.tolist(), q[0], q[1], tab, *phys, kind is ControllerKind.PID)
        np.testing.assert_allclose(f3, f_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(f_ref))))
        np.testing.assert_allclose(J, np.hstack([A_ref, B_ref]), rtol=0, atol=1e-14 * (sc + np.max(np.abs(B_ref))))


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_closed_loop_routes_one_real_state_to_the_fast_path(kind):
    cl = ClosedLoop(PARAMS, kind, 0.4)
    g, phys = cl.design.gains, (PARAMS.m, PARAMS.inertia, PARAMS.radius, PARAMS.b)
    for x, q in _samples(cl, np.random.default_rng(8), 5):
        f, A, B = cl.rhs_and_jacobians(x, q)
        A_ref, B_ref = jacobians_raw(x, q, g, *phys, cl.winders)
        np.testing.assert_allclose(cl.rhs(x, q), rhs_raw(x, q, g, *phys, cl.winders), rtol=1e-13, atol=1e-15)
        np.testing.assert_array_equal(f, cl.rhs(x, q))
        np.testing.assert_array_equal(A, cl.jacobian_state(x, q))
        np.testing.assert_array_equal(B, cl.jacobian_reference(x, q))
        np.testing.assert_allclose(A, A_ref, rtol=1e-13, atol=1e-14)
        # complex / batched arguments still take the reference formulas (complex step, broadcasting)
        xc = x.astype(complex)
        xc[0] += 1e-30j
        np.testing.assert_allclose(cl.rhs(xc, q).imag / 1e-30, A[:, 0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(cl.rhs(np.stack([x, x]), q)[1], cl.rhs(x, q), rtol=1e-13, atol=1e-15)
    # unilateral cables: max(Γ, 0), never the fast path
    x = np.zeros(cl.n_states)
    x[0:2] = (0.0, 0.45)
    q = np.array([0.0, -0.4])
    np.testing.assert_array_equal(cl.rhs(x, q, unilateral=True),
                                  rhs_raw(x, q, g, *phys, cl.winders, unilateral=True))


def test_subclass_overriding_rhs_is_honoured_by_rhs_and_jacobians():
    class Damped(ClosedLoop):
        def rhs(self, state, q_ref, *, unilateral=False):
            return super().rhs(state, q_ref, unilateral=unilateral) - 0.5 * np.asarray(state)

    cl = Damped(PARAMS, "pd", 0.5)
    x, q = np.array([0.01, 0.02, 0.1, -0.1]), np.array([0.03, 0.0])
    f, A, B = cl.rhs_and_jacobians(x, q)
    np.testing.assert_array_equal(f, cl.rhs(x, q))
    np.testing.assert_array_equal(A, cl.jacobian_state(x, q))


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_batched_state_jacobian_equals_reference(kind):
    from cdpr_stability.model.fast_paths import jacobian_state_batch

    cl = ClosedLoop(PARAMS, kind, 0.7)
    g, phys = cl.design.gains, (PARAMS.m, PARAMS.inertia, PARAMS.radius, PARAMS.b)
    rng = np.random.default_rng(21)
    pts = list(_samples(cl, rng, 40))
    X, Q = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    A = jacobian_state_batch(X, Q, g, cl.winders, *phys)
    ref = np.stack([jacobians_raw(x, q, g, *phys, cl.winders)[0] for x, q in pts])
    assert A.shape == ref.shape
    np.testing.assert_allclose(A, ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(ref))))


class _Generic(ClosedLoop):
    """The same closed loop through the generic (numpy) code paths: rhs is overridden (identically)."""

    def rhs(self, state, q_ref, *, unilateral=False):
        return super().rhs(state, q_ref, unilateral=unilateral)


@pytest.mark.parametrize("kind,omega0", [("pd", 0.8), ("pid", 0.5), ("pd", 0.1)])
def test_scalar_newton_equals_generic_newton(kind, omega0):
    from cdpr_stability.model import EquilibriumNotFoundError

    fast, ref = ClosedLoop(CDPRParams(), kind, omega0), _Generic(CDPRParams(), kind, omega0)
    scale = 0.15 * min(1.0, omega0 / 0.8) ** 2
    for q in np.random.default_rng(2).uniform(-scale, scale, (10, 2)):
        try:
            x_ref = ref.solve_equilibrium(q)
        except EquilibriumNotFoundError:
            with pytest.raises(EquilibriumNotFoundError):
                fast.solve_equilibrium(q)
            continue
        x = fast.solve_equilibrium(q)
        assert isinstance(x, np.ndarray) and x.shape == x_ref.shape
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-13)
    if kind == "pd":                                     # far beyond the fold: no equilibrium nearby
        for cl in (fast, ref):
            with pytest.raises(EquilibriumNotFoundError):
                cl.solve_equilibrium(np.array([0.0, -0.9]), guess=np.zeros(fast.n_states))


def _rhs_vector_form(state, q_ref, g, m, inertia, radius, b, winders, unilateral=False):
    """The closed-loop rhs in its vector form (the reference for the component-wise rhs_raw)."""
    from cdpr_stability.model.closed_loop import torques_raw
    from cdpr_stability.model.plant import _solve_mass

    state, q_ref = np.asarray(state), np.asarray(q_ref)
    q, v = state[..., 0:2], state[..., 2:4]
    gam = torques_raw(state, q_ref, g)
    if unilateral:
        gam = np.maximum(gam, 0.0)
    diff = q[..., None, :] - winders
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    u = diff / d[..., None]
    uv = np.sum(u * v[..., None, :], axis=-1)
    c = (np.sum(v * v, axis=-1)[..., None] - uv * uv) / (radius * d)
    J = u / radius
    h = -np.sum(J * (inertia * c + gam)[..., None], axis=-2) - b * v
    parts = [v, _solve_mass(m, inertia, J, h)] + ([q - q_ref] if g.Ki is not None else [])
    return np.concatenate(parts, axis=-1)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_rhs_raw_equals_the_vector_form(kind):
    cl = ClosedLoop(PARAMS, kind, 0.7)
    g, phys, W = cl.design.gains, (PARAMS.m, PARAMS.inertia, PARAMS.radius, PARAMS.b), cl.winders
    rng = np.random.default_rng(13)
    n = cl.n_states
    for shape in [(n,), (40, n), (5, 3, n)]:
        X = rng.normal(size=shape) * 0.2
        Q = rng.normal(size=shape[:-1] + (2,)) * 0.2
        for Xc, uni in ((X, False), (X, True), (X + 1e-30j * rng.normal(size=shape), False)):
            got, ref = rhs_raw(Xc, Q, g, *phys, W, uni), _rhs_vector_form(Xc, Q, g, *phys, W, uni)
            assert got.shape == ref.shape and got.dtype == ref.dtype
            if len(shape) > 1:
                np.testing.assert_array_equal(got, ref)        # batches: bit for bit
            np.testing.assert_allclose(got.real, ref.real, rtol=1e-15, atol=1e-300)
            np.testing.assert_allclose(got.imag, ref.imag, rtol=1e-14, atol=1e-300)
