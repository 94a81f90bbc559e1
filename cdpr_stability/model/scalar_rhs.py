"""The closed-loop vector field in plain Python floats, for the real-time integrator.

Same equations as :func:`closed_loop.rhs_raw`, unrolled for three cables: with
d_k = |q − A_k|, u_k = (q − A_k)/d_k and s_k = (I (|q̇|² − (u_k·q̇)²)/(R d_k) + Γ_k)/R,
  M(q) q̈ = −b q̇ − Σ_k u_k s_k,   M(q) = m I₂ + (I/R²) Σ_k u_k u_kᵀ,
  Γ_k = Γ_c,k + Kp_k·q + Kd_k·q̇ + Kr_k·q_r (+ Ki_k·I),  İ = q − q_r (PID).
A 6-slot state is used for both controllers (PD: integral slots stay 0). Numpy's per-call
overhead on 2-vectors is ~10x the arithmetic here, hence this form (see bench/bench_plant.py).
"""

from __future__ import annotations

from collections.abc import Callable
from math import sqrt

from .closed_loop import ClosedLoop

ScalarField = Callable[[float, float, float, float, float, float], tuple[float, float, float, float, float, float]]


def scalar_field(closed_loop: ClosedLoop, q_ref: tuple[float, float], unilateral: bool) -> ScalarField:
    """f(x, y, ẋ, ẏ, I_x, I_y) -> derivatives, for a fixed reference q_r."""
    g = closed_loop.design.gains
    m, inertia, radius, b = (float(v) for v in closed_loop._phys)
    (a1x, a1y), (a2x, a2y), (a3x, a3y) = (tuple(map(float, w)) for w in closed_loop.winders)
    qrx, qry = float(q_ref[0]), float(q_ref[1])
    (p0x, p0y), (p1x, p1y), (p2x, p2y) = g.Kp.real.tolist()
    (d0x, d0y), (d1x, d1y), (d2x, d2y) = g.Kd.real.tolist()
    integral = g.Ki is not None
    (i0x, i0y), (i1x, i1y), (i2x, i2y) = g.Ki.real.tolist() if integral else ((0.0, 0.0),) * 3
    c00, c01, c02 = (float(g.gamma_c[k].real + g.Kr[k, 0].real * qrx + g.Kr[k, 1].real * qry) for k in range(3))
    ir = inertia / radius
    ir2 = inertia / (radius * radius)
    bound = max if unilateral else (lambda torque, _zero: torque)

    def f(x, y, vx, vy, ix, iy):
        vv = vx * vx + vy * vy
        dx = x - a1x; dy = y - a1y; d = sqrt(dx * dx + dy * dy); u0x = dx / d; u0y = dy / d  # noqa: E702
        uv = u0x * vx + u0y * vy
        s0 = (ir * (vv - uv * uv) / d + bound(c00 + p0x * x + p0y * y + d0x * vx + d0y * vy + i0x * ix + i0y * iy,
                                              0.0)) / radius
        dx = x - a2x; dy = y - a2y; d = sqrt(dx * dx + dy * dy); u1x = dx / d; u1y = dy / d  # noqa: E702
        uv = u1x * vx + u1y * vy
        s1 = (ir * (vv - uv * uv) / d + bound(c01 + p1x * x + p1y * y + d1x * vx + d1y * vy + i1x * ix + i1y * iy,
                                              0.0)) / radius
        dx = x - a3x; dy = y - a3y; d = sqrt(dx * dx + dy * dy); u2x = dx / d; u2y = dy / d  # noqa: E702
        uv = u2x * vx + u2y * vy
        s2 = (ir * (vv - uv * uv) / d + bound(c02 + p2x * x + p2y * y + d2x * vx + d2y * vy + i2x * ix + i2y * iy,
                                              0.0)) / radius
        hx = -b * vx - u0x * s0 - u1x * s1 - u2x * s2
        hy = -b * vy - u0y * s0 - u1y * s1 - u2y * s2
        m11 = m + ir2 * (u0x * u0x + u1x * u1x + u2x * u2x)
        m12 = ir2 * (u0x * u0y + u1x * u1y + u2x * u2y)
        m22 = m + ir2 * (u0y * u0y + u1y * u1y + u2y * u2y)
        det = m11 * m22 - m12 * m12
        if integral:
            return vx, vy, (m22 * hx - m12 * hy) / det, (m11 * hy - m12 * hx) / det, x - qrx, y - qry
        return vx, vy, (m22 * hx - m12 * hy) / det, (m11 * hy - m12 * hx) / det, 0.0, 0.0

    return f
