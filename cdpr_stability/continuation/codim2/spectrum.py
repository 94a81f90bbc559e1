r"""Test functions over a spectrum, shared by the fold and Hopf curves (:mod:`.fold`, :mod:`.hopf`).

With the eigenvalues ``l_i`` of ``f_x`` and ``R`` the spectrum without the eigenvalues nearest the
curve's own critical ones (0 on a fold curve, ``+-i omega`` on a Hopf curve):

.. math::  \psi_{ZH} = \prod_{l \in R} \frac{l}{1 + |l|}, \qquad
           \psi_{HH} = \prod_{i<j,\ l_i, l_j \in R} \frac{l_i + l_j}{1 + |l_i| + |l_j|}.

``psi_ZH`` changes sign when a real eigenvalue of ``R`` crosses 0, ``psi_HH`` when a pair of ``R``
sums to 0 (a second Hopf pair, or a neutral saddle).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

_TRIU: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def spectrum_tests(eig: np.ndarray, targets: Sequence[complex]) -> tuple[int, float, float]:
    """``(n_unstable(eig), prod_l l/(1 + |l|), pair_sum_test)`` with the last two over ``eig``
    without the entries nearest to ``targets`` (each removed once; :func:`~.events.remove_nearest`),
    on Python complex numbers (a handful of eigenvalues: cheaper than a dozen tiny-array ops)."""
    ev = eig.tolist()
    if not ev:
        return 0, 1.0, 1.0
    mag = [abs(lam) for lam in ev]
    thr = 1e-11 * (1.0 + max(mag))
    n_un = 0
    for lam in ev:
        if lam.real > thr:
            n_un += 1
    rest = list(zip(ev, mag))
    for tg in targets:
        if rest:
            dist = [abs(lam - tg) for lam, _ in rest]
            del rest[dist.index(min(dist))]         # the first of the nearest, as min() would pick
    prod1 = 1.0
    prod2 = 1.0
    for a, (li, ai) in enumerate(rest):
        mi = 1.0 + ai
        prod1 *= li / mi
        for lj, aj in rest[a + 1:]:
            prod2 *= (li + lj) / (mi + aj)
    return n_un, float(complex(prod1).real), float(complex(prod2).real)


def pair_sum_array(eig: np.ndarray) -> float:
    """``prod_{i<j} (l_i + l_j)/(1 + |l_i| + |l_j|)`` (:func:`~.events.pair_sum_test`, with the index
    pairs cached per size: ``np.triu_indices`` costs more than the product itself)."""
    n = eig.size
    if n < 2:
        return 1.0
    ij = _TRIU.get(n)
    if ij is None:
        ij = _TRIU[n] = np.triu_indices(n, 1)
    i, j = ij
    a = np.abs(eig)
    return float(np.prod((eig[i] + eig[j]) / (1.0 + a[i] + a[j])).real)
