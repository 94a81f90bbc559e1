"""moore_penrose(posterior=True): stops at an iterate whose own Newton correction is below var_tol
(checked on the unit circle, where the curve point nearest a prediction is known analytically)."""

import math

import numpy as np
import pytest

from cdpr_stability.continuation.corrector import moore_penrose


def _circle():
    calls = {"resjac": 0, "res": 0}

    def res(z):
        calls["res"] += 1
        return np.array([z @ z - 1.0])

    def resjac(z):
        calls["resjac"] += 1
        return np.array([z @ z - 1.0]), 2.0 * z[None, :]
    return res, resjac, calls


@pytest.mark.parametrize("offset", [1e-3, 1e-6, 1e-9])
def test_posterior_convergence_meets_the_tolerances_with_fewer_evaluations(offset):
    th = 0.3
    zp = (1.0 + offset) * np.array([math.cos(th), math.sin(th)])     # the nearest curve point is (cos, sin)
    v = np.array([-math.sin(th), math.cos(th)])
    out = {}
    for post in (False, True):
        res, resjac, calls = _circle()
        c = moore_penrose(resjac, res, zp, v, 1e-10, 1e-10, 10, 3, posterior=post)
        assert c.ok
        assert abs(c.z @ c.z - 1.0) < 1e-10                            # |F| < fun_tol at the returned point
        assert np.linalg.norm(c.z - [math.cos(th), math.sin(th)]) < 1e-10
        assert abs(c.v @ c.z) < 1e-10 and c.v @ v > 0                  # unit tangent at the returned point
        out[post] = (calls["resjac"] + calls["res"], c.iterations)
    assert out[True][0] < out[False][0]                                # the evaluation(s) at the corrected point saved
    assert out[True][1] == out[False][1]                               # same iteration count for step control
