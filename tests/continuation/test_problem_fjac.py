"""ContinuationProblem's combined ``f_and_jacobians`` callback (AUTO's FUNC with IJAC = 1).

References: the analytic Brusselator / Lorenz formulas written out here, a problem built from ``f``
alone (complex-step Jacobians) and a problem with the separate ``jac_x`` / ``jac_p`` callbacks."""

import numpy as np
import pytest

from cdpr_stability.continuation import ContinuationProblem, ContinuationSettings, continue_equilibrium
from cdpr_stability.continuation.errors import ProblemDefinitionError


def bru_f(u, p):                     # p = (a, b)
    x, y = u
    a, b = p
    return np.array([a - (b + 1) * x + x * x * y, b * x - x * x * y])


def bru_jx(u, p):
    x, y = u
    b = p[1]
    return np.array([[-(b + 1) + 2 * x * y, x * x], [b - 2 * x * y, -x * x]])


def bru_jp(u, p):
    x = u[0]
    return np.array([[1.0, -x], [0.0, x]])


def bru_fjac(u, p):
    return bru_f(u, p), bru_jx(u, p), bru_jp(u, p)


def bru_fjac_free(u, p, free):
    return bru_f(u, p), bru_jx(u, p), bru_jp(u, p)[:, list(free)]


class Counting:
    """Wraps a callback and counts its calls."""

    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, *a, **k):
        self.calls += 1
        return self.fn(*a, **k)


X0, P0 = [1.0, 0.5], [1.0, 0.5]


@pytest.mark.parametrize("fjac", [bru_fjac, bru_fjac_free])
def test_blocks_match_complex_step_and_separate_callbacks(fjac):
    pb = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], free="b", f_and_jacobians=fjac)
    ref_cs = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"])
    assert ref_cs.complex_safe
    rng = np.random.default_rng(3)
    for _ in range(5):
        x, p = rng.uniform(0.2, 2.0, 2), rng.uniform(0.2, 3.0, 2)
        for idx in ([], [1], [0], [1, 0]):
            f, A, P = pb.f_and_jacobians(x, p, idx)
            f_r, A_r, P_r = ref_cs.f_and_jacobians(x, p, idx)
            np.testing.assert_allclose(f, bru_f(x, p), rtol=0, atol=1e-15)
            np.testing.assert_allclose(A, A_r, rtol=1e-13, atol=1e-14)
            np.testing.assert_allclose(P, P_r, rtol=1e-13, atol=1e-14)
            assert P.shape == (2, len(idx))
            A2, P2 = pb.jacobians(x, p, idx)
            np.testing.assert_array_equal(A2, A)
            np.testing.assert_array_equal(P2, P)
        for i in (0, 1):
            f, J = pb.f_and_extended_jacobian(x, p, i)
            assert J.shape == (2, 3)
            np.testing.assert_allclose(J, np.hstack([bru_jx(x, p), bru_jp(x, p)[:, [i]]]), rtol=0, atol=1e-15)
            np.testing.assert_allclose(f, bru_f(x, p), rtol=0, atol=1e-15)
        # jac_x / jac_p default to the callback's blocks (no separate ones given)
        np.testing.assert_allclose(pb.jac_x(x, p), bru_jx(x, p), rtol=0, atol=1e-15)
        np.testing.assert_allclose(pb.jac_p(x, p), bru_jp(x, p), rtol=0, atol=1e-15)
        np.testing.assert_allclose(pb.jac_p(x, p, [1]), bru_jp(x, p)[:, [1]], rtol=0, atol=1e-15)
        u = rng.standard_normal(2)
        np.testing.assert_allclose(pb.ddir(x, p, u), bru_jx(x, p) @ u, rtol=1e-14, atol=1e-15)


def test_free_columns_requested_only():
    seen = []

    def fjac(u, p, free=None):
        seen.append(None if free is None else list(free))
        cols = [0, 1] if free is None else list(free)
        return bru_f(u, p), bru_jx(u, p), bru_jp(u, p)[:, cols]

    pb = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], free="b", f_and_jacobians=fjac)
    assert seen == [[1]]                       # the construction check asks for the free column
    seen.clear()
    pb.f_and_extended_jacobian(np.array(X0), np.array(P0), 1)
    pb.f_and_jacobians(np.array(X0), np.array(P0), [])
    assert seen == [[1], []]


def test_inner_loop_calls_only_the_combined_callback():
    fj = Counting(bru_fjac_free)
    jx, jp = Counting(bru_jx), Counting(bru_jp)
    pb = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], free="b", jac_x=jx, jac_p=jp,
                             f_and_jacobians=fj)
    ref = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], jac_x=bru_jx, jac_p=bru_jp)
    st = ContinuationSettings(bounds={"b": (0.0, 3.0)}, compute_normal_forms=False)
    jx.calls = jp.calls = fj.calls = 0
    br = continue_equilibrium(pb, free="b", settings=st)
    assert fj.calls > len(br) and jx.calls == 0 and jp.calls == 0
    br_ref = continue_equilibrium(ref, free="b", settings=st)
    assert len(br) == len(br_ref)
    np.testing.assert_allclose(br.x, br_ref.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(br.p, br_ref.p, rtol=0, atol=1e-12)
    h = br.special("H")[0]
    assert abs(h.p[1] - 2.0) < 1e-8            # b = 1 + a^2


def test_normal_forms_with_only_the_combined_callback():
    pb = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], f_and_jacobians=bru_fjac)
    ref = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], jac_x=bru_jx, jac_p=bru_jp)
    st = ContinuationSettings(bounds={"b": (0.0, 3.0)})
    h = continue_equilibrium(pb, free="b", settings=st).special("H")[0]
    h_ref = continue_equilibrium(ref, free="b", settings=st).special("H")[0]
    assert abs(h.p[1] - 2.0) < 1e-8 and abs(h.data["omega"] - 1.0) < 1e-8
    np.testing.assert_allclose(h.data["l1"], h_ref.data["l1"], rtol=1e-9)


def test_lorenz_pitchfork_with_combined_callback():
    def f(u, p):
        x, y, z = u
        r, s, b = p
        return np.array([s * (y - x), r * x - y - x * z, x * y - b * z])

    def fjac(u, p):
        x, y, z = u
        r, s, b = p
        return (f(u, p), np.array([[-s, s, 0.0], [r - z, -1.0, -x], [y, x, -b]]),
                np.array([[0.0, y - x, 0.0], [x, 0.0, 0.0], [0.0, 0.0, -z]]))

    pb = ContinuationProblem(f, [0.0, 0.0, 0.0], [0.0, 10.0, 8 / 3], param_names=["r", "s", "b"], f_and_jacobians=fjac)
    br = continue_equilibrium(pb, free="r", settings=ContinuationSettings(bounds={"r": (-1.0, 5.0)}, max_step=0.5))
    assert abs(br.special("BP")[0].p[0] - 1.0) < 1e-8       # trivial branch loses stability at r = 1


@pytest.mark.parametrize("bad, match", [
    (lambda u, p: (bru_f(u, p), bru_jx(u, p)[:, :1], bru_jp(u, p)), "f_x has shape"),
    (lambda u, p: (bru_f(u, p)[:1], bru_jx(u, p), bru_jp(u, p)), "f has shape"),
    (lambda u, p: (bru_f(u, p), bru_jx(u, p), bru_jp(u, p)[:, :1]), "f_p has shape"),
    (lambda u, p: (bru_f(u, p), bru_jx(u, p) * np.nan, bru_jp(u, p)), "not finite"),
    (lambda u, p: (bru_f(u, p) + 1e-3, bru_jx(u, p), bru_jp(u, p)), "gives f ="),
    (lambda u, p: (bru_f(u, p), bru_jx(u, p).T, bru_jp(u, p)), "central difference"),
    (lambda u, p: (bru_f(u, p), bru_jx(u, p), -bru_jp(u, p)), "central difference"),
    (lambda u, p: bru_f(u, p), "triple"),
])
def test_construction_checks(bad, match):
    with pytest.raises(ProblemDefinitionError, match=match):
        ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], f_and_jacobians=bad)


def test_disagreement_with_separate_jacobians_is_reported():
    wrong_jx = lambda u, p: bru_jx(u, p) + 0.5    # noqa: E731
    with pytest.raises(ProblemDefinitionError, match="jac_x"):
        ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], jac_x=wrong_jx, f_and_jacobians=bru_fjac)


def test_free_width_mismatch_fails_in_the_hot_path():
    state = {"bad": False}

    def fjac(u, p, free):
        cols = [0, 1] if state["bad"] else list(free)
        return bru_f(u, p), bru_jx(u, p), bru_jp(u, p)[:, cols]

    pb = ContinuationProblem(bru_f, X0, P0, param_names=["a", "b"], free="b", f_and_jacobians=fjac)
    state["bad"] = True
    with pytest.raises(ValueError):
        pb.f_and_extended_jacobian(np.array(X0), np.array(P0), 1)
    with pytest.raises(ValueError):
        pb.f_and_jacobians(np.array(X0), np.array(P0), [1])
