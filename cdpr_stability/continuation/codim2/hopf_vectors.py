r"""Small dense algebra of the Hopf curve's bordered bases (:mod:`.hopf`), on 2x2 Python floats.

The bordered solutions ``V, W`` (``n x 2``) span the real invariant subspaces of ``+-i omega``; these
helpers orthonormalise them (``V = Q R``), invert the 2x2 factors and turn them into the complex
eigenvectors ``q = V xi``, ``p = W eta`` of :func:`~.normal_forms.hopf_vectors` without forming an
``n x n`` eigenproblem.
"""

from __future__ import annotations

import math

import numpy as np


def qr2(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thin QR of an ``n x 2`` matrix by Gram-Schmidt: ``V = Q R``, ``Q^T Q = I``, ``R`` upper triangular."""
    v0, v1 = V[:, 0], V[:, 1]
    r00 = float(np.sqrt(v0 @ v0))
    q0 = v0 / r00
    r01 = float(q0 @ v1)
    u = v1 - r01 * q0
    r11 = float(np.sqrt(u @ u))
    Q = np.empty_like(V)
    Q[:, 0] = q0
    Q[:, 1] = u / r11
    return Q, np.array([[r00, r01], [0.0, r11]])


def inv2(R: np.ndarray) -> np.ndarray:
    """Inverse of a 2x2 matrix (adjugate / determinant)."""
    a, b, c, d = R[0, 0], R[0, 1], R[1, 0], R[1, 1]
    det = a * d - b * c
    return np.array([[d, -b], [-c, a]]) / det


def hopf_transforms(K: list, Lt: list, gV: list, WtV: list) -> tuple[list, list] | None:
    r"""The real 2x2 ``(T_q, T_p)`` (nested lists) with ``q = V (T_q[:, 0] + i T_q[:, 1])`` and
    ``p = W (T_p[:, 0] + i T_p[:, 1])`` of :meth:`HopfCurveSystem._hopf_vectors`, from 2x2 Python
    floats only: ``K = C^T A V``, ``Lt = L^T = W^T A B``, the Gram matrices ``gV = V^T V`` and
    ``WtV = W^T V``.  ``K xi = lambda xi`` (``Im lambda > 0``), ``L eta = conj(lambda) eta``; the
    normalisations ``<q, q> = xi^H gV xi = 1``, ``q^T q = xi^T gV xi`` real positive (``Re q _|_ Im q``),
    ``<p, q> = eta^H WtV xi = 1``.  ``None`` if ``K`` or ``L`` has real eigenvalues (not a Hopf point)."""
    (k00, k01), (k10, k11) = K
    tr, det = k00 + k11, k00 * k11 - k01 * k10
    disc = 0.25 * tr * tr - det
    (l00, l10), (l01, l11) = Lt
    trL, detL = l00 + l11, l00 * l11 - l01 * l10
    discL = 0.25 * trL * trL - detL
    if not (disc < 0 and discL < 0):
        return None
    lam = complex(0.5 * tr, math.sqrt(-disc))
    a0, a1, b0, b1 = k01, lam - k00, lam - k11, k10     # eigenvector: a column of adj(K - lam I)
    x0, x1 = (a0, a1) if abs(a0) + abs(a1) >= abs(b0) + abs(b1) else (b0, b1)
    (g00, g01), (_, g11) = gV
    qq = g00 * x0 * x0 + 2.0 * g01 * x0 * x1 + g11 * x1 * x1            # q^T q (|r|^2 - |s|^2 + 2i r.s)
    nq2 = (g00 * abs(x0) ** 2 + g11 * abs(x1) ** 2
           + 2.0 * g01 * (x0.conjugate() * x1).real)                   # <q, q>
    rot = (abs(qq) / qq) ** 0.5 if qq != 0 else 1.0
    c = rot / math.sqrt(nq2)
    x0, x1 = x0 * c, x1 * c                     # q = V (x0, x1)
    mu = complex(0.5 * trL, -math.sqrt(-discL))
    a0, a1, b0, b1 = l01, mu - l00, mu - l11, l10
    e0, e1 = (a0, a1) if abs(a0) + abs(a1) >= abs(b0) + abs(b1) else (b0, b1)
    (m00, m01), (m10, m11) = WtV
    sc = (e0.conjugate() * (m00 * x0 + m01 * x1) + e1.conjugate() * (m10 * x0 + m11 * x1))  # <p, q>
    if sc == 0:
        return None
    sc = sc.conjugate()
    e0, e1 = e0 / sc, e1 / sc
    return [[x0.real, x0.imag], [x1.real, x1.imag]], [[e0.real, e0.imag], [e1.real, e1.imag]]
