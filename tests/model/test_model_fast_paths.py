"""The generated paths of the one closed-loop program (model/equations.py): the scalar-Python fast path
(one real state) against the broadcasting one, both against an independent vector form of the model."""

import numpy as np
import pytest

from cdpr_stability.model import CDPRParams, ClosedLoop, ControllerKind
from cdpr_stability.model.equations import LoopEquations

PARAMS = CDPRParams(m=1.3, inertia=6e-5, b=0.8, c_moy=0.07,
                    winders=((-0.5, -0.3), (0.6, -0.25), (0.05, 0.55)))   # asymmetric: every term matters


def _equations(cl):
    """The closed loop's equations bound afresh from its design (not the instance ``cl`` uses)."""
    p = cl.params
    return LoopEquations(cl.design.gains, p.m, p.inertia, p.radius, p.b, cl.winders)


def _samples(cl, rng, k=20):
    for _ in range(k):
        x = np.concatenate([rng.uniform(-0.25, 0.25, 2), rng.normal(0, 0.5, cl.n_states - 2)])
        yield x, rng.uniform(-0.25, 0.25, 2)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_scalar_functions_equal_reference(kind):
    cl = ClosedLoop(PARAMS, kind, 0.6)
    eq = _equations(cl)
    for x, q in _samples(cl, np.random.default_rng(3)):
        f_ref = eq.rhs(x, q)
        A_ref, B_ref = eq.jacobians(x, q)
        f1 = eq.rhs_floats(x.tolist(), q[0], q[1])
        f2, A, B = cl.fjac_floats(x.tolist(), q[0], q[1])
        sc = 1.0 + np.max(np.abs(A_ref))
        np.testing.assert_allclose(f1, f_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(f_ref))))
        np.testing.assert_allclose(f2, f_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(f_ref))))
        np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-14 * sc)
        np.testing.assert_allclose(B, B_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(B_ref))))
        assert A.shape == A_ref.shape and B.shape == B_ref.shape
        f3, J = eq.fjac_floats(x.tolist(), q[0], q[1])
        np.testing.assert_allclose(f3, f_ref, rtol=0, atol=1e-14 * (1 + np.max(np.abs(f_ref))))
        np.testing.assert_allclose(J, np.hstack([A_ref, B_ref]), rtol=0, atol=1e-14 * (sc + np.max(np.abs(B_ref))))


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_scalar_and_array_forms_agree(kind):
    """The two forms generated from the one program perform the same operations in the same order, but for
    the control law's sums, one matrix product in the array form: they agree to rounding."""
    cl = ClosedLoop(PARAMS, kind, 0.6)
    eq = _equations(cl)
    pts = list(_samples(cl, np.random.default_rng(4), 30))
    X, Q = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    F, (A, B) = eq.rhs(X, Q), eq.jacobians(X, Q)
    np.testing.assert_array_equal(eq.jacobian_state(X, Q), A)
    for i, (x, q) in enumerate(pts):
        f, J = eq.fjac_floats(x.tolist(), q[0], q[1])
        np.testing.assert_array_equal(eq.rhs_floats(x.tolist(), q[0], q[1]), f)
        np.testing.assert_allclose(f, F[i], rtol=0, atol=1e-14 * (1 + np.max(np.abs(F[i]))))
        np.testing.assert_allclose(J, np.hstack([A[i], B[i]]), rtol=0, atol=1e-14 * (1 + np.max(np.abs(J))))
    # the plant's field (reference bound, 6-slot state) is the same program
    field = eq.plant_field((0.01, -0.02))
    for x in X[:5]:
        padded = np.concatenate([x, np.zeros(6 - x.size)])
        got = field(*padded.tolist())
        np.testing.assert_array_equal(got[: x.size], eq.rhs_floats(x.tolist(), 0.01, -0.02))
        assert got[x.size:] == (0.0,) * (6 - x.size)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_closed_loop_routes_one_real_state_to_the_fast_path(kind):
    cl = ClosedLoop(PARAMS, kind, 0.4)
    eq = _equations(cl)
    for x, q in _samples(cl, np.random.default_rng(8), 5):
        f, A, B = cl.rhs_and_jacobians(x, q)
        A_ref, B_ref = eq.jacobians(x, q)
        np.testing.assert_allclose(cl.rhs(x, q), eq.rhs(x, q), rtol=1e-13, atol=1e-15)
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
    np.testing.assert_array_equal(cl.rhs(x, q, unilateral=True), eq.rhs(x, q, unilateral=True))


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
    cl = ClosedLoop(PARAMS, kind, 0.7)
    rng = np.random.default_rng(21)
    pts = list(_samples(cl, rng, 40))
    X, Q = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    A = cl.equations.jacobians(X, Q)[0]
    ref = np.stack([cl.jacobian_state(x, q) for x, q in pts])          # the scalar path, point by point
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
    if kind == "pd":                                     # far beyond the fold, Newton from the centre:
        outcomes = []
        for cl in (fast, ref):
            try:
                outcomes.append(cl.solve_equilibrium(np.array([0.0, -0.9]), guess=np.zeros(fast.n_states)))
            except EquilibriumNotFoundError:
                outcomes.append(None)
        if omega0 >= 0.8:                                # no equilibrium nearby
            assert outcomes == [None, None]
        elif any(o is not None for o in outcomes):
            # at ω0 = 0.1 the gains are weak and the tension stiffness keeps symmetry-broken equilibria near
            # the centre; whether the iteration, which starts on the mirror line, leaves it for one of them is
            # decided by rounding: both versions must then agree on the same true equilibrium
            assert outcomes[0] is not None and outcomes[1] is not None
            np.testing.assert_allclose(outcomes[0], outcomes[1], rtol=0, atol=1e-12)
            assert np.max(np.abs(fast.rhs(outcomes[0], np.array([0.0, -0.9])))) < 1e-14


def _rhs_vector_form(state, q_ref, g, m, inertia, radius, b, winders, unilateral=False):
    """The closed-loop rhs in its vector form (the reference for the generated, component-wise array form)."""
    state, q_ref = np.asarray(state), np.asarray(q_ref)
    q, v = state[..., 0:2], state[..., 2:4]
    # the control law as the matrix products it is: Γ = (Γ_c + Kr q_r) + [Kp Kd (Ki)] x
    K = np.vstack([g.Kp.T, g.Kd.T] + ([g.Ki.T] if g.Ki is not None else []))
    gam = (g.gamma_c + q_ref @ np.ascontiguousarray(g.Kr.T)) + state @ K
    if unilateral:
        gam = np.maximum(gam, 0.0)
    diff = q[..., None, :] - winders
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    u = diff / d[..., None]
    uv = np.sum(u * v[..., None, :], axis=-1)
    c = (np.sum(v * v, axis=-1)[..., None] - uv * uv) / (radius * d)
    # h = −Jᵀ(I c + Γ) − b q̇ and M = m I₂ + I JᵀJ, with J = [u_kᵀ/R]
    h = -np.sum(u * ((inertia * c + gam) / radius)[..., None], axis=-2) - b * v
    M = m * np.eye(2) + (inertia / (radius * radius)) * np.sum(u[..., :, :, None] * u[..., :, None, :], axis=-3)
    det = M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 0, 1]
    adj_h = np.stack([M[..., 1, 1] * h[..., 0] - M[..., 0, 1] * h[..., 1],
                      M[..., 0, 0] * h[..., 1] - M[..., 0, 1] * h[..., 0]], axis=-1)
    parts = [v, adj_h / det[..., None]] + ([q - q_ref] if g.Ki is not None else [])
    return np.concatenate(parts, axis=-1)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_array_rhs_equals_the_vector_form(kind):
    cl = ClosedLoop(PARAMS, kind, 0.7)
    g, phys, W = cl.design.gains, (PARAMS.m, PARAMS.inertia, PARAMS.radius, PARAMS.b), cl.winders
    eq = _equations(cl)
    rng = np.random.default_rng(13)
    n = cl.n_states
    for shape in [(n,), (40, n), (5, 3, n)]:
        X = rng.normal(size=shape) * 0.2
        Q = rng.normal(size=shape[:-1] + (2,)) * 0.2
        for Xc, uni in ((X, False), (X, True), (X + 1e-30j * rng.normal(size=shape), False)):
            got, ref = eq.rhs(Xc, Q, unilateral=uni), _rhs_vector_form(Xc, Q, g, *phys, W, uni)
            assert got.shape == ref.shape and got.dtype == ref.dtype
            if len(shape) > 1:
                np.testing.assert_array_equal(got, ref)        # batches: bit for bit
            np.testing.assert_allclose(got.real, ref.real, rtol=1e-15, atol=1e-300)
            np.testing.assert_allclose(got.imag, ref.imag, rtol=1e-14, atol=1e-300)
