r"""The second Lyapunov coefficient ``l2`` at a generalised Hopf (Bautin, GH) point, on MatCont's scale
(``nf_GH``; Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Sect. 8.7.1 and
Kuznetsov 1999, *SIAM J. Numer. Anal.* 36, for the formulas).

**Normalisation** (the one of :func:`~.normal_forms.first_lyapunov`): ``A q = i w q``,
``A^T p = -i w p``, ``<q, q> = 1``, ``<p, q> = 1`` with ``<u, v> = conj(u)^T v``.  On the centre
manifold ``x = w q + conj(w q) + sum h_jk w^j conj(w)^k / (j! k!)`` the Poincare normal form is

.. math::  w' = i\omega w + \tfrac12 G_{21} w|w|^2 + \tfrac1{12} G_{32} w|w|^4 + \dots,
           \qquad l_1 = \tfrac12 \mathrm{Re}\, G_{21}, \quad l_2 = \tfrac1{12} \mathrm{Re}\, G_{32},

i.e. ``l1 = Re c1`` and ``l2 = Re c2`` of ``w' = i w w + c1 w|w|^2 + c2 w|w|^4``: the radial
equation ``r' = r (beta + l1 r^2 + l2 r^4)`` in ``r = |w|``.  MatCont divides by neither ``omega``
(Kuznetsov's textbook values are ``l1 / omega``, ``l2 / omega``); ``l2`` scales with ``|q|^4``
(in coordinates ``x = S xi``: ``l2 = l2_xi / |S q_xi|^4``, same sign), does not depend on the phase
of ``q`` (``q -> e^{i phi} q``, ``p`` following: ``w -> e^{-i phi} w`` leaves ``G21``, ``G32``
unchanged), and ``l2 < 0`` means the cycle born on the subcritical side
(``l1 > 0``) folds back: a fold of cycles (LPC) curve starts at the GH point.  For the Cartesian
Bautin form in ``z = x + i y`` with ``z' = (beta + i w) z + c1 z|z|^2 + c2 z|z|^4``: ``z = sqrt2 w``,
so ``l1 = 2 Re c1`` and ``l2 = 4 Re c2``.

With ``B, C, D, E`` the 2nd to 5th derivatives of ``f`` in ``x`` (``h02 = conj h20``,
``h12 = conj h21``; every ``h`` solves a homological equation):

.. math::
   h_{20} &= (2i\omega - A)^{-1} B(q,q), \qquad h_{11} = -A^{-1} B(q,\bar q), \\
   h_{30} &= (3i\omega - A)^{-1}\,[C(q,q,q) + 3B(q,h_{20})], \\
   G_{21} &= \langle p, H_{21}\rangle, \quad H_{21} = C(q,q,\bar q) + B(\bar q,h_{20}) + 2B(q,h_{11}), \\
   \begin{pmatrix} A - i\omega & q \\ p^* & 0\end{pmatrix}\begin{pmatrix} h_{21}\\ s\end{pmatrix}
       &= \begin{pmatrix} G_{21} q - H_{21} \\ 0\end{pmatrix}  \quad(\langle p, h_{21}\rangle = 0), \\
   h_{31} &= (2i\omega - A)^{-1}\,[D(q,q,q,\bar q) + 3C(q,q,h_{11}) + 3C(q,\bar q,h_{20}) + 3B(h_{20},h_{11})
       + 3B(q,h_{21}) + B(\bar q,h_{30}) - 3G_{21} h_{20}], \\
   h_{22} &= -A^{-1}\,[D(q,q,\bar q,\bar q) + 4C(q,\bar q,h_{11}) + C(\bar q,\bar q,h_{20}) + C(q,q,h_{02})
       + 2B(h_{11},h_{11}) + 2B(q,h_{12}) + 2B(\bar q,h_{21}) + B(h_{20},h_{02})
       - 2(G_{21} + \bar G_{21}) h_{11}], \\
   G_{32} &= \langle p,\; E(q,q,q,\bar q,\bar q) + D(q,q,q,h_{02}) + 3D(q,\bar q,\bar q,h_{20})
       + 6D(q,q,\bar q,h_{11}) + C(\bar q,\bar q,h_{30}) + 3C(q,q,h_{12}) + 6C(q,\bar q,h_{21}) \\
       &\qquad + 3C(q,h_{20},h_{02}) + 6C(q,h_{11},h_{11}) + 6C(\bar q,h_{20},h_{11}) + 2B(\bar q,h_{31})
       + 3B(q,h_{22}) + B(h_{30},h_{02}) + 3B(h_{12},h_{20}) + 6B(h_{11},h_{21})\rangle .

(The ``G21`` term of ``h22`` vanishes at a GH point, where ``Re G21 = 0``; it is kept so that the
equation is the homological one everywhere.)

**Derivatives.**  Every form with at most one argument outside ``{q, conj q}`` is a matrix
``T_j[a] = D^j f_x [q^a, conj(q)^(j-a)]`` (``j <= 4``) applied to that argument.  These come from one
jet: along the ``N = 9`` real directions ``u_l = Re(e^{-i theta_l} q)`` (``theta_l = 2 pi l / N``) the
Jacobian ``f_x(x + t u_l)`` is sampled at ``t = k h``, ``|k| <= 5``, its Taylor coefficients in ``t``
fitted (degree 10: exact for polynomial fields of degree <= 11, error ``O(h^7)`` otherwise), and since
``D^j f_x[u_l]^j = 2^{-j} sum_a binom(j, a) e^{-i (2a - j) theta_l} T_j[a]`` the ``T_j[a]`` follow by
a discrete Fourier transform in ``theta`` (``91`` Jacobian evaluations).  The forms with two other
arguments are :meth:`~.problem.ContinuationProblem.B` / :meth:`~.problem.ContinuationProblem.C`.
With an analytic or complex-step Jacobian ``l2`` has a relative error of about ``1e-8``; with a
finite-difference Jacobian (``f`` neither analytic nor complex-safe) its rounding noise is amplified
by ``h^-4`` and ``l2`` is good to a few digits only (as MatCont's finite-difference ``nf_GH``).
"""

from __future__ import annotations

from math import comb, factorial

import numpy as np

from . import linalg as la
from .normal_forms import hopf_vectors
from .problem import ContinuationProblem

_JET_ORDER = 4                  # D^4 f_x: the 5th derivatives of f that G32 needs
_N_THETA = 2 * _JET_ORDER + 1   # frequencies -4..4 of theta are distinct modulo 9
_M = 5                          # samples t = k h, |k| <= _M
_H = 0.03                       # step in units of max(1, |x|^(1/2)) (balance of h^7 truncation and eps/h^4)


def hopf_jet(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, q: np.ndarray,
             A: np.ndarray | None = None) -> list[list[np.ndarray]]:
    r"""``T[j][a] = D^j f_x(x, p)[q^a, conj(q)^(j-a)]`` (complex ``n x n``) for ``j = 0..4``,
    ``a = 0..j`` (``T[0][0] = f_x``), so that e.g. ``B(q, v) = T[1][1] v``,
    ``D(q, q, conj q, v) = T[3][2] v``, ``E(q, q, q, conj q, conj q) = T[4][3] conj(q)``.

    From the Jacobian along the real directions ``u_l = Re(e^{-i theta_l} q)`` (module docstring):
    the Taylor coefficients ``c_j(l)`` of ``t -> f_x(x + t u_l)`` by interpolation on ``t = k h``,
    then ``T_j[a] = 2^j / binom(j, a) * mean_l( j! c_j(l) e^{i (2a - j) theta_l} )``."""
    x = np.asarray(x, dtype=float)
    if A is None:
        A = problem.jac_x(x, p)
    n = A.shape[0]
    h = _H * max(1.0, float(np.linalg.norm(x)) ** 0.5)
    ks = np.arange(-_M, _M + 1)
    # Taylor coefficients in the scaled variable s = t / h: V c = samples, V[k, j] = k^j
    V = np.vander(ks.astype(float), 2 * _M + 1, increasing=True)
    Vinv = np.linalg.inv(V)[: _JET_ORDER + 1]          # only the rows j <= 4 are used
    thetas = 2 * np.pi * np.arange(_N_THETA) / _N_THETA
    # D^j f_x along u_l, j = 1..4, for every l
    diag = np.empty((_N_THETA, _JET_ORDER + 1, n, n))
    samples = np.empty((ks.size, n, n))
    for l, th in enumerate(thetas):
        u = np.cos(th) * q.real + np.sin(th) * q.imag
        for i, k in enumerate(ks):
            samples[i] = A if k == 0 else problem.jac_x(x + (k * h) * u, p)
        c = np.tensordot(Vinv, samples, axes=(1, 0))   # (order+1, n, n), coefficients of s^j
        for j in range(_JET_ORDER + 1):
            diag[l, j] = c[j] * (factorial(j) / h ** j)
    T: list[list[np.ndarray]] = [[A.astype(complex)]]
    for j in range(1, _JET_ORDER + 1):
        row = []
        for a in range(j + 1):
            wts = np.exp(1j * (2 * a - j) * thetas) / _N_THETA
            row.append(np.tensordot(wts, diag[:, j], axes=(0, 0)) * (2.0 ** j / comb(j, a)))
        T.append(row)
    return T


def second_lyapunov(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, omega: float | None = None,
                    A: np.ndarray | None = None) -> dict:
    """The second Lyapunov coefficient ``l2 = Re G32 / 12`` at a GH point ``(x, p)`` (MatCont's
    ``nf_GH`` scale; formulas and normalisation in the module docstring).

    Returns ``{'l2', 'l1', 'g21', 'g32', 'omega', 'q', 'p'}``: ``l1 = Re G21 / 2`` from the same jet
    (the value :func:`~.normal_forms.first_lyapunov` gives, ~0 at a GH point) and the complex
    ``G21``, ``G32``.  ``l2`` is meaningful where ``l1 = 0``; elsewhere the value depends on the
    normalisation ``<p, h21> = 0``."""
    x = np.asarray(x, dtype=float)
    p = np.asarray(p, dtype=float)
    if A is None:
        A = problem.jac_x(x, p)
    omega, q, pv = hopf_vectors(A, omega)
    n = A.shape[0]
    T = hopf_jet(problem, x, p, q, A)
    qb = q.conj()
    I = np.eye(n)

    def B(u, v):
        return problem.B(x, p, u, v)

    def C(u, v, w):
        return problem.C(x, p, u, v, w)

    h20 = la.solve(2j * omega * I - A, T[1][1] @ q)
    h11 = -la.solve(A, (T[1][1] @ qb).real)            # B(q, conj q) is real
    h30 = la.solve(3j * omega * I - A, T[2][2] @ q + 3 * (T[1][1] @ h20))
    H21 = T[2][2] @ qb + T[1][0] @ h20 + 2 * (T[1][1] @ h11)
    g21 = complex(np.vdot(pv, H21))
    M = np.zeros((n + 1, n + 1), dtype=complex)
    M[:n, :n] = A - 1j * omega * I
    M[:n, n] = q
    M[n, :n] = pv.conj()
    h21 = la.solve(M, np.concatenate([g21 * q - H21, [0.0]]))[:n]
    h02, h12 = h20.conj(), h21.conj()
    B2011 = B(h20, h11)
    H31 = (T[3][3] @ qb + 3 * (T[2][2] @ h11) + 3 * (T[2][1] @ h20) + 3 * B2011 + 3 * (T[1][1] @ h21)
           + T[1][0] @ h30 - 3 * g21 * h20)
    h31 = la.solve(2j * omega * I - A, H31)
    H22 = (T[3][2] @ qb + 4 * (T[2][1] @ h11) + T[2][0] @ h20 + T[2][2] @ h02 + 2 * B(h11, h11)
           + 2 * (T[1][1] @ h12) + 2 * (T[1][0] @ h21) + B(h20, h02) - 2 * (g21 + g21.conjugate()) * h11)
    h22 = -la.solve(A, H22.real)                       # H22 is real (its terms pair with their conjugates)
    H32 = (T[4][3] @ qb + T[3][3] @ h02 + 3 * (T[3][1] @ h20) + 6 * (T[3][2] @ h11) + T[2][0] @ h30
           + 3 * (T[2][2] @ h12) + 6 * (T[2][1] @ h21) + 3 * C(q, h20, h02) + 6 * C(q, h11, h11)
           + 6 * C(qb, h20, h11) + 2 * (T[1][0] @ h31) + 3 * (T[1][1] @ h22) + B(h30, h02) + 3 * B(h12, h20)
           + 6 * B(h11, h21))
    g32 = complex(np.vdot(pv, H32))
    return {"l2": g32.real / 12.0, "l1": g21.real / 2.0, "g21": g21, "g32": g32, "omega": omega, "q": q,
            "p": pv}
