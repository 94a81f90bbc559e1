"""Parameter validation, immutability, (de)serialisation, and the controller synthesis closed forms."""

import dataclasses
import math

import numpy as np
import pytest

from cdpr_stability.model import (CDPRParams, ClosedLoop, ControllerKind, ModelParameterError, design_controller,
                                  vector_field)


def test_defaults_are_table_one():
    p = CDPRParams()
    assert (p.m, p.inertia, p.radius, p.b, p.xi, p.c_moy) == (1.0, 50e-6, 0.05, 0.7, 0.7, 0.05)
    np.testing.assert_allclose(p.winders_array, [[math.sqrt(3) / 2, 0.5], [-math.sqrt(3) / 2, 0.5], [0.0, -1.0]])


def test_frozen_and_replace_validates():
    p = CDPRParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m = 2.0  # type: ignore[misc]
    q = p.replace(m=2.0)
    assert q.m == 2.0 and p.m == 1.0
    with pytest.raises(ModelParameterError) as exc:
        p.replace(radius=-1.0)
    assert exc.value.field == "radius"
    with pytest.raises(ModelParameterError) as exc:
        p.replace(nope=1.0)
    assert exc.value.field == "nope"


def test_dict_round_trip():
    p = CDPRParams(m=2.0, winders=((1.0, 0.0), (-0.5, 0.9), (-0.5, -0.9)))
    d = p.to_dict()
    assert isinstance(d["winders"], list)
    assert CDPRParams.from_dict(d) == p


BAD = [
    ("m", 0.0), ("m", -1.0), ("m", float("nan")), ("inertia", 0.0), ("inertia", float("inf")),
    ("radius", 0.0), ("radius", -0.05), ("b", -0.1), ("b", float("nan")), ("xi", 0.0), ("xi", -0.7),
    ("c_moy", float("nan")), ("c_moy", float("-inf")), ("m", "heavy"),
    ("winders", ((0.0, 0.0), (1.0, 1.0))),  # wrong shape
    ("winders", ((1.0, 0.0), (1.0, 0.0), (0.0, 1.0))),  # coincident
    ("winders", ((-1.0, -1.0), (0.0, 0.0), (1.0, 1.0))),  # collinear
    ("winders", ((1.0, 1.0), (2.0, 1.0), (1.0, 2.0))),  # origin (design point) outside
    ("winders", ((float("nan"), 0.0), (-1.0, 0.5), (0.0, -1.0))),
]


@pytest.mark.parametrize("field,value", BAD)
def test_bad_parameters_raise_naming_the_field(field, value):
    with pytest.raises(ModelParameterError) as exc:
        CDPRParams(**{field: value})
    assert exc.value.field == field
    assert field in str(exc.value)
    assert isinstance(exc.value, ValueError)


@pytest.mark.parametrize("omega0", [0.0, -0.5, float("nan"), float("inf")])
def test_bad_omega0_raises(omega0):
    with pytest.raises(ModelParameterError) as exc:
        design_controller(CDPRParams(), "pd", omega0)
    assert exc.value.field == "omega0"
    with pytest.raises(ModelParameterError):
        vector_field("pid").param_vector((0.0, 0.0), omega0)


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_default_triangle_gives_closed_forms(kind):
    p = CDPRParams()
    g = design_controller(p, kind, 0.6).gains
    np.testing.assert_allclose(g.M0, (p.m + 1.5 * p.inertia / p.radius**2) * np.eye(2), atol=1e-14)
    np.testing.assert_allclose(g.K0, 1.5 * p.c_moy / p.radius * np.eye(2), atol=1e-14)
    np.testing.assert_allclose(g.C0, p.b * np.eye(2), atol=1e-15)
    np.testing.assert_allclose(g.gamma_c, p.c_moy * np.ones(3), atol=1e-15)
    np.testing.assert_allclose(g.P, -np.linalg.pinv(g.J0.T), atol=1e-14)
    np.testing.assert_allclose(g.J0.T @ np.ones(3), 0.0, atol=1e-13)


def test_gain_coefficients():
    xi, w = 0.7, 0.5
    assert design_controller(CDPRParams(), "pd", w).gains.coefficients == pytest.approx((2 * xi * w, w * w))
    gam = xi * w
    assert design_controller(CDPRParams(), "pid", w).gains.coefficients == pytest.approx(
        (gam + 2 * xi * w, w * w + 2 * xi * w * gam, gam * w * w))


def test_gains_are_immutable():
    g = design_controller(CDPRParams(), "pid", 0.5).gains
    with pytest.raises(ValueError):
        g.Kp[0, 0] = 1.0


@pytest.mark.parametrize("kind", list(ControllerKind))
def test_custom_layout_keeps_designed_poles(kind, same_spectrum):
    """A non-equilateral layout: the general M0/K0 (with the centre bias) still places the poles."""
    p = CDPRParams(winders=((1.1, 0.3), (-0.8, 0.7), (0.2, -1.3)))
    cl = ClosedLoop(p, kind, 0.5)
    x = cl.solve_equilibrium((0.0, 0.0))
    np.testing.assert_allclose(x, 0.0, atol=1e-12)
    same_spectrum(cl.eigenvalues(x, (0.0, 0.0)), cl.design.designed_poles(), 1e-7)
