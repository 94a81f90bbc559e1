"""The special-point locator stops at a test function's noise floor: on the unit circle, a test
function ``y - y0`` polluted by deterministic pseudo-random 1e-10 noise (as a finite-difference
l1 is: rounding noise, rough at every scale) is located to the noise's resolution with a handful of
evaluations, where Brent's method alone keeps bisecting the noise down to locate_tol."""

import hashlib
import math
import struct

import numpy as np

from cdpr_stability.continuation import ContinuationSettings
from cdpr_stability.continuation.engine import Analysis, CurveSystem, CurveTracer

Y0 = 0.6


class _NoisyCircle(CurveSystem):
    """z = (x, y) on x^2 + y^2 = 1; test "LP" (a stand-in name) = y - Y0 + noise(x), |noise| <= ripple."""

    kind = "EQ"
    N = 2
    free = ("x", "y")
    param_names = ("x", "y")
    test_kinds = ("LP",)

    def __init__(self, ripple: float) -> None:
        self.ripple = ripple
        self.test_calls = 0

    def residual(self, z):
        return np.array([z @ z - 1.0])

    def residual_jacobian(self, z):
        return self.residual(z), 2.0 * z[None, :]

    def split(self, z):
        return z[:0], z.copy()

    def free_values(self, z):
        return z

    def _n(self, z):
        bits = hashlib.blake2b(struct.pack("d", float(z[0])), digest_size=8).digest()
        noise = 2.0 * int.from_bytes(bits, "little") / 2 ** 64 - 1.0      # in [-1, 1), a hash of x
        return float(z[1] - Y0 + self.ripple * noise)

    def analyse(self, z, J, t):
        return Analysis(np.zeros(0, dtype=complex), 0, {"LP": self._n(z)})

    def test_value(self, kind, z, J, t):
        self.test_calls += 1
        return self._n(z)


def _locate(ripple: float):
    system = _NoisyCircle(ripple)
    st = ContinuationSettings(max_points=40, max_step=0.1, init_step=0.1, locate_tol=1e-14, fun_tol=1e-12,
                              var_tol=1e-12, detect_closed=False)
    z0 = np.array([1.0, 0.0])
    br = CurveTracer(system, z0, np.array([0.0, 1.0]), st).run()
    sps = [sp for sp in br.special_points if sp.kind.value == "LP"]
    return sps, system.test_calls


def test_a_noisy_test_function_is_located_to_its_noise_level_in_few_evaluations():
    sps, calls = _locate(1e-10)
    assert len(sps) == 2                       # y = Y0 at the angles asin(Y0) and pi - asin(Y0)
    for sp in sps:
        assert abs(sp.p[1] - Y0) < 5e-10       # the ripple's resolution (|dy/ds| ~ 0.8 along the chord)
    assert calls <= 8 * len(sps)


def test_a_clean_test_function_is_still_located_to_locate_tol():
    sps, _ = _locate(0.0)
    assert len(sps) == 2 and all(abs(sp.p[1] - Y0) < 1e-13 for sp in sps)
    assert abs(sps[0].p[0] - math.sqrt(1 - Y0 ** 2)) < 1e-13 and abs(sps[1].p[0] + math.sqrt(1 - Y0 ** 2)) < 1e-13
