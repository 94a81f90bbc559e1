r"""Tangent predictor for an implicit curve ``F(z) = 0``, ``F: R^N -> R^(N-1)``.

The unit tangent ``t`` spans the null space of the Jacobian ``F_z``; it is computed from the bordered
system

.. math::  \begin{pmatrix} F_z(z) \\ t_{\rm ref}^T \end{pmatrix} t = e_N, \qquad t \leftarrow t/\|t\|,

which also fixes the orientation (``t . t_ref > 0``): ``t_ref`` is the previous tangent, so the
direction of travel is kept through folds.  The predictor is ``z_pred = z + h t`` (``h`` the
arclength step); a secant ``(z_k - z_{k-1})/|.|`` can be used as ``t_ref`` as well.
"""

from __future__ import annotations

import numpy as np

from .errors import SingularSystemError


def tangent(J: np.ndarray, t_ref: np.ndarray) -> np.ndarray:
    """Unit null vector of ``J`` (shape (N-1, N)) oriented along ``t_ref``."""
    N = J.shape[1]
    A = np.vstack([J, t_ref[None, :]])
    rhs = np.zeros(N)
    rhs[-1] = 1.0
    try:
        t = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        # exactly singular bordered matrix: fall back to the SVD null vector
        return initial_tangent(J, t_ref)
    nt = np.linalg.norm(t)
    if not np.isfinite(nt) or nt == 0.0:
        return initial_tangent(J, t_ref)
    t /= nt
    return t


def initial_tangent(J: np.ndarray, ref: np.ndarray | None = None, index: int | None = None, sign: float = 1.0) -> np.ndarray:
    """Null vector of ``J`` from the SVD (smallest right singular vector).

    Orientation: along ``ref`` if given, else ``sign * t[index] > 0`` (``index`` defaults to the last
    unknown, i.e. the free parameter).
    """
    _, sv, Vt = np.linalg.svd(J)
    t = Vt[-1].copy()
    if sv.size and sv[-1] < 1e-13 * max(1.0, sv[0]):
        pass  # rank-deficient F_z: a branch point; the smallest vector is still a valid null vector
    if ref is not None:
        if t @ ref < 0:
            t = -t
        return t
    k = (J.shape[1] - 1) if index is None else index
    if abs(t[k]) < 1e-12:
        # the tangent has no component along the preferred unknown: orient by its largest entry
        k = int(np.argmax(np.abs(t)))
    if sign * t[k] < 0:
        t = -t
    return t


def predict(z: np.ndarray, t: np.ndarray, h: float) -> np.ndarray:
    """Euler (tangent) predictor ``z + h t``."""
    return z + h * t


def secant(z_prev: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unit secant ``(z - z_prev)/|z - z_prev|``."""
    d = z - z_prev
    n = np.linalg.norm(d)
    if n == 0.0:
        raise SingularSystemError("secant of two identical points")
    return d / n
