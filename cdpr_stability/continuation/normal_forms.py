r"""Normal-form coefficients of codim-1 equilibrium bifurcations (Kuznetsov, *Elements of Applied
Bifurcation Theory*, 3rd ed., Sects. 3.5, 5.4 and 8.7; MatCont's ``nf_LP`` / ``nf_H``).

``B(u, v)`` and ``C(u, v, w)`` are the 2nd and 3rd derivatives of f in x (multilinear forms), taken
by central differences of the directional derivative ``f_x u`` (see :class:`~.problem.ContinuationProblem`).

**Fold (LP).**  ``A q = 0``, ``A^T p = 0``, ``|q| = 1``, ``<p, q> = 1``; the restriction to the centre
manifold is ``eta' = b (alpha - alpha_0) + a eta^2 + ...`` with

.. math::  a = \tfrac12 \langle p, B(q, q)\rangle, \qquad b = \langle p, f_\alpha \rangle .

MatCont's ``nf_LP`` has the same normalisation.  The signs of ``a`` and ``b`` depend on the
orientation of ``q`` (``q -> -q`` with ``p -> -p`` flips both; ``a b`` and ``a / b`` do not change); we
orient ``q`` so that its largest-magnitude entry is positive.  In coordinates ``x = S xi`` the
coefficients scale as ``a = a_xi / |S q_xi|``, ``b = b_xi |S q_xi|`` (``|q| = 1`` is not invariant;
orthogonal ``S`` keeps the values).  For ``x' = mu - x^2``: ``q = p = 1``, ``a = -1``.

**Hopf (H).**  ``A q = i w q``, ``A^T p = -i w p``, ``<q, q> = 1``, ``<p, q> = 1`` with
``<u, v> = conj(u)^T v``.  The first Lyapunov coefficient is reported **on MatCont's scale**
(``nf_H``: no division by ``omega``):

.. math::  l_1 = \tfrac12\,\mathrm{Re}\Big(\langle p, C(q,q,\bar q)\rangle
           - 2\langle p, B(q, A^{-1}B(q,\bar q))\rangle
           + \langle p, B(\bar q, (2i\omega I - A)^{-1}B(q,q))\rangle\Big) = \mathrm{Re}\, c_1,

the real part of the coefficient ``c_1`` of the Poincare normal form
``w' = i omega w + c_1 w |w|^2 + ...`` in the coordinate ``w = <p, x>``.  Kuznetsov's textbook
value (*Elements*, eq. (3.20)/(5.62)) is ``l1 / omega``; :func:`first_lyapunov` returns it as
``l1_textbook``.  Only the sign is used for decisions (GH test function, criticality), and both
scales have the same sign.

``l1 < 0``: supercritical (stable cycles), ``l1 > 0``: subcritical.  **Normalisation**: ``l1`` scales
with ``|q|^2``; with ``<q,q> = 1`` the Cartesian form of ``r' = mu r + s r^3, theta' = omega``
(i.e. ``x' = mu x - omega y + s x (x^2+y^2)``, ...) gives ``l1 = 2 s`` (textbook ``2 s / omega``; the
complex coordinate is ``w = <p, x>`` with ``|x|^2 = 2 |w|^2``, so ``z = x + i y = sqrt2 w`` and
``c_1 = 2 s``).  Multiply by ``1/2`` to get the coefficient ``s`` of the normal form written in
``z = x + i y``.  The phase of ``q`` (``q -> e^{i phi} q``, ``p`` following) does not change ``l1``;
in coordinates ``x = S xi``, ``l1 = l1_xi / |S q_xi|^2`` (same sign: the criticality is a property
of the system, the value one of the coordinates).  ``l2`` at GH points: :mod:`.normal_forms_gh`.
"""

from __future__ import annotations

import numpy as np

from . import linalg as la
from .problem import ContinuationProblem


def _orient(v: np.ndarray) -> np.ndarray:
    k = int(np.argmax(np.abs(v)))
    return v if v[k] >= 0 else -v


def fold_coefficient(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, free: int | None = None) -> dict:
    """Fold normal-form coefficient ``a = 1/2 <p, B(q,q)>`` (and ``b = <p, f_alpha>`` when ``free``
    is the index of the bifurcation parameter).  Returns ``{'a', 'b', 'q', 'p'}``."""
    A = problem.jac_x(x, p)
    U, sv, Vt = np.linalg.svd(A)
    q = _orient(Vt[-1].copy())
    w = U[:, -1].copy()
    wq = w @ q
    if abs(wq) < 1e-10:   # Bogdanov-Takens: <p, q> = 0, the fold normal form is degenerate
        return {"a": float("nan"), "b": float("nan"), "q": q, "p": w}
    w /= wq
    a = 0.5 * float(w @ problem.B(x, p, q, q))
    out = {"a": a, "q": q, "p": w}
    if free is not None:
        out["b"] = float(w @ problem.jac_p(x, p, [free])[:, 0])
    return out


def hopf_vectors(A: np.ndarray, omega: float | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """``(omega, q, p)`` with ``A q = i w q``, ``A^T p = -i w p``, ``<q,q> = 1``, ``<p,q> = 1``.

    ``omega`` defaults to the imaginary part of the eigenvalue (with Im > 0) closest to the imaginary axis.
    """
    n = A.shape[0]
    if omega is None:
        ev = np.linalg.eigvals(A)
        cand = ev[ev.imag > 0]
        if cand.size == 0:
            raise ValueError("no complex eigenvalue pair: not a Hopf point")
        omega = float(cand[np.argmin(np.abs(cand.real))].imag)
    I = np.eye(n)
    _, _, Vh = np.linalg.svd(A - 1j * omega * I)
    q = Vh[-1].conj()
    _, _, Vh = np.linalg.svd(A.T + 1j * omega * I)
    pv = Vh[-1].conj()
    q = q / np.linalg.norm(q)
    pv = pv / np.conj(np.vdot(pv, q))
    return float(omega), q, pv


def first_lyapunov(problem: ContinuationProblem, x: np.ndarray, p: np.ndarray, omega: float | None = None,
                   A: np.ndarray | None = None, accurate: bool = True) -> dict:
    """First Lyapunov coefficient at a Hopf point (formula and normalisation in the module docstring).

    ``accurate=False`` (analytic ``jac_x`` only): one central difference of the Jacobian along
    ``Re q`` and ``Im q`` with ``h ~ eps^(1/4)`` for both the first and second directional
    derivatives (4 Jacobian evaluations, relative error ~1e-8 instead of ~1e-11): the cheap test
    function of GH points along Hopf curves, whose zeros are then located with ``accurate=True``.

    Returns ``{'l1', 'l1_textbook', 'omega', 'q', 'p'}``: ``l1`` on MatCont's scale (``Re c1``),
    ``l1_textbook = l1 / omega`` (Kuznetsov's ``Re c1 / omega``).
    """
    if A is None:
        A = problem.jac_x(x, p)
    omega, q, pv = hopf_vectors(A, omega)
    n = A.shape[0]
    qb = q.conj()
    if problem._jac_x is not None:
        # analytic f_x: the multilinear forms from directional derivatives of the Jacobian, as
        # matrices (:func:`lyapunov_from_derivatives`): 9 Jacobian evaluations
        # (:meth:`~.problem.ContinuationProblem.dA_d2A`) instead of ~130 for the vector-by-vector B and C
        if accurate:
            Dr, Di, D2 = problem.dA_d2A(x, p, q.real, q.imag, A0=A)
        else:
            Dr, Di, D2 = problem.dA_fast(x, p, q.real, q.imag, A0=A)
        l1 = lyapunov_from_derivatives(A, omega, q, pv, Dr, Di, D2)
        return {"l1": l1, "l1_textbook": l1 / omega, "omega": omega, "q": q, "p": pv}
    Bqqb = problem.B(x, p, q, qb).real          # B(q, qbar) is real
    h11 = -la.solve(A, Bqqb)
    Bqq = problem.B(x, p, q, q)
    h20 = la.solve(2j * omega * np.eye(n) - A, Bqq)
    c = (np.vdot(pv, problem.C(x, p, q, q, qb)) + 2 * np.vdot(pv, problem.B(x, p, q, h11))
         + np.vdot(pv, problem.B(x, p, qb, h20)))
    l1 = float(c.real / 2)
    return {"l1": l1, "l1_textbook": l1 / omega, "omega": omega, "q": q, "p": pv}


def lyapunov_from_derivatives(A: np.ndarray, omega: float, q: np.ndarray, pv: np.ndarray, Dr: np.ndarray,
                              Di: np.ndarray, D2: np.ndarray) -> float:
    r"""``l1`` (module docstring formula) from the directional derivatives of the Jacobian along
    ``r = Re q`` and ``s = Im q``: ``Dr = D_r f_x``, ``Di = D_s f_x``, ``D2 = D_rr f_x + D_ss f_x``.

    With ``D_q = D_r + i D_s`` (linearity in the direction): ``B(q, u) = D_q u``,
    ``B(qbar, u) = D_qbar u``, and ``C(q, q, qbar) = (D_rr + D_ss) q`` (expanding
    ``C(r + is, r + is, r - is)`` the mixed terms ``D_rs`` cancel), so

    .. math::  h_{11} = -A^{-1} \mathrm{Re}(D_{\bar q} q), \quad h_{20} = (2i\omega I - A)^{-1} D_q q, \quad
               l_1 = \tfrac12\mathrm{Re}\big(\langle p, D_2 q\rangle + 2\langle p, D_q h_{11}\rangle
               + \langle p, D_{\bar q} h_{20}\rangle\big)

    (``B(q, qbar)`` is real; ``<q,q> = 1``, ``<p,q> = 1`` as in :func:`hopf_vectors`)."""
    U = np.empty((A.shape[0], 2))
    U[:, 0] = q.real
    U[:, 1] = q.imag
    Pm = np.empty((A.shape[0], 2))
    Pm[:, 0] = pv.real
    Pm[:, 1] = pv.imag
    return lyapunov_real(A, omega, U, Pm, Dr, Di, D2)


def lyapunov_real(A: np.ndarray, omega: float, U: np.ndarray, Pm: np.ndarray, Dr: np.ndarray, Di: np.ndarray,
                  D2: np.ndarray) -> float:
    r""":func:`lyapunov_from_derivatives` in real arithmetic: ``U = [r s]`` (``q = r + i s``),
    ``Pm = [p_r p_i]`` (``p = p_r + i p_i``); the formula in :func:`lyapunov_products`, from the
    products ``D_k U``, ``Pm^T D_k`` (``D_0 = Dr``, ``D_1 = Di``) and ``<Pm, D_2 U>``."""
    DU = np.empty((2, A.shape[0], 2))
    DU[0] = Dr.dot(U)
    DU[1] = Di.dot(U)
    PD = np.empty((2, 2, A.shape[0]))
    PD[0] = Pm.T.dot(Dr)
    PD[1] = Pm.T.dot(Di)
    return lyapunov_products(A, omega, DU, PD, float(np.vdot(Pm, D2.dot(U))))


_ICPLX: dict[int, np.ndarray] = {}


def lyapunov_products(A: np.ndarray, omega: float, DU: np.ndarray, PD: np.ndarray, s2: float) -> float:
    r"""``l1`` of :func:`lyapunov_real` from projections of the directional derivatives
    ``D_r = D_r f_x``, ``D_s = D_s f_x`` and ``D_2 = D_rr f_x + D_ss f_x`` (``q = r + i s``,
    ``p = p_r + i p_i``): ``DU[k] = D_k [r s]`` (``2 x n x 2``), ``PD[k] = [p_r p_i]^T D_k``
    (``2 x 2 x n``) and ``s2 = p_r . D_2 r + p_i . D_2 s``.  With ``D_q q = (D_r r - D_s s) + i (D_r s + D_s r)``,
    ``h_{11} = -A^{-1}(D_r r + D_s s)``, ``h_{20} = h_r + i h_i = (2 i\omega I - A)^{-1} D_q q`` and
    ``v = D_2 q + 2 D_q h_{11} + D_{\bar q} h_{20}``:

    .. math::  \mathrm{Re}\, v = D_2 r + 2 D_r h_{11} + D_r h_r + D_s h_i, \quad
               \mathrm{Im}\, v = D_2 s + 2 D_s h_{11} + D_r h_i - D_s h_r, \quad
               l_1 = \tfrac12 (p_r \cdot \mathrm{Re}\, v + p_i \cdot \mathrm{Im}\, v)

    (MatCont's scale, module docstring; ``omega`` enters only through ``h_{20}``),

    where ``p_r . (D_r h) = (D_r^T p_r) . h`` etc. come from the rows of ``PD``."""
    n = A.shape[0]
    Dr_r, Dr_s = DU[0, :, 0], DU[0, :, 1]
    Ds_r, Ds_s = DU[1, :, 0], DU[1, :, 1]
    h11 = la.solve(A, Dr_r + Ds_s)             # -h11
    Ic = _ICPLX.get(n)
    if Ic is None:
        Ic = _ICPLX[n] = np.eye(n, dtype=complex)
    S = Ic * (2j * omega)                      # 2 i omega I - A
    S -= A
    rhs = np.empty(n, dtype=complex)
    np.subtract(Dr_r, Ds_s, out=rhs.real)
    np.add(Dr_s, Ds_r, out=rhs.imag)
    h20 = la.solve(S, rhs)
    # PD rows: p_r^T D_r, p_i^T D_r / p_r^T D_s, p_i^T D_s
    (rr11, ir11), (rs11, is11) = PD.dot(h11).tolist()   # p_r.(D_r h11), p_i.(D_r h11), p_r.(D_s h11), ...
    (rr20, ir20), (rs20, is20) = PD.dot(h20).tolist()   # the same with h20 = h_r + i h_i (complex)
    num = s2 - 2.0 * (rr11 + is11) + (rr20.real - is20.real) + (rs20.imag + ir20.imag)
    return 0.5 * num
