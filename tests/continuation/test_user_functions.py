"""User functions (settings.user_functions; MatCont's Userfunctions, AUTO's UZR): zeros of g(x, p)
located as UZ points on equilibrium, fold and Hopf curves, at analytically known places."""

import math

import numpy as np
import pytest

from cdpr_stability.continuation import (Branch, ContinuationProblem, ContinuationSettings, ProblemDefinitionError,
                                         TerminationReason, continue_equilibrium, continue_fold_curve,
                                         continue_hopf_curve)

from models import brusselator, cusp, fold_nf


def _uz(branch, name):
    return [sp for sp in branch.special("UZ") if sp.data["function"] == name]


def test_zeros_on_an_equilibrium_curve_are_located_as_uz_points():
    """x' = mu - x^2 from (x, mu) = (1, 1), backward through the fold at mu = 0: g = x - 1/2 vanishes
    at mu = 1/4, h = mu - 0.64 at x = 0.8 and, after the fold, at x = -0.8; all located to 1e-10 on
    the curve, in the order met, labelled UZ."""
    pb = ContinuationProblem(fold_nf, [1.0], [1.0], ["mu"], free="mu")
    st = ContinuationSettings(max_points=300, backward=True, bounds={"mu": (-1, 2)},
                              user_functions={"half": lambda x, p: x[0] - 0.5, "mu064": lambda x, p: p[0] - 0.64})
    br = continue_equilibrium(pb, settings=st)
    (half,), (upper, lower) = _uz(br, "half"), _uz(br, "mu064")
    assert half.x[0] == pytest.approx(0.5, abs=1e-10) and half.p[0] == pytest.approx(0.25, abs=1e-10)
    for uz, x in ((upper, 0.8), (lower, -0.8)):
        assert uz.p[0] == pytest.approx(0.64, abs=1e-10) and uz.x[0] == pytest.approx(x, abs=1e-10)
    (lp,) = br.special("LP")                  # the ordinary detection goes on
    assert upper.index < half.index < lp.index < lower.index
    assert br.points[half.index].label == "UZ"


def test_uz_in_stop_at_ends_the_run_there():
    pb = ContinuationProblem(fold_nf, [1.0], [1.0], ["mu"], free="mu")
    st = ContinuationSettings(max_points=300, backward=True, bounds={"mu": (-1, 2)}, stop_at=frozenset({"UZ"}),
                              user_functions={"half": lambda x, p: x[0] - 0.5})
    br = continue_equilibrium(pb, settings=st)
    assert br.termination == TerminationReason.SPECIAL_POINT
    assert br.points[-1].label == "UZ" and br.points[-1].x[0] == pytest.approx(0.5, abs=1e-10)
    assert not br.special("LP")               # stopped before the fold at mu = 0


def test_a_function_that_never_vanishes_gives_no_point_and_nan_means_undefined():
    pb = ContinuationProblem(fold_nf, [1.0], [1.0], ["mu"], free="mu")
    st = ContinuationSettings(max_points=300, backward=True, bounds={"mu": (-1, 2)},
                              user_functions={"positive": lambda x, p: 1.0 + x[0] ** 2,
                                              "nan_left": lambda x, p: math.nan if x[0] < 0.3 else x[0] - 0.2})
    br = continue_equilibrium(pb, settings=st)
    assert br.special("LP") and not br.special("UZ")


def test_uz_on_a_hopf_curve():
    """Brusselator Hopf curve b = 1 + a^2: the user function a - 2.5 vanishes at b = 7.25."""
    a = 2.0
    pb = ContinuationProblem(brusselator, [a, 1 / a], [a, 1.0], ["a", "b"])
    h = continue_equilibrium(pb, free="b", settings=ContinuationSettings(bounds={"b": (0, 8)})).special("H")[0]
    st = ContinuationSettings(max_points=200, bounds={"a": (0.2, 3)}, user_functions={"a25": lambda x, p: p[0] - 2.5})
    hc = continue_hopf_curve(pb, h, ("a", "b"), st, both_directions=True)
    (uz,) = hc.special("UZ")
    assert uz.p[0] == pytest.approx(2.5, abs=1e-10) and uz.p[1] == pytest.approx(1 + 2.5 ** 2, abs=1e-9)
    assert uz.x == pytest.approx([2.5, 7.25 / 2.5], abs=1e-9)      # the equilibrium (a, b/a)
    assert hc.points[uz.index].data["omega"] == pytest.approx(2.5, abs=1e-8)


def test_uz_on_a_fold_curve_and_round_trip(tmp_path):
    """Cusp x' = b1 + b2 x - x^3: fold curve b1 = -2 x^3, b2 = 3 x^2; g = x - 1/2 vanishes at
    (b1, b2) = (-1/4, 3/4). The UZ point survives JSON and npz."""
    pb = ContinuationProblem(cusp, [1.0], [-2.0, 3.0], ["b1", "b2"])
    eq = continue_equilibrium(pb, free="b1", settings=ContinuationSettings(bounds={"b1": (-3, 3)}, max_points=400),
                              both_directions=True)
    lp = max(eq.special("LP"), key=lambda sp: sp.x[0])          # the fold at x = 1
    st = ContinuationSettings(max_points=400, bounds={"b2": (-1, 4)}, user_functions={"x_half": lambda x, p: x[0] - 0.5})
    fc = continue_fold_curve(pb, lp, ("b1", "b2"), st, both_directions=True)
    (uz,) = fc.special("UZ")
    assert uz.x[0] == pytest.approx(0.5, abs=1e-10)
    assert uz.p == pytest.approx([-0.25, 0.75], abs=1e-9)
    for back in (Branch.from_json(fc.to_json()), _npz(fc, tmp_path)):
        (uz2,) = back.special("UZ")
        assert uz2.data["function"] == "x_half" and np.allclose(uz2.p, uz.p, atol=0, rtol=0)


def _npz(branch, tmp_path):
    path = tmp_path / "fold.npz"
    branch.save_npz(path)
    return Branch.load_npz(path)


def test_a_failing_user_function_is_a_typed_error_naming_it():
    pb = ContinuationProblem(fold_nf, [1.0], [1.0], ["mu"], free="mu")

    def broken(x, p):
        if x[0] < 0.7:
            raise KeyError("no such cable")
        return x[0] - 0.5

    with pytest.raises(ProblemDefinitionError, match="'broken'.*no such cable"):
        continue_equilibrium(pb, settings=ContinuationSettings(max_points=300, backward=True, user_functions={"broken": broken}))
    with pytest.raises(ProblemDefinitionError, match="callables"):
        continue_equilibrium(pb, settings=ContinuationSettings(user_functions={"not_callable": 0.5}))
