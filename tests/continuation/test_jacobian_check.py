"""A supplied Jacobian is checked entry by entry against central differences of f at (x0, p0)
(problem._check_derivatives): a wrong entry is refused with its name, before any run can use it."""

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, ProblemDefinitionError,
                                         continue_equilibrium)
from models import bautin3, bautin3_jac


def fold2(u, p):
    """x' = mu - x^2 + 0.5 y, y' = x - 2 y: folds where the Jacobian [[-2x, 0.5], [1, -2]] is singular,
    -2x * -2 - 0.5 = 0, i.e. x = 1/8, mu = x^2 - 0.5 y = 1/64 - 1/32 = -1/64 (y = x / 2)."""
    x, y = u
    return np.array([p[0] - x * x + 0.5 * y, x - 2.0 * y])


def fold2_jx(u, p):
    return np.array([[-2.0 * u[0], 0.5], [1.0, -2.0]])


def fold2_jp(u, p):
    return np.array([[1.0], [0.0]])


X0, P0 = [1.0, 0.5], [0.5]


def test_the_correct_jacobians_pass_and_find_the_analytic_fold():
    pb = ContinuationProblem(fold2, X0, P0, ["mu"], jac_x=fold2_jx, jac_p=fold2_jp)
    br = continue_equilibrium(pb, free="mu", settings=ContinuationSettings(bounds={"mu": (-1.0, 1.0)}, backward=True))
    lp = br.special("LP")
    assert len(lp) == 1 and lp[0].p[0] == pytest.approx(-1 / 64, abs=1e-9)


def test_an_entry_off_by_0_3_is_refused_with_its_name():
    def wrong(u, p):
        J = fold2_jx(u, p)
        J[0, 1] += 0.3          # 0.8 instead of 0.5: the fold would be at x = 0.2, mu = -0.04
        return J
    with pytest.raises(ProblemDefinitionError, match=r"jac_x\(x0, p0\)\[0, 1\] = 0\.8, but a central difference "
                                                     r"of f gives 0\.5\d* .*row 0, column 1"):
        ContinuationProblem(fold2, X0, P0, ["mu"], jac_x=wrong, jac_p=fold2_jp)


def test_a_wrong_parameter_column_is_named_by_the_parameter():
    def pb(jp, free):
        return ContinuationProblem(bautin3, [0.1, -0.2, 0.05], [0.01, 0.3], ["b1", "b2"], jac_x=bautin3_jac,
                                   jac_p=jp, free=free)

    def jp(u, p):
        x, y, w = u
        r2 = x * x + y * y
        return np.array([[x, x * r2], [y, y * r2], [0.0, 0.0]])
    pb(jp, None)            # the correct f_p passes, every column checked

    def wrong(u, p):
        J = jp(u, p)
        J[1, 1] *= 1.0 + 1e-3   # a relative error of 1e-3 in a small entry (y r^2 = -0.01)
        return J
    with pytest.raises(ProblemDefinitionError, match=r"jac_p\(x0, p0\)\[1, 'b2'\]"):
        pb(wrong, None)
    pb(wrong, "b1")         # with a free parameter only its column is checked


def test_the_combined_callback_names_the_entry_too():
    def fjac(u, p):
        J = fold2_jx(u, p)
        J[1, 0] = 1.3
        return fold2(u, p), J, fold2_jp(u, p)
    with pytest.raises(ProblemDefinitionError, match=r"f_and_jacobians\(x0, p0\): f_x\[1, 0\] = 1\.3"):
        ContinuationProblem(fold2, X0, P0, ["mu"], f_and_jacobians=fjac)


def test_large_entries_are_judged_relative_to_their_magnitude():
    # entries ~1e6 with a central difference good to ~1e-10 relative: exact ones pass, 1e-4 relative fails
    def f(u, p):
        return np.array([1e6 * u[0] * u[1] + p[0], np.sin(u[0]) * 3e5 - u[1]])

    def jx(u, p):
        return np.array([[1e6 * u[1], 1e6 * u[0]], [3e5 * np.cos(u[0]), -1.0]])
    ContinuationProblem(f, [0.7, 1.3], [0.0], ["c"], jac_x=jx)

    def wrong(u, p):
        J = jx(u, p)
        J[0, 0] *= 1 + 1e-4
        return J
    with pytest.raises(ProblemDefinitionError, match=r"\[0, 0\]"):
        ContinuationProblem(f, [0.7, 1.3], [0.0], ["c"], jac_x=wrong)


def test_the_check_can_be_switched_off():
    def wrong(u, p):
        J = fold2_jx(u, p)
        J[0, 1] += 0.3
        return J
    pb = ContinuationProblem(fold2, X0, P0, ["mu"], jac_x=wrong, jac_p=fold2_jp, check_jacobians=False)
    assert pb.jac_x(np.array(X0), np.array(P0))[0, 1] == pytest.approx(0.8)
