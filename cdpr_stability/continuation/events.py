r"""Test functions for special points (MatCont conventions) and eigenvalue classification helpers.

On an equilibrium curve ``z = (x, alpha)`` with unit tangent ``t``:

* LP (fold):   :math:`\psi_{LP} = t_{\alpha}` (last tangent component);
* BP (branch): :math:`\psi_{BP} = \det\begin{pmatrix} f_x & f_\alpha \\ t^T \end{pmatrix}`;
* H (Hopf):    :math:`\psi_H = \prod_{i<j} (\lambda_i + \lambda_j) / (1 + |\lambda_i| + |\lambda_j|)`,
  which has the sign of ``det(2 f_x (.) I)`` (bialternate product) but is bounded; it vanishes both at
  Hopf points and at **neutral saddles** (real pair ``lambda, -lambda``), so a located zero is only
  accepted as H when the pair with the smallest sum is a complex pair ``+-i omega``, ``omega > 0``.

The location itself is done by the generic driver (:mod:`.engine`, Brent's method along the chord
with Newton correction onto the curve).
"""

from __future__ import annotations

import numpy as np


def pair_sum_test(eig: np.ndarray) -> float:
    """``prod_{i<j} (l_i + l_j)/(1 + |l_i| + |l_j|)`` (real); 1.0 for fewer than two eigenvalues."""
    n = eig.size
    if n < 2:
        return 1.0
    i, j = np.triu_indices(n, 1)
    s = (eig[i] + eig[j]) / (1.0 + np.abs(eig[i]) + np.abs(eig[j]))
    return float(np.prod(s).real)


def closest_pair(eig: np.ndarray) -> tuple[int, int]:
    """Indices of the eigenvalue pair with the smallest normalised sum ``|l_i + l_j|``."""
    i, j = np.triu_indices(eig.size, 1)
    s = np.abs(eig[i] + eig[j]) / (1.0 + np.abs(eig[i]) + np.abs(eig[j]))
    k = int(np.argmin(s))
    return int(i[k]), int(j[k])


def imaginary_pair(eig: np.ndarray, tol: float) -> float | None:
    """``omega`` if the pair with the smallest sum is ``+-i omega`` with ``omega > tol (1 + max|l|)``,
    else ``None`` (e.g. a neutral saddle ``+-lambda``)."""
    if eig.size < 2:
        return None
    i, j = closest_pair(eig)
    li, lj = eig[i], eig[j]
    scale = 1.0 + float(np.max(np.abs(eig)))
    if abs(li.imag) > tol * scale and abs(li - np.conj(lj)) <= 1e-6 * scale and abs(li.real) <= 1e-6 * scale:
        return float(abs(li.imag))
    return None


def n_unstable(eig: np.ndarray) -> int:
    """Number of eigenvalues with positive real part (tiny real parts from rounding count as zero)."""
    scale = 1.0 + (float(np.max(np.abs(eig))) if eig.size else 0.0)
    return int(np.count_nonzero(eig.real > 1e-11 * scale))


def remove_nearest(eig: np.ndarray, targets) -> np.ndarray:
    """``eig`` without the entries nearest to each of ``targets`` (each removed once)."""
    keep = np.ones(eig.size, dtype=bool)
    for tg in targets:
        d = np.abs(eig - tg)
        d[~keep] = np.inf
        keep[int(np.argmin(d))] = False
    return eig[keep]
