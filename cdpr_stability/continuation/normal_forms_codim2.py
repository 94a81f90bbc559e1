r"""Normal-form coefficients of the codim-2 equilibrium bifurcations on fold curves (Kuznetsov,
*Elements of Applied Bifurcation Theory*, 3rd ed., Sects. 8.2 and 8.4; MatCont's ``nf_CP`` /
``nf_BT``).

``A = f_x``, ``B(u, v)`` and ``C(u, v, w)`` are the 1st, 2nd and 3rd derivatives of f in x, as in
:mod:`.normal_forms`; ``<u, v> = u^T v`` (all vectors here are real).

**Cusp (CP).**  ``A`` has a simple zero eigenvalue and the fold coefficient vanishes:

.. math::  A q = 0, \quad A^T p = 0, \quad \langle q, q\rangle = 1, \quad \langle p, q\rangle = 1, \qquad
           a = \tfrac12 \langle p, B(q, q)\rangle = 0,

.. math::  h_2 = -A^{INV} B(q, q), \qquad c = \tfrac16 \langle p, C(q,q,q) + 3 B(q, h_2)\rangle,

where ``A^INV r`` is the ``h`` of the bordered system ``[[A, p], [q^T, 0]] [h; s] = [r; 0]`` (the
solution of ``A h = r`` with ``<q, h> = 0`` when ``<p, r> = 0``, as at a CP; off it, ``s`` absorbs the
component of ``r`` that violates the Fredholm condition).  The restriction to the centre manifold
``x = w q + w^2 h_2 / 2 + O(w^3)`` is ``w' = a w^2 + c w^3 + O(w^4)`` (plus the unfolding terms).
For ``x' = b1 + b2 x + s x^3`` at the origin: ``q = p = 1``, ``c = s``.

*Normalisation.*  ``q -> -q`` (with ``p -> -p``) leaves ``c`` unchanged and flips ``a``; we orient
``q`` as :func:`.normal_forms.fold_coefficient` does (largest-magnitude entry positive).  In new
coordinates ``x = S xi`` (any invertible ``S``) ``q`` becomes ``S q_xi / |S q_xi|`` and ``c`` becomes
``c_xi / |S q_xi|^2``: the **sign of c** (the CP type) is invariant under every invertible linear
change of coordinates, orientation-reversing ones included; its value is invariant under
orthogonal ``S`` only.

**Bogdanov-Takens (BT).**  ``A`` has a double zero eigenvalue with a single Jordan block:

.. math::  A q_0 = 0, \quad A q_1 = q_0, \quad A^T p_1 = 0, \quad A^T p_0 = p_1,

.. math::  \langle p_0, q_0\rangle = \langle p_1, q_1\rangle = 1, \quad
           \langle p_1, q_0\rangle = \langle p_0, q_1\rangle = 0, \qquad
           \langle q_0, q_0\rangle = 1, \quad \langle q_0, q_1\rangle = 0,

.. math::  a = \tfrac12 \langle p_1, B(q_0, q_0)\rangle, \qquad
           b = \langle p_0, B(q_0, q_0)\rangle + \langle p_1, B(q_0, q_1)\rangle,

the coefficients of ``w0' = w1, w1' = beta1 + beta2 w0 + a w0^2 + b w0 w1 + ...`` on the centre
manifold ``x = w0 q0 + w1 q1 + O(|w|^2)``.  For ``x' = y, y' = b1 + b2 x + a x^2 + b x y`` at the
origin: ``q0 = p0 = e1``, ``q1 = p1 = e2`` and the coefficients are ``(a, b)``.  The chains come
from bordered systems ``[[A, p~], [q~^T, 0]]`` (``q~``, ``p~`` the singular vectors of the smallest
singular value), never from an eigen-decomposition of the defective ``A``.

*Normalisation.*  ``<p1, q0> = 0`` and ``<p1, q1> = <p0, q0>`` hold for every Jordan chain; the free
choices are the scale of ``q0`` (``|q0| = 1`` and the orientation of :func:`.normal_forms._orient`),
``q1 -> q1 + gamma q0`` (fixed by ``<q0, q1> = 0``; ``b`` does not depend on it once ``p0`` follows
with ``<p0, q1> = 0``) and ``p0 -> p0 + nu p1`` (fixed by ``<p0, q1> = 0``; ``b`` *does* depend on it,
by ``2 a nu``).  Scaling ``q0`` by ``lambda`` scales ``(a, b)`` by ``lambda`` (``w -> w / lambda``);
in coordinates ``x = S xi`` (any invertible ``S``): ``(a, b) = lambda (a_xi, b_xi)`` with
``lambda = +-1 / |S q0_xi|`` (the sign set by the orientation of ``S q0_xi``).  Invariant: the ratio
``a / b`` and the **sign of a b** (the BT type: the normal form ``w1' = ... + w0^2 + s w0 w1`` with
``s = sign(a b)`` after rescaling ``w`` and time); not invariant: the signs of ``a`` and ``b``
separately (they follow the orientation of ``q0``) and their magnitudes (unless ``S`` is orthogonal).
"""

from __future__ import annotations

import numpy as np
from numpy.linalg import LinAlgError

from . import linalg as la
from .normal_forms import _orient
from .problem import ContinuationProblem

#: default relative tolerance of the checks that the point is a CP / BT (see ``tol`` below)
DEFAULT_TOL = 1e-6


def _null_borders(A: np.ndarray, tol: float, what: str) -> np.ndarray:
    """The bordered matrix ``M = [[A, p~], [q~^T, 0]]`` with ``q~``, ``p~`` the unit right / left
    singular vectors of the smallest singular value of ``A``, after checking that it is ~0 and the
    next one is not: ``M`` is then well conditioned (``p~`` spans the left kernel, which is not in
    the range of ``A``, and ``q~`` the kernel)."""
    n = A.shape[0]
    U, sv, Vt = np.linalg.svd(A)
    scale = 1.0 + float(sv[0])
    if sv[-1] > tol * scale:
        raise ValueError(f"not a {what} point: f_x has no zero eigenvalue (smallest singular value "
                         f"{sv[-1]:.3g}, tolerance {tol * scale:.3g})")
    if n > 1 and sv[-2] <= tol * scale:
        raise ValueError(f"not a {what} point: the zero eigenvalue of f_x has geometric multiplicity >= 2 "
                         f"(singular values {sv[-2]:.3g}, {sv[-1]:.3g})")
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = U[:, -1]
    M[n, :n] = Vt[-1]
    return M


def _bordered_solve(M: np.ndarray, rhs: np.ndarray | None, what: str, last: float = 0.0) -> tuple[np.ndarray, float]:
    """``(h, s)`` with ``M [h; s] = [rhs; last]`` (``rhs = None``: zero)."""
    e = np.zeros(M.shape[0])
    if rhs is not None:
        e[:-1] = rhs
    e[-1] = last
    try:
        sol = la.solve(M, e)
    except LinAlgError:
        raise ValueError(f"not a {what} point: the bordered system is singular") from None
    return sol[:-1], float(sol[-1])


def cusp_coefficient(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, *,
                     tol: float = DEFAULT_TOL) -> dict:
    """Cusp normal-form coefficient ``c`` (module docstring) at the CP ``(x, p)``.

    Returns ``{'c', 'a', 'q', 'p'}``: ``a`` is the fold coefficient, ~0 at a CP (reported, not
    checked: its size is the distance from the CP in the normalisation of ``q``).  Raises
    :class:`ValueError` when ``f_x`` has no zero eigenvalue (smallest singular value above
    ``tol (1 + |f_x|_2)``), when it is not simple (a second singular value that small, or
    ``|<p~, q>| <= tol`` for the unit null vectors: a BT point, where ``<p, q> = 1`` is impossible).
    """
    x, p = np.asarray(x, dtype=float), np.asarray(p, dtype=float)
    A = problem.jac_x(x, p)
    M = _null_borders(A, tol, "cusp")
    n = A.shape[0]
    # refine the singular vectors into null vectors of A (they are, to rounding, at an exact CP;
    # the bordered solution stays well defined a little off it)
    q = _bordered_solve(M, None, "cusp", 1.0)[0]
    q = _orient(q / la.norm(q))
    w = _bordered_solve(M.T, None, "cusp", 1.0)[0]
    wq = float(w @ q)
    if abs(wq) <= tol * la.norm(w):
        raise ValueError(f"not a cusp point: <p, q> = {wq / la.norm(w):.3g} for unit null vectors, the zero "
                         "eigenvalue is (near) double (a Bogdanov-Takens point)")
    pv = w / wq
    Bqq = problem.B(x, p, q, q)
    a = 0.5 * float(pv @ Bqq)
    # A^INV with the exact null vectors as borders: <q, h2> = 0 (the normalisation of the formula)
    M2 = np.zeros((n + 1, n + 1))
    M2[:n, :n] = A
    M2[:n, n] = pv
    M2[n, :n] = q
    h2, _ = _bordered_solve(M2, -Bqq, "cusp")
    c = float(pv @ (problem.C(x, p, q, q, q) + 3.0 * problem.B(x, p, q, h2))) / 6.0
    return {"c": c, "a": a, "q": q, "p": pv}


def bogdanov_takens_coefficients(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, *,
                                 tol: float = DEFAULT_TOL) -> dict:
    """Bogdanov-Takens normal-form coefficients ``(a, b)`` (module docstring) at the BT ``(x, p)``.

    Returns ``{'a', 'b', 'q0', 'q1', 'p0', 'p1'}`` with the normalisation of the module docstring
    (``|q0| = 1``, largest-magnitude entry of ``q0`` positive).  Raises :class:`ValueError` when
    ``n < 2``, when ``f_x`` has no zero eigenvalue (smallest singular value above
    ``tol (1 + |f_x|_2)``), when its kernel is two-dimensional (no single Jordan block), or when the
    zero eigenvalue is not double: the Jordan chain ``A q1 = q0`` needs ``q0`` in the range of ``A``,
    i.e. ``<p~, q0> = 0`` for the unit left null vector ``p~``; it must be ``<= tol``.
    """
    x, p = np.asarray(x, dtype=float), np.asarray(p, dtype=float)
    A = problem.jac_x(x, p)
    n = A.shape[0]
    if n < 2:
        raise ValueError("not a Bogdanov-Takens point: a double zero eigenvalue needs n >= 2")
    M = _null_borders(A, tol, "Bogdanov-Takens")
    q0 = _bordered_solve(M, None, "Bogdanov-Takens", 1.0)[0]
    q0 = _orient(q0 / la.norm(q0))
    # A q1 + s p~ = q0: s = <p~, q0> / |p~|^2 is the obstruction to the chain (0 exactly at a BT)
    q1, s = _bordered_solve(M, q0, "Bogdanov-Takens")
    if abs(s) > tol:
        raise ValueError(f"not a Bogdanov-Takens point: <p, q0> = {s:.3g} for unit null vectors, the zero "
                         "eigenvalue is simple (no Jordan chain A q1 = q0)")
    q1 -= (q0 @ q1) * q0              # A q0 = 0: still a chain, now <q0, q1> = 0
    p1 = _bordered_solve(M.T, None, "Bogdanov-Takens", 1.0)[0]
    p0, _ = _bordered_solve(M.T, p1, "Bogdanov-Takens")
    # one common scale keeps A^T p0 = p1; then p0 -> p0 + nu p1 for <p0, q1> = 0
    k = 1.0 / float(p1 @ q1)
    p1 *= k
    p0 *= k
    p0 -= float(p0 @ q1) * p1
    B00 = problem.B(x, p, q0, q0)
    a = 0.5 * float(p1 @ B00)
    b = float(p0 @ B00) + float(p1 @ problem.B(x, p, q0, q1))
    return {"a": a, "b": b, "q0": q0, "q1": q1, "p0": p0, "p1": p1}
