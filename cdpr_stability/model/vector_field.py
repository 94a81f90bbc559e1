"""Generic parametrised closed-loop vector field for the continuation engine.

p = (x_r, y_r, omega0, m, inertia, radius, b, xi, c_moy); the winder layout comes from ``base_params``.
f(x, p) is the closed-loop rhs, jac_x its analytic state Jacobian, jac_p the parameter Jacobian:
analytic for (x_r, y_r), complex-step (h = 1e-30, exact to rounding) for the others, since the gain
synthesis is holomorphic in them.

Cost: ``jac_p(x, p, free=indices)`` computes only the requested columns (the continuation engine
asks for the free parameters only); the complex-step gain designs depend on p alone and are cached
per (parameter tuple, column), so a physical-parameter column costs one complex rhs evaluation.
``jac_x`` and the (x_r, y_r) columns come from one ``jacobians_raw`` call, remembered for the last
(x, p) so that ``jac_x`` followed by ``jac_p`` at the same point evaluates it once; ``f`` of one real
state is the scalar-Python :func:`_rhs_fast` (complex / batched arguments: ``rhs_raw``).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Sequence

import numpy as np

from .closed_loop import rhs_raw
from .controllers import ControllerKind, Gains, synthesise_gains
from .parameters import CDPRParams, validate_omega0

PARAM_NAMES: tuple[str, ...] = ("x_r", "y_r", "omega0", "m", "inertia", "radius", "b", "xi", "c_moy")
_COMPLEX_STEP = 1e-30
_CACHE_SIZE = 256


class CDPRVectorField:
    """f(x, p), jac_x(x, p), jac_p(x, p) for one controller kind and winder layout."""

    param_names: tuple[str, ...] = PARAM_NAMES

    def __init__(self, kind: ControllerKind | str, base_params: CDPRParams | None = None) -> None:
        self.kind = ControllerKind(kind)
        self.base_params = base_params if base_params is not None else CDPRParams()
        self._winders = self.base_params.winders_array
        self._cache: OrderedDict[tuple, Gains] = OrderedDict()
        self._cplx_cache: OrderedDict[tuple, tuple[np.ndarray, Gains]] = OrderedDict()
        self._last_key: bytes | None = None
        self._glist: dict[int, tuple] = {}
        self._wlist = [tuple(float(c) for c in w) for w in self._winders]
        self._last_jac: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def n_states(self) -> int:
        return self.kind.n_states

    @property
    def n_params(self) -> int:
        return len(PARAM_NAMES)

    def param_vector(self, q_ref: Sequence[float], omega0: float, params: CDPRParams | None = None) -> np.ndarray:
        """p = (x_r, y_r, ω0, m, I, R, b, ξ, C_moy) using ``params`` (default: ``base_params``)."""
        params = self.base_params if params is None else params
        return np.array([float(q_ref[0]), float(q_ref[1]), validate_omega0(omega0), *params.physical_tuple()])

    def params_from_vector(self, p: np.ndarray) -> CDPRParams:
        """Validated :class:`CDPRParams` for the physical part of p (winders from ``base_params``)."""
        m, inertia, radius, b, xi, c_moy = (float(v) for v in p[3:9])
        return self.base_params.replace(m=m, inertia=inertia, radius=radius, b=b, xi=xi, c_moy=c_moy)

    def _gains(self, p: np.ndarray) -> Gains:
        key = tuple(p[2:9].tolist())
        g = self._cache.get(key)
        if g is None:
            omega0, m, inertia, radius, b, xi, c_moy = key
            g = synthesise_gains(self.kind, omega0, m, inertia, radius, b, xi, c_moy, self._winders)
            self._cache[key] = g
            if len(self._cache) > _CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return g

    def _eval(self, x, p, g):
        return rhs_raw(x, p[0:2], g, p[3], p[4], p[5], p[6], self._winders)

    def f(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Closed-loop rhs ẋ = f(x, p), shape (n,) (scalar Python for one real state: :func:`_rhs_fast`)."""
        x = np.asarray(x)
        p = np.asarray(p)
        if x.ndim == 1 and x.dtype.kind == "f" and p.dtype.kind == "f":
            return _rhs_fast(x, p, self._gain_lists(p), self._wlist)
        p = np.asarray(p, dtype=float)
        return self._eval(np.asarray(x, dtype=float), p, self._gains(p))

    def _jacobians(self, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x, ∂f/∂(x_r, y_r)) from one ``jacobians_raw`` call, remembered for the last (x, p)."""
        key = x.tobytes() + p.tobytes()
        if key != self._last_key:
            self._last_jac = _jacobians_fast(x, p, self._gains(p), self._gain_lists(p), self._wlist)
            self._last_key = key
        return self._last_jac

    def _gain_lists(self, p: np.ndarray) -> tuple:
        """The gains of ``_gains(p)`` as nested Python float lists (for :func:`_jacobians_fast`)."""
        g = self._gains(p)
        hit = self._glist.get(id(g))
        if hit is None or hit[0] is not g:
            ki = None if g.Ki is None else g.Ki.tolist()
            hit = (g, (g.gamma_c.tolist(), g.Kp.tolist(), g.Kd.tolist(), g.Kr.tolist(), ki))
            self._glist[id(g)] = hit
            if len(self._glist) > 2 * _CACHE_SIZE:
                self._glist.clear()
        return hit[1]

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂x, shape (n, n)."""
        return self._jacobians(np.asarray(x, dtype=float), np.asarray(p, dtype=float))[0].copy()

    def _complex_design(self, p: np.ndarray, j: int) -> tuple[np.ndarray, Gains]:
        """(p + i h e_j, gains designed for it), cached per (p[2:9], j): the design does not depend on x."""
        key = (j, *p[2:9].tolist())
        hit = self._cplx_cache.get(key)
        if hit is None:
            pc = p.astype(complex)
            pc[j] += 1j * _COMPLEX_STEP
            hit = (pc, synthesise_gains(self.kind, *pc[2:9], self._winders))
            self._cplx_cache[key] = hit
            if len(self._cplx_cache) > _CACHE_SIZE * 7:
                self._cplx_cache.popitem(last=False)
        else:
            self._cplx_cache.move_to_end(key)
        return hit

    def jac_p(self, x: np.ndarray, p: np.ndarray, free: Sequence[int] | None = None) -> np.ndarray:
        """∂f/∂p: analytic for (x_r, y_r), complex-step for the rest.

        Shape (n, 9), or (n, len(free)) with the columns ``free`` only (indices into p)."""
        x = np.asarray(x, dtype=float)
        p = np.asarray(p, dtype=float)
        cols = range(len(PARAM_NAMES)) if free is None else [int(j) for j in free]
        out = np.empty((self.n_states, len(cols)))
        Jr = None
        for k, j in enumerate(cols):
            if j < 2:
                if Jr is None:
                    Jr = self._jacobians(x, p)[1]
                out[:, k] = Jr[:, j]
            else:
                pc, g = self._complex_design(p, j)
                # x_r, y_r enter pc as copies of p at design time: take them from the current p
                pc = pc.copy()
                pc[0:2] = p[0:2]
                out[:, k] = self._eval(x, pc, g).imag / _COMPLEX_STEP
        return out


def _rhs_fast(x: np.ndarray, p: np.ndarray, gl: tuple, winders: list) -> np.ndarray:
    """``rhs_raw(x, p[0:2], g, m, I, R, b, winders)`` for one real state, in scalar Python (~8x
    faster than the broadcasting numpy version on 4-6 states; equal to rounding)."""
    gc, Kp, Kd, Kr, Ki = gl
    q0, q1, v0, v1 = float(x[0]), float(x[1]), float(x[2]), float(x[3])
    r0, r1 = float(p[0]), float(p[1])
    m, inertia, R, b = float(p[3]), float(p[4]), float(p[5]), float(p[6])
    pid = Ki is not None
    if pid:
        i0, i1 = float(x[4]), float(x[5])
    h0 = h1 = 0.0
    s00 = s01 = s11 = 0.0
    vv = v0 * v0 + v1 * v1
    for k, (w0, w1) in enumerate(winders):
        kpk, kdk, krk = Kp[k], Kd[k], Kr[k]
        gam = gc[k] + kpk[0] * q0 + kpk[1] * q1 + kdk[0] * v0 + kdk[1] * v1 + krk[0] * r0 + krk[1] * r1
        if pid:
            kik = Ki[k]
            gam += kik[0] * i0 + kik[1] * i1
        dx, dy = q0 - w0, q1 - w1
        d = math.sqrt(dx * dx + dy * dy)
        u0, u1 = dx / d, dy / d
        uv = u0 * v0 + u1 * v1
        c = (vv - uv * uv) / (R * d)
        t = inertia * c + gam
        h0 -= u0 * t / R
        h1 -= u1 * t / R
        s00 += u0 * u0
        s01 += u0 * u1
        s11 += u1 * u1
    h0 -= b * v0
    h1 -= b * v1
    iR2 = inertia / (R * R)
    m00, m01, m11 = m + iR2 * s00, iR2 * s01, m + iR2 * s11
    det = m00 * m11 - m01 * m01
    a0 = (m11 * h0 - m01 * h1) / det
    a1 = (m00 * h1 - m01 * h0) / det
    if pid:
        return np.array([v0, v1, a0, a1, q0 - r0, q1 - r1])
    return np.array([v0, v1, a0, a1])


def _jacobians_fast(x: np.ndarray, p: np.ndarray, g: Gains, gl: tuple, winders: list) -> tuple[np.ndarray, np.ndarray]:
    """``jacobians_raw(x, p[0:2], g, m, I, R, b, winders)`` for real arguments, in scalar Python
    (about 4x faster on 2-6 states than the small-array numpy version; same formulas, equal to
    rounding, see tests/model/test_vector_field.py)."""
    gc, Kp, Kd, Kr, Ki = gl
    q0, q1, v0, v1 = float(x[0]), float(x[1]), float(x[2]), float(x[3])
    r0, r1 = float(p[0]), float(p[1])
    m, inertia, R, b = float(p[3]), float(p[4]), float(p[5]), float(p[6])
    pid = Ki is not None
    if pid:
        i0, i1 = float(x[4]), float(x[5])
    # accumulators: h (2), M (sym 2x2), dJtc_dq, dJtc_dv, dJtG_dq (2x2), JtKp, JtKd, JtKr, JtKi (2x2)
    h0 = h1 = 0.0
    s00 = s01 = s11 = 0.0
    cq00 = cq01 = cq10 = cq11 = 0.0
    cv00 = cv01 = cv10 = cv11 = 0.0
    gq00 = gq01 = gq10 = gq11 = 0.0
    kp = [0.0, 0.0, 0.0, 0.0]
    kd = [0.0, 0.0, 0.0, 0.0]
    kr = [0.0, 0.0, 0.0, 0.0]
    ki = [0.0, 0.0, 0.0, 0.0]
    per = []
    vv = v0 * v0 + v1 * v1
    for k, (w0, w1) in enumerate(winders):
        kpk, kdk, krk = Kp[k], Kd[k], Kr[k]
        gam = gc[k] + kpk[0] * q0 + kpk[1] * q1 + kdk[0] * v0 + kdk[1] * v1 + krk[0] * r0 + krk[1] * r1
        if pid:
            kik = Ki[k]
            gam += kik[0] * i0 + kik[1] * i1
        dx, dy = q0 - w0, q1 - w1
        d = math.sqrt(dx * dx + dy * dy)
        u0, u1 = dx / d, dy / d
        uv = u0 * v0 + u1 * v1
        pv0, pv1 = v0 - uv * u0, v1 - uv * u1
        vpv = vv - uv * uv
        Rd = R * d
        c = vpv / Rd
        # dc/dq, dc/dv
        f = -1.0 / (Rd * d)
        dcq0, dcq1 = f * (2.0 * uv * pv0 + vpv * u0), f * (2.0 * uv * pv1 + vpv * u1)
        f = 2.0 / Rd
        dcv0, dcv1 = f * pv0, f * pv1
        t = inertia * c + gam
        h0 -= u0 * t / R
        h1 -= u1 * t / R
        s00 += u0 * u0
        s01 += u0 * u1
        s11 += u1 * u1
        # P_k = I - u u^T
        p00, p01, p11 = 1.0 - u0 * u0, -u0 * u1, 1.0 - u1 * u1
        cd = c / d
        cq00 += p00 * cd + u0 * dcq0
        cq01 += p01 * cd + u0 * dcq1
        cq10 += p01 * cd + u1 * dcq0
        cq11 += p11 * cd + u1 * dcq1
        cv00 += u0 * dcv0
        cv01 += u0 * dcv1
        cv10 += u1 * dcv0
        cv11 += u1 * dcv1
        gd = gam / Rd
        gq00 += p00 * gd
        gq01 += p01 * gd
        gq11 += p11 * gd
        a0_, a1_ = u0 / R, u1 / R
        kp[0] += a0_ * kpk[0]; kp[1] += a0_ * kpk[1]; kp[2] += a1_ * kpk[0]; kp[3] += a1_ * kpk[1]   # noqa: E702
        kd[0] += a0_ * kdk[0]; kd[1] += a0_ * kdk[1]; kd[2] += a1_ * kdk[0]; kd[3] += a1_ * kdk[1]   # noqa: E702
        kr[0] += a0_ * krk[0]; kr[1] += a0_ * krk[1]; kr[2] += a1_ * krk[0]; kr[3] += a1_ * krk[1]   # noqa: E702
        if pid:
            ki[0] += a0_ * kik[0]; ki[1] += a0_ * kik[1]; ki[2] += a1_ * kik[0]; ki[3] += a1_ * kik[1]   # noqa: E702
        per.append((u0, u1, p00, p01, p11, d))
    gq10 = gq01
    h0 -= b * v0
    h1 -= b * v1
    iR2 = inertia / (R * R)
    m00, m01, m11 = m + iR2 * s00, iR2 * s01, m + iR2 * s11
    det = m00 * m11 - m01 * m01
    n00, n01, n11 = m11 / det, -m01 / det, m00 / det        # M^-1 (symmetric)
    a0 = n00 * h0 + n01 * h1
    a1 = n01 * h0 + n11 * h1
    ma00 = ma01 = ma10 = ma11 = 0.0
    for u0, u1, p00, p01, p11, d in per:
        ua = u0 * a0 + u1 * a1
        pa0, pa1 = a0 - ua * u0, a1 - ua * u1
        e = ua / d
        ma00 += p00 * e + u0 / d * pa0
        ma01 += p01 * e + u0 / d * pa1
        ma10 += p01 * e + u1 / d * pa0
        ma11 += p11 * e + u1 / d * pa1
    # rhs matrices of da/dq, da/dv, da/dr (2x2 each), then M^-1 times them
    iR = inertia / R                                          # dJtc = (sum P c/d + u^T dc)/R
    rq00 = -iR * cq00 - (gq00 + kp[0]) - iR2 * ma00
    rq01 = -iR * cq01 - (gq01 + kp[1]) - iR2 * ma01
    rq10 = -iR * cq10 - (gq10 + kp[2]) - iR2 * ma10
    rq11 = -iR * cq11 - (gq11 + kp[3]) - iR2 * ma11
    rv00 = -iR * cv00 - b - kd[0]
    rv01 = -iR * cv01 - kd[1]
    rv10 = -iR * cv10 - kd[2]
    rv11 = -iR * cv11 - b - kd[3]
    n = 6 if pid else 4
    A = np.zeros((n, n))
    B = np.zeros((n, 2))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 0], A[2, 1] = n00 * rq00 + n01 * rq10, n00 * rq01 + n01 * rq11
    A[3, 0], A[3, 1] = n01 * rq00 + n11 * rq10, n01 * rq01 + n11 * rq11
    A[2, 2], A[2, 3] = n00 * rv00 + n01 * rv10, n00 * rv01 + n01 * rv11
    A[3, 2], A[3, 3] = n01 * rv00 + n11 * rv10, n01 * rv01 + n11 * rv11
    B[2, 0], B[2, 1] = -(n00 * kr[0] + n01 * kr[2]), -(n00 * kr[1] + n01 * kr[3])
    B[3, 0], B[3, 1] = -(n01 * kr[0] + n11 * kr[2]), -(n01 * kr[1] + n11 * kr[3])
    if pid:
        A[2, 4], A[2, 5] = -(n00 * ki[0] + n01 * ki[2]), -(n00 * ki[1] + n01 * ki[3])
        A[3, 4], A[3, 5] = -(n01 * ki[0] + n11 * ki[2]), -(n01 * ki[1] + n11 * ki[3])
        A[4, 0] = A[5, 1] = 1.0
        B[4, 0] = B[5, 1] = -1.0
    return A, B


def vector_field(kind: ControllerKind | str, base_params: CDPRParams | None = None) -> CDPRVectorField:
    """Parametrised closed-loop vector field for continuation (see :class:`CDPRVectorField`)."""
    return CDPRVectorField(kind, base_params)
