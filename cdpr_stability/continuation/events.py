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

from functools import lru_cache

import numpy as np

# below this many eigenvalues the n(n-1)/2 pair products are cheaper as Python complex arithmetic
# than as (fancy-indexed) numpy arrays
_SCALAR_N = 12


@lru_cache(maxsize=None)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, 1)``, computed once per ``n``."""
    return np.triu_indices(n, 1)


def pair_sum_test(eig: np.ndarray) -> float:
    """``prod_{i<j} (l_i + l_j)/(1 + |l_i| + |l_j|)`` (real); 1.0 for fewer than two eigenvalues."""
    n = eig.size
    if n < 2:
        return 1.0
    if n <= _SCALAR_N:
        ev = eig.tolist()
        mag = [abs(lam) for lam in ev]
        prod = 1.0
        for a in range(n - 1):
            la, ma = ev[a], 1.0 + mag[a]
            for b in range(a + 1, n):
                prod *= (la + ev[b]) / (ma + mag[b])
        return float(prod.real)
    i, j = _pairs(n)
    s = (eig[i] + eig[j]) / (1.0 + np.abs(eig[i]) + np.abs(eig[j]))
    return float(np.prod(s).real)


def closest_pair(eig: np.ndarray) -> tuple[int, int]:
    """Indices of the eigenvalue pair with the smallest normalised sum ``|l_i + l_j|``."""
    i, j = _pairs(eig.size)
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
    """Number of eigenvalues with positive real part (tiny real parts from rounding count as zero):
    ``#{i : Re l_i > 1e-11 (1 + max_j |l_j|)}``."""
    if eig.size <= _SCALAR_N:
        ev = eig.tolist()
        if not ev:
            return 0
        thr = 1e-11 * (1.0 + max(abs(lam) for lam in ev))
        return sum(1 for lam in ev if lam.real > thr)
    scale = 1.0 + float(np.max(np.abs(eig)))
    return int(np.count_nonzero(eig.real > 1e-11 * scale))


def stability_and_pair_sum(eig: np.ndarray) -> tuple[int, float]:
    """``(n_unstable(eig), pair_sum_test(eig))`` in one pass over the eigenvalues (both are needed at
    every equilibrium point)."""
    n = eig.size
    if n > _SCALAR_N:
        return n_unstable(eig), pair_sum_test(eig)
    ev = eig.tolist()
    mag = [abs(lam) for lam in ev]
    if not ev:
        return 0, 1.0
    thr = 1e-11 * (1.0 + max(mag))
    n_un = sum(1 for lam in ev if lam.real > thr)
    prod = 1.0
    for a in range(n - 1):
        la, ma = ev[a], 1.0 + mag[a]
        for b in range(a + 1, n):
            prod *= (la + ev[b]) / (ma + mag[b])
    return n_un, float(prod.real)


def remove_nearest(eig: np.ndarray, targets) -> np.ndarray:
    """``eig`` without the entries nearest to each of ``targets`` (each removed once)."""
    keep = np.ones(eig.size, dtype=bool)
    for tg in targets:
        d = np.abs(eig - tg)
        d[~keep] = np.inf
        keep[int(np.argmin(d))] = False
    return eig[keep]
