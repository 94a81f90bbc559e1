"""Scalar-Python closed-loop field and analytic Jacobians for ONE real state (the hot path of the
domain computation: the engine's fold / Hopf curves, the ray oracle's Newton steps).

Same equations as :func:`.closed_loop.rhs_raw` / :func:`.closed_loop.jacobians_raw`, per cable k with
d_k = |q − A_k|, u_k = (q − A_k)/d_k, P_k = I₂ − u_k u_kᵀ, c_k = q̇ᵀP_k q̇/(R d_k), J_k = u_k/R:
  Γ_k = Γ_c,k + Kp_k·q + Kd_k·q̇ + Kr_k·q_r (+ Ki_k·I),   t_k = I c_k + Γ_k,
  h = −Σ_k u_k t_k/R − b q̇,   M = m I₂ + (I/R²) Σ_k u_k u_kᵀ,   q̈ = a = M⁻¹ h,
  ∂c_k/∂q = −(2 (u_k·q̇) P_k q̇ + (q̇ᵀP_k q̇) u_k)/(R d_k²),   ∂c_k/∂q̇ = 2 P_k q̇/(R d_k),
  ∂q̈/∂q  = M⁻¹ (−Σ_k [P_k t_k/(R d_k) + u_k (I ∂c_k/∂q + Kp_k)ᵀ/R] − (I/R²) Σ_k [(u_k·a) P_k + u_k (P_k a)ᵀ]/d_k),
  ∂q̈/∂q̇ = M⁻¹ (−Σ_k u_k (I ∂c_k/∂q̇ + Kd_k)ᵀ/R − b I₂),
  ∂q̈/∂q_r = −M⁻¹ Σ_k u_k Kr_kᵀ/R,   ∂q̈/∂I = −M⁻¹ Σ_k u_k Ki_kᵀ/R,   İ = q − q_r (PID).
(The (I c + Γ) P/(R d) term merges ∂(I Jᵀc)/∂q|_c and ∂(JᵀΓ)/∂q|_Γ, which share ∂u/∂q = P/d.)
The a-term of ∂q̈/∂q is linear in a: with s_k = I/(R² d_k) and the cable sums S1 = Σ s u0 (1 − u0²),
S2 = Σ s u1 (1 − 2 u0²), S3 = Σ s u0² u1, S4 = Σ s u0 (1 − 2 u1²), S5 = Σ s u0 u1², S6 = Σ s u1 (1 − u1²),
  (I/R²) Σ_k [(u_k·a) P_k + u_k (P_k a)ᵀ]/d_k = [[2 S1 a0 + S2 a1, S4 a1 − 2 S3 a0], [S2 a0 − 2 S5 a1, S4 a0 + 2 S6 a1]]
(one pass over the cables: the sums need u only, a is applied after M⁻¹ h).

Numpy's per-call overhead on 2-vectors is ~10x the arithmetic here: these are ~7x (rhs) / ~8x
(Jacobians) faster than the broadcasting versions, equal to them to rounding
(tests/model/test_fast_paths.py).  Only for real float arguments (no complex step, no broadcasting).
"""

from __future__ import annotations

from math import sqrt
from typing import Sequence

import numpy as np

#: Per cable: (w0, w1, Γ_c, Kp0, Kp1, Kd0, Kd1, Kr0, Kr1, Ki0, Ki1) (Ki = 0 for the PD).
CableTable = tuple[tuple[float, ...], ...]


def cable_table(gains, winders) -> CableTable:
    """Flat per-cable float tuples of the winder positions and gain rows (see :data:`CableTable`)."""
    gc = np.real(np.asarray(gains.gamma_c)).tolist()
    kp, kd, kr = (np.real(np.asarray(k)).tolist() for k in (gains.Kp, gains.Kd, gains.Kr))
    ki = np.real(np.asarray(gains.Ki)).tolist() if gains.Ki is not None else [[0.0, 0.0]] * len(gc)
    w = np.asarray(winders, dtype=float).tolist()
    return tuple((w[k][0], w[k][1], gc[k], kp[k][0], kp[k][1], kd[k][0], kd[k][1], kr[k][0], kr[k][1],
                  ki[k][0], ki[k][1]) for k in range(len(gc)))


def rhs_scalar(x: Sequence[float], r0: float, r1: float, cables: CableTable, m: float, inertia: float, R: float,
               b: float, pid: bool) -> list[float]:
    """f(x, q_r) as a list (length 6 for the PID, 4 for the PD); x a sequence of floats."""
    if pid:
        q0, q1, v0, v1, i0, i1 = x
    else:
        q0, q1, v0, v1 = x
        i0 = i1 = 0.0
    h0 = -b * v0
    h1 = -b * v1
    s00 = s01 = s11 = 0.0
    vv = v0 * v0 + v1 * v1
    for w0, w1, gc, p0, p1, d0, d1, k0, k1, j0, j1 in cables:
        dx, dy = q0 - w0, q1 - w1
        d = sqrt(dx * dx + dy * dy)
        u0, u1 = dx / d, dy / d
        uv = u0 * v0 + u1 * v1
        gam = gc + p0 * q0 + p1 * q1 + d0 * v0 + d1 * v1 + k0 * r0 + k1 * r1 + j0 * i0 + j1 * i1
        tR = (inertia * (vv - uv * uv) / (R * d) + gam) / R
        h0 -= u0 * tR
        h1 -= u1 * tR
        s00 += u0 * u0
        s01 += u0 * u1
        s11 += u1 * u1
    iR2 = inertia / (R * R)
    m00, m01, m11 = m + iR2 * s00, iR2 * s01, m + iR2 * s11
    det = m00 * m11 - m01 * m01
    a0 = (m11 * h0 - m01 * h1) / det
    a1 = (m00 * h1 - m01 * h0) / det
    if pid:
        return [v0, v1, a0, a1, q0 - r0, q1 - r1]
    return [v0, v1, a0, a1]


# the constant entries of [∂f/∂x | ∂f/∂q_r]: q̇ = v, and (PID) i̇ = q − q_r
_J6 = np.zeros((6, 8))
_J6[0, 2] = _J6[1, 3] = _J6[4, 0] = _J6[5, 1] = 1.0
_J6[4, 6] = _J6[5, 7] = -1.0
_J4 = np.zeros((4, 6))
_J4[0, 2] = _J4[1, 3] = 1.0


def fjac_flat(x: Sequence[float], r0: float, r1: float, cables: CableTable, m: float, inertia: float, R: float,
              b: float, pid: bool) -> tuple[list[float], np.ndarray]:
    """(f as a list, [∂f/∂x | ∂f/∂q_r] as one (n, n + 2) array) in one pass (the formulas of the module
    docstring); the constant rows come from a template, the two acceleration rows are written in one go."""
    if pid:
        q0, q1, v0, v1, i0, i1 = x
    else:
        q0, q1, v0, v1 = x
        i0 = i1 = 0.0
    h0 = -b * v0
    h1 = -b * v1
    s00 = s01 = s11 = 0.0
    # rq: −Σ [P t/(R d) + u (I ∂c/∂q + Kp)ᵀ/R]; rv: −Σ u (I ∂c/∂q̇ + Kd)ᵀ/R; kr, ki: Σ u Krᵀ/R, Σ u Kiᵀ/R
    rq00 = rq01 = rq10 = rq11 = 0.0
    rv00 = rv01 = rv10 = rv11 = 0.0
    kr00 = kr01 = kr10 = kr11 = 0.0
    ki00 = ki01 = ki10 = ki11 = 0.0
    # the a-dependent part, − (I/R²) Σ [(u·a) P + u (P a)ᵀ]/d, is linear in a: its six cable sums
    # S1..S6 (module docstring) are gathered here and multiplied by a once it is known
    S1 = S2 = S3 = S4 = S5 = S6 = 0.0
    iR2 = inertia / (R * R)
    vv = v0 * v0 + v1 * v1
    for w0, w1, gc, p0, p1, d0, d1, k0, k1, j0, j1 in cables:
        dx, dy = q0 - w0, q1 - w1
        d = sqrt(dx * dx + dy * dy)
        u0, u1 = dx / d, dy / d
        uv = u0 * v0 + u1 * v1
        pv0, pv1 = v0 - uv * u0, v1 - uv * u1
        vpv = vv - uv * uv
        Rd = R * d
        gam = gc + p0 * q0 + p1 * q1 + d0 * v0 + d1 * v1 + k0 * r0 + k1 * r1 + j0 * i0 + j1 * i1
        t = inertia * vpv / Rd + gam
        tR = t / R
        h0 -= u0 * tR
        h1 -= u1 * tR
        uu01 = u0 * u1
        u00, u11 = u0 * u0, u1 * u1
        s00 += u00
        s01 += uu01
        s11 += u11
        sd = iR2 / d
        S1 += sd * u0 * (1.0 - u00)
        S2 += sd * u1 * (1.0 - 2.0 * u00)
        S3 += sd * u0 * uu01
        S4 += sd * u0 * (1.0 - 2.0 * u11)
        S5 += sd * uu01 * u1
        S6 += sd * u1 * (1.0 - u11)
        # I ∂c/∂q + Kp and I ∂c/∂q̇ + Kd (row vectors), divided by R
        fq = -inertia / (Rd * d)
        cq0 = (fq * (2.0 * uv * pv0 + vpv * u0) + p0) / R
        cq1 = (fq * (2.0 * uv * pv1 + vpv * u1) + p1) / R
        fv = 2.0 * inertia / Rd
        cv0 = (fv * pv0 + d0) / R
        cv1 = (fv * pv1 + d1) / R
        td = t / Rd
        rq00 -= (1.0 - u0 * u0) * td + u0 * cq0
        rq01 -= -uu01 * td + u0 * cq1
        rq10 -= -uu01 * td + u1 * cq0
        rq11 -= (1.0 - u1 * u1) * td + u1 * cq1
        rv00 -= u0 * cv0
        rv01 -= u0 * cv1
        rv10 -= u1 * cv0
        rv11 -= u1 * cv1
        a0_, a1_ = u0 / R, u1 / R
        kr00 += a0_ * k0
        kr01 += a0_ * k1
        kr10 += a1_ * k0
        kr11 += a1_ * k1
        if pid:
            ki00 += a0_ * j0
            ki01 += a0_ * j1
            ki10 += a1_ * j0
            ki11 += a1_ * j1
    m00, m01, m11 = m + iR2 * s00, iR2 * s01, m + iR2 * s11
    det = m00 * m11 - m01 * m01
    n00, n01, n11 = m11 / det, -m01 / det, m00 / det        # M⁻¹ (symmetric)
    a0 = (m11 * h0 - m01 * h1) / det                         # as in rhs_scalar: the same f to the bit
    a1 = (m00 * h1 - m01 * h0) / det
    # − (I/R²) Σ [(u·a) P + u (P a)ᵀ]/d = − [[2 S1 a0 + S2 a1, −2 S3 a0 + S4 a1],
    #                                        [S2 a0 − 2 S5 a1, S4 a0 + 2 S6 a1]]
    rq00 -= 2.0 * S1 * a0 + S2 * a1
    rq01 -= S4 * a1 - 2.0 * S3 * a0
    rq10 -= S2 * a0 - 2.0 * S5 * a1
    rq11 -= S4 * a0 + 2.0 * S6 * a1
    rv00 -= b
    rv11 -= b
    A20, A21 = n00 * rq00 + n01 * rq10, n00 * rq01 + n01 * rq11
    A30, A31 = n01 * rq00 + n11 * rq10, n01 * rq01 + n11 * rq11
    A22, A23 = n00 * rv00 + n01 * rv10, n00 * rv01 + n01 * rv11
    A32, A33 = n01 * rv00 + n11 * rv10, n01 * rv01 + n11 * rv11
    B20, B21 = -(n00 * kr00 + n01 * kr10), -(n00 * kr01 + n01 * kr11)
    B30, B31 = -(n01 * kr00 + n11 * kr10), -(n01 * kr01 + n11 * kr11)
    J = _J6.copy() if pid else _J4.copy()
    if pid:
        A24, A25 = -(n00 * ki00 + n01 * ki10), -(n00 * ki01 + n01 * ki11)
        A34, A35 = -(n01 * ki00 + n11 * ki10), -(n01 * ki01 + n11 * ki11)
        J.flat[16:32] = [A20, A21, A22, A23, A24, A25, B20, B21, A30, A31, A32, A33, A34, A35, B30, B31]
        return [v0, v1, a0, a1, q0 - r0, q1 - r1], J
    J.flat[12:24] = [A20, A21, A22, A23, B20, B21, A30, A31, A32, A33, B30, B31]
    return [v0, v1, a0, a1], J


def fjac_scalar(x: Sequence[float], r0: float, r1: float, cables: CableTable, m: float, inertia: float, R: float,
                b: float, pid: bool) -> tuple[list[float], np.ndarray, np.ndarray]:
    """(f as a list, ∂f/∂x (n, n), ∂f/∂q_r (n, 2)) in one pass: the two blocks of :func:`fjac_flat`
    (views of its one (n, n + 2) array)."""
    f, J = fjac_flat(x, r0, r1, cables, m, inertia, R, b, pid)
    n = len(f)
    return f, J[:, :n], J[:, n:]


def jacobian_state_batch(X: np.ndarray, Q: np.ndarray, gains, winders, m: float, inertia: float, R: float,
                         b: float) -> np.ndarray:
    """∂f/∂x at N real states at once, shape (N, n, n): the formulas of :func:`fjac_scalar` with every
    per-cable quantity an (N, 3) array (X (N, n), Q (N, 2) real)."""
    X = np.asarray(X, dtype=float)
    Q = np.asarray(Q, dtype=float)
    N, n = X.shape
    pid = gains.Ki is not None
    W = np.asarray(winders, dtype=float)
    Kp, Kd = np.asarray(gains.Kp, dtype=float), np.asarray(gains.Kd, dtype=float)
    q0, q1, v0, v1 = X[:, 0:1], X[:, 1:2], X[:, 2:3], X[:, 3:4]           # (N, 1): broadcast over cables
    gam = gains.gamma_c + X[:, 0:2] @ Kp.T + X[:, 2:4] @ Kd.T + Q @ np.asarray(gains.Kr, dtype=float).T
    if pid:
        gam = gam + X[:, 4:6] @ np.asarray(gains.Ki, dtype=float).T
    dx, dy = q0 - W[:, 0], q1 - W[:, 1]                                       # (N, 3)
    d = np.sqrt(dx * dx + dy * dy)
    u0, u1 = dx / d, dy / d
    uv = u0 * v0 + u1 * v1
    pv0, pv1 = v0 - uv * u0, v1 - uv * u1
    vpv = (v0 * v0 + v1 * v1) - uv * uv
    Rd = R * d
    t = inertia * vpv / Rd + gam
    tR = t / R
    h0 = -b * v0[:, 0] - np.sum(u0 * tR, axis=1)
    h1 = -b * v1[:, 0] - np.sum(u1 * tR, axis=1)
    uu01 = u0 * u1
    iR2 = inertia / (R * R)
    m00 = m + iR2 * np.sum(u0 * u0, axis=1)
    m01 = iR2 * np.sum(uu01, axis=1)
    m11 = m + iR2 * np.sum(u1 * u1, axis=1)
    det = m00 * m11 - m01 * m01
    n00, n01, n11 = m11 / det, -m01 / det, m00 / det
    a0 = (m11 * h0 - m01 * h1) / det
    a1 = (m00 * h1 - m01 * h0) / det
    fq = -inertia / (Rd * d)
    cq0 = (fq * (2.0 * uv * pv0 + vpv * u0) + Kp[:, 0]) / R
    cq1 = (fq * (2.0 * uv * pv1 + vpv * u1) + Kp[:, 1]) / R
    fv = 2.0 * inertia / Rd
    cv0 = (fv * pv0 + Kd[:, 0]) / R
    cv1 = (fv * pv1 + Kd[:, 1]) / R
    td = t / Rd
    p00, p11 = 1.0 - u0 * u0, 1.0 - u1 * u1
    # − (I/R²) Σ [(u·a) P + u (P a)ᵀ]/d joins the P t/(R d) term: e = t/(R d) + (I/R²)(u·a)/d
    ua = u0 * a0[:, None] + u1 * a1[:, None]
    e = td + iR2 * ua / d
    g0 = cq0 + iR2 * (a0[:, None] - ua * u0) / d
    g1 = cq1 + iR2 * (a1[:, None] - ua * u1) / d
    rq00 = -np.sum(p00 * e + u0 * g0, axis=1)
    rq01 = -np.sum(-uu01 * e + u0 * g1, axis=1)
    rq10 = -np.sum(-uu01 * e + u1 * g0, axis=1)
    rq11 = -np.sum(p11 * e + u1 * g1, axis=1)
    rv00 = -np.sum(u0 * cv0, axis=1) - b
    rv01 = -np.sum(u0 * cv1, axis=1)
    rv10 = -np.sum(u1 * cv0, axis=1)
    rv11 = -np.sum(u1 * cv1, axis=1) - b
    A = np.zeros((N, n, n))
    A[:, 0, 2] = A[:, 1, 3] = 1.0
    A[:, 2, 0], A[:, 2, 1] = n00 * rq00 + n01 * rq10, n00 * rq01 + n01 * rq11
    A[:, 3, 0], A[:, 3, 1] = n01 * rq00 + n11 * rq10, n01 * rq01 + n11 * rq11
    A[:, 2, 2], A[:, 2, 3] = n00 * rv00 + n01 * rv10, n00 * rv01 + n01 * rv11
    A[:, 3, 2], A[:, 3, 3] = n01 * rv00 + n11 * rv10, n01 * rv01 + n11 * rv11
    if pid:
        Ki = np.asarray(gains.Ki, dtype=float)
        ki00, ki01 = np.sum(u0 * Ki[:, 0], axis=1) / R, np.sum(u0 * Ki[:, 1], axis=1) / R
        ki10, ki11 = np.sum(u1 * Ki[:, 0], axis=1) / R, np.sum(u1 * Ki[:, 1], axis=1) / R
        A[:, 2, 4], A[:, 2, 5] = -(n00 * ki00 + n01 * ki10), -(n00 * ki01 + n01 * ki11)
        A[:, 3, 4], A[:, 3, 5] = -(n01 * ki00 + n11 * ki10), -(n01 * ki01 + n11 * ki11)
        A[:, 4, 0] = A[:, 5, 1] = 1.0
    return A
