r"""Hopf (H) curve in two parameters by the minimally augmented system (MatCont's ``hopf``).

Unknowns ``z = (x, a1, a2, kappa)`` with ``kappa = omega^2`` (``N = n + 3``):

.. math::  f(x, a) = 0, \quad g_{i_1 j_1} = g_{i_2 j_2} = 0, \qquad
           \begin{pmatrix} f_x^2 + \kappa I & B \\ C^T & 0 \end{pmatrix}
           \begin{pmatrix} V \\ G \end{pmatrix} = \begin{pmatrix} 0 \\ I_2 \end{pmatrix},

``f_x^2 + kappa I`` has rank ``n - 2`` iff ``f_x`` has eigenvalues ``+-i sqrt(kappa)`` (Hopf,
``kappa > 0``) or ``+-sqrt(-kappa)`` (neutral saddle, ``kappa < 0``), so the curve passes smoothly
through a BT point (``kappa = 0``) onto the neutral-saddle curve.  The borders ``B, C`` (``n x 2``)
span the left/right singular subspaces of the two smallest singular values (rotated continuously,
orthogonal Procrustes); the two entries of the 2x2 ``G`` giving the best-conditioned Jacobian are
re-chosen every 10 points (two entries of one column when their conditioning is within 2x of the best:
they cost half the directional derivatives).  Test functions:

* BT:  ``kappa``;
* ZH:  product of the eigenvalues other than the Hopf pair (a real eigenvalue crosses 0);
* HH:  ``prod_{i<j}(l_i + l_j)`` over the other eigenvalues (accepted only for a second pair ``+-i omega2``);
* GH:  ``l1`` (first Lyapunov coefficient, :func:`~.normal_forms.first_lyapunov`), for ``kappa > 0``.

Cost per point: central differences along ``Re q, Im q`` (4 Jacobians; ``q, p`` from the bordered
``V, W``) give all four rows of ``G`` (``V`` and ``A V`` lie in ``span(Re q, Im q)``) and the cheap
``l1`` (:mod:`.base`); located points use the accurate ``l1``.  Data of located points (with
``settings.compute_normal_forms``): BT the coefficients ``a, b`` (:mod:`~.normal_forms_codim2`);
ZH ``omega``; HH ``omega1, omega2``; GH ``omega, l1`` and ``l2`` (the second Lyapunov coefficient on
MatCont's ``nf_GH`` scale, :func:`~.normal_forms_gh.second_lyapunov`; NaN without ``compute_normal_forms``).
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Sequence

import numpy as np

from .. import linalg as la
from ..engine import Analysis
from ..errors import ProblemDefinitionError
from ..events import closest_pair, imaginary_pair, remove_nearest
from ..normal_forms import first_lyapunov, lyapunov_products, lyapunov_real
from ..problem import ContinuationProblem
from ..results import Branch
from ..settings import ContinuationSettings
from .base import BORDER_DRIFT, MinimallyAugmentedSystem, retangent
from .drivers import run_directions, start_of, system_factory
from .hopf_vectors import hopf_transforms, inv2, qr2
from .spectrum import pair_sum_array, spectrum_tests


class HopfCurveSystem(MinimallyAugmentedSystem):
    """Minimally augmented Hopf curve with ``kappa = omega^2`` (see module docstring)."""

    kind = "H"
    predictor_order = 5
    n_extra = 1
    test_kinds = ("BT", "ZH", "HH", "GH")

    def __init__(self, problem, idx, p, settings, x0, kappa0):
        super().__init__(problem, idx, p, settings)
        if self.n < 2:
            raise ProblemDefinitionError("a Hopf curve needs at least two state variables")
        z0 = np.concatenate([x0, p[self.idx], [kappa0]])
        A = problem.jac_x(*self.split(z0))
        self._tpl = None                      # bordered-matrix template (borders filled in)
        self._gsol = None                     # (z bytes, B, solution, matrix) of the last g() solve
        self.Bb, self.Cb = self._borders(A, kappa0)
        self._E = np.zeros((self.n + 2, 2))
        self._E[self.n, 0] = self._E[self.n + 1, 1] = 1.0
        self.pair = (0, 3)
        self._detect_gh = settings.detects("GH")
        self._since_choice = 0
        self.choose_pair(z0)

    def _borders(self, A, kappa):
        M = A @ A + kappa * np.eye(self.n)
        U, _, Vt = np.linalg.svd(M)
        return U[:, -2:].copy(), Vt[-2:].T.copy()

    def _bordered(self, A, kappa):
        n = self.n
        tpl = self._tpl
        if tpl is None or tpl[0] is not self.Bb or tpl[1] is not self.Cb:
            M = np.zeros((n + 2, n + 2))
            M[:n, n:] = self.Bb
            M[n:, :n] = self.Cb.T
            tpl = self._tpl = (self.Bb, self.Cb, M)
        M = tpl[2].copy()
        M[:n, :n] = A.dot(A)
        M.reshape(-1)[: n * (n + 3): n + 3] += kappa      # the diagonal of the A^2 block (a view)
        return M

    def g(self, z, A=None):
        if A is None:
            A = self.problem.jac_x(*self.split(z))
        M = self._bordered(A, z[-1])
        G = la.solve(M, self._E)
        # the analysis of this point (if it becomes one) reuses the matrix and the solution
        self._gsol = (z.tobytes(), self.Bb, G, M)
        return G.take(self._g_flat)

    @property
    def pair(self) -> tuple[int, int]:
        """The two entries (raveled 2x2 index ``2 r + c``) of ``G`` used as the equations."""
        return self._pair

    @pair.setter
    def pair(self, pr) -> None:
        self._pair = tuple(int(k) for k in pr)
        self._pair_idx = np.array(self._pair, dtype=np.intp)
        self._g_flat = self._pair_idx + 2 * self.n      # the entries in the raveled (n + 2) x 2 solution

    def _G_grads(self, x, p, A, P, kappa, entries):
        """Entries ``k`` of ``G`` (raveled 2x2) and their gradients in ``z = (x, a1, a2, kappa)``.

        With ``M [V; G] = [0; I]`` and ``M^T [W; .] = [0; I]``:
        ``dG_rc = -W_r^T d(A^2 + kappa I) V_c = -(W_r^T dA (A V_c) + (A^T W_r)^T dA V_c) - W_r^T V_c dkappa``;
        ``a^T (dA/dz) b`` for all z at once is ``a^T D_b [f_x f_a]`` (directional derivative along b),
        so each column c used costs two directional derivatives (4 Jacobian calls)."""
        n = self.n
        M = self._bordered(A, kappa)
        E = self._E
        X = la.solve(M, E)
        Y = la.solve(M.T, E)
        V, W = X[:n], Y[:n]
        AtW = A.T @ W
        dirs = {}
        base = (A, P) if self._one_sided else None
        pj = self.problem.jac_dir
        rows = np.empty((len(entries), self.N))
        Gv = X[n:, :].ravel()
        for i, k in enumerate(entries):
            r, c = divmod(k, 2)
            if c not in dirs:
                dirs[c] = (pj(x, p, A @ V[:, c], self.idx, base=base), pj(x, p, V[:, c], self.idx, base=base))
            (DA1, DP1), (DA2, DP2) = dirs[c]
            rows[i, :n] = W[:, r] @ DA1 + AtW[:, r] @ DA2
            rows[i, n: n + 2] = W[:, r] @ DP1 + AtW[:, r] @ DP2
            rows[i, n + 2] = W[:, r] @ V[:, c]
        rows *= -1.0
        return Gv[list(entries)], rows

    def _g_and_grad(self, x, p, A, P):
        return self._G_grads(x, p, A, P, self._kappa, self.pair)

    def residual_jacobian(self, z):
        self._kappa = float(z[-1])
        return super().residual_jacobian(z)

    def choose_pair(self, z):
        """Pick the two entries of G whose gradients give the best-conditioned Jacobian."""
        x, p = self.split(z)
        _, A, P = self.problem.f_and_jacobians(x, p, self.idx)
        grads = self._G_grads(x, p, A, P, float(z[-1]), (0, 1, 2, 3))[1]   # 4 x N
        self._choose_from(A, P, grads)

    def _choose_from(self, A, P, grads):
        """:meth:`choose_pair` with the ``f`` rows ``[A P 0]`` and the four gradients ``grads`` known."""
        n = self.n
        M = np.zeros((n + 2, self.N))
        M[:n, :n] = A
        M[:n, n: n + 2] = P
        svs = {}
        for pr in combinations(range(4), 2):
            M[n] = grads[pr[0]]
            M[n + 1] = grads[pr[1]]
            svs[pr] = float(la.svdvals(M)[-1])
        best = max(svs, key=svs.get)
        # a pair from one column of G needs half the directional derivatives: take the better of
        # (G00, G10) and (G01, G11) unless it is much worse conditioned than the best pair
        one_col = max(((0, 2), (1, 3)), key=svs.get)
        self.pair = one_col if svs[one_col] >= 0.5 * svs[best] else best

    def _hopf_pair(self, kappa):
        r = np.sqrt(abs(kappa))
        return [1j * r, -1j * r] if kappa >= 0 else [r, -r]

    def _l1(self, z, A, accurate):
        """``l1`` at the curve point ``z`` (``A = f_x`` there): :func:`~.normal_forms.first_lyapunov`'s
        formula with ``q, p`` from the bordered solutions (:meth:`_hopf_bases`; on the curve they are
        the eigenvectors to rounding, and cheaper than its two complex SVDs) and, with ``accurate``
        and an analytic ``f_x``, the Richardson-extrapolated derivatives
        (:meth:`~.problem.ContinuationProblem.dA_d2A`); otherwise ``first_lyapunov`` itself."""
        kappa = float(z[-1])
        if not (kappa > 0 and self.settings.detects("GH")):
            return float("nan")
        x, p = self.split(z)
        omega = math.sqrt(kappa)
        try:
            if accurate and self.problem._jac_x is not None:
                M = self._bordered(A, kappa)
                n = self.n
                V, W = la.solve(M, self._E)[:n], la.solve(M.T, self._E)[:n]
                b = self._hopf_bases(V, W, A @ V, W.T @ A, W.T @ V)
                if b is not None:
                    U, Pm = b
                    Dr, Di, D2 = self.problem.dA_d2A(x, p, U[:, 0], U[:, 1], A0=A)
                    return lyapunov_real(A, omega, U, Pm, Dr, Di, D2)
            return first_lyapunov(self.problem, x, p, omega, A=A, accurate=accurate)["l1"]
        except (np.linalg.LinAlgError, ValueError):
            return float("nan")

    def _hopf_vectors(self, V, W, AV, WA):
        """``(q, p)`` of :func:`~.normal_forms.hopf_vectors` from the bordered solutions: ``V`` and ``W``
        span the real right / left invariant subspaces of ``+-i omega`` on the curve
        (``(A^2 + kappa I) V = 0``), so ``A V = V K``, ``A^T W = W L`` with 2x2 ``K = C^T A V``,
        ``L = B^T A^T W`` (``C^T V = B^T W = I`` by construction); ``q = V xi`` (``K xi = lambda xi``,
        ``Im lambda > 0``), ``p = W eta`` (``L eta = conj(lambda) eta``), ``<q, q> = 1``, ``<p, q> = 1``,
        the phase of ``q`` such that ``Re q  _|_  Im q``.  ``None`` if ``K`` or ``L`` has real
        eigenvalues (not a Hopf point).  (:meth:`_hopf_bases` as complex vectors.)"""
        b = self._hopf_bases(V, W, AV, WA, W.T @ V)
        if b is None:
            return None
        U, Pm = b
        return U[:, 0] + 1j * U[:, 1], Pm[:, 0] + 1j * Pm[:, 1]

    def _hopf_bases(self, V, W, AV, WA, WtV):
        """``(U, Pm)`` with ``q = U[:, 0] + i U[:, 1]``, ``p = Pm[:, 0] + i Pm[:, 1]`` of
        :meth:`_hopf_vectors` (or ``None``), as ``U = V T_q``, ``Pm = W T_p`` (:func:`hopf_transforms`)."""
        T = hopf_transforms((self.Cb.T.dot(AV)).tolist(), WA.dot(self.Bb).tolist(), V.T.dot(V).tolist(),
                             WtV.tolist())
        if T is None:
            return None
        return V.dot(np.array(T[0])), W.dot(np.array(T[1]))

    def _analysis(self, z, J, t, accurate):
        r"""Eigenvalues, test functions and the exact rows of ``G`` (all four entries), written into ``J``.

        ``V, W`` from the bordered system and its transpose; the rows need ``D_u [f_x f_a]`` along
        ``u = V_c`` and ``A V_c``, all in the 2-D invariant subspace ``span(V)``, so two directional
        derivatives along a basis ``U = V T`` of it give every row by linearity
        (``V = U C_V``, ``A V = U C_{AV}`` by least squares, ``C = diag(U^T U)^{-1} T^T V^T [A V | V]``:
        ``U^T U`` is diagonal).  For ``kappa > 0`` the basis is ``(Re q, Im q)`` and the central
        differences also give ``D_rr + D_ss`` (4 Jacobians): the rows and the GH test ``l1``
        (:func:`~.normal_forms.lyapunov_products`, relative error ~1e-8) come from the same
        evaluations.  ``accurate``: ``l1`` from :func:`~.normal_forms.first_lyapunov` (Richardson, ~1e-11).

        Rows: ``dG_rc = -sum_k (CAV[k, c] W_r^T D_k + CV[k, c] (A^T W_r)^T D_k) - W_r^T V_c dkappa``;
        the projections ``[W^T; W^T A; Pm^T] D_k`` are one batched product, the 2x2 algebra
        (Gram matrices, ``T``, ``C``) is done on Python floats."""
        n = self.n
        x, p = self.split(z)
        A = J[:n, :n].copy()     # contiguous: eigvals, the solves and the products are ~1 us cheaper in all
        kappa = float(z[-1])
        gs = self._gsol
        if gs is not None and gs[1] is self.Bb and gs[0] == z.tobytes():
            # the residual at this point solved the same bordered system (same A, kappa, borders)
            X, M = gs[2], gs[3]
        else:
            M = self._bordered(A, kappa)
            X = la.solve(M, self._E)
        V = X[:n]
        # (not ?getrs on the LU of M: OpenBLAS runs it multi-threaded at any size, ~10x slower here)
        W = la.solve(M.T, self._E)[:n]
        AV = A.dot(V)
        WA = W.T.dot(A)
        eig = la.eigvals(A)
        # every 2x2 product needed, from one: [C  A^T W  V  W]^T [V  W  A V  B] (Python floats);
        # row blocks C, A^T W, V, W; column blocks V, W, A V, B
        big = np.concatenate((self.Cb, WA.T, V, W, AV, self.Bb), axis=1)
        G8 = big[:, :8].T.dot(big[:, 4:]).tolist()
        K = [G8[0][4:6], G8[1][4:6]]                  # C^T A V
        Lt = [G8[2][6:8], G8[3][6:8]]                 # W^T A B
        (g00, g01, _, _, va00, va01), (_, g11, _, _, va10, va11) = G8[4][:6], G8[5][:6]     # V^T [V W AV]
        (m00, m01, w00, w01, wa00, wa01), (m10, m11, _, w11, wa10, wa11) = G8[6][:6], G8[7][:6]
        gh = kappa > 0 and self._detect_gh
        T = hopf_transforms(K, Lt, [[g00, g01], [g01, g11]], [[m00, m01], [m10, m11]]) if kappa > 0 else None
        if T is not None:
            (t00, t01), (t10, t11) = Tq = T[0]
            (p00, p01), (p10, p11) = T[1]
            UP = big[:, 4:8].dot(np.array([[t00, t01, 0.0, 0.0], [t10, t11, 0.0, 0.0],
                                           [0.0, 0.0, p00, p01], [0.0, 0.0, p10, p11]]))    # [U | Pm] = [V W] T
            U, Pm = UP[:, :2], UP[:, 2:]
        else:
            U, R = qr2(V)                            # U = V R^{-1}
            (r00, r01), (_, r11) = R.tolist()
            t00, t01, t10, t11 = 1.0 / r00, -r01 / (r00 * r11), 0.0, 1.0 / r11
            Pm = None
        second = gh and T is not None and self._exact
        D, sums = self._jac_dirs(x, p, U, A, J[:n, n: n + 2], second)
        # C[k] = (U^T [A V | V])[k] / |u_k|^2 with U^T Y = T^T (V^T Y)
        uu0 = t00 * t00 * g00 + 2.0 * t00 * t10 * g01 + t10 * t10 * g11
        uu1 = t01 * t01 * g00 + 2.0 * t01 * t11 * g01 + t11 * t11 * g11
        C0 = [(t00 * a + t10 * b) / uu0 for a, b in ((va00, va10), (va01, va11), (g00, g01), (g01, g11))]
        C1 = [(t01 * a + t11 * b) / uu1 for a, b in ((va00, va10), (va01, va11), (g00, g01), (g01, g11))]
        # Y[k] = [W^T; W^T A; Pm^T] D_k; rows4[(r, c)] = -sum_k (C[k][c] Y[k, r] + C[k][2 + c] Y[k, 2 + r])
        LL = np.concatenate((W.T, WA) if Pm is None else (W.T, WA, Pm.T))
        m = LL.shape[0]
        Y = np.matmul(LL, D)
        Cf = []
        for r in range(2):
            for c in range(2):
                row = [0.0] * (2 * m)
                row[r], row[2 + r] = -C0[c], -C0[2 + c]
                row[m + r], row[m + 2 + r] = -C1[c], -C1[2 + c]
                Cf.append(row)
        rows4 = np.empty((4, self.N))
        rows4[:, : n + 2] = np.array(Cf).dot(Y.reshape(2 * m, n + 2))
        rows4[:, n + 2] = (-m00, -m01, -m10, -m11)
        rows4.take(self._pair_idx, axis=0, out=J[n:])     # (:meth:`_set_rows`, without the det)
        retangent(J, t, False)
        # ZH and HH over the spectrum without the Hopf (or neutral-saddle) pair
        n_un, zh, hh = spectrum_tests(eig, self._hopf_pair(kappa))
        omega = math.sqrt(kappa) if kappa > 0 else float("nan")
        if accurate or not second:
            l1 = self._l1(z, A, accurate)
        else:
            # s2 = <Pm, D2 U> with D2 = sum_u c_u S_u - 2 (sum_u c_u) A and
            # <Pm, A U> = tr(T_p^T (W^T A V) T_q)
            r00, r01 = wa00 * t00 + wa01 * t10, wa00 * t01 + wa01 * t11
            r10, r11 = wa10 * t00 + wa11 * t10, wa10 * t01 + wa11 * t11
            pau = p00 * r00 + p10 * r10 + p01 * r01 + p11 * r11
            s2 = 0.0
            for c_u, S_u in sums:
                s2 += c_u * (float(np.vdot(Pm, S_u.dot(U))) - 2.0 * pau)
            try:
                l1 = lyapunov_products(A, omega, np.matmul(D[:, :, :n], U), Y[:, 4:, :n], s2)
            except np.linalg.LinAlgError:
                l1 = float("nan")
        data = {"kappa": kappa, "omega": omega, "l1": l1}
        tests = {"BT": kappa, "ZH": zh, "HH": hh, "GH": l1}
        tol = BORDER_DRIFT - 1.0     # (accept: the borders stay while V^T V and W^T W are within tol of I)
        ortho = (abs(g00 - 1.0) < tol and abs(g11 - 1.0) < tol and abs(g01) < tol
                 and abs(w00 - 1.0) < tol and abs(w11 - 1.0) < tol and abs(w01) < tol)
        return Analysis(eig, n_un, tests, data), (V, W, rows4, ortho)

    def test_value(self, kind, z, J, t):
        if kind == "GH":
            return self._l1(z, J[: self.n, : self.n], True)
        if kind == "BT":
            return float(z[-1])
        eig = la.eigvals(J[: self.n, : self.n].copy())
        rest = remove_nearest(eig, self._hopf_pair(float(z[-1])))
        if kind == "ZH":
            return float(np.prod(rest / (1.0 + np.abs(rest))).real) if rest.size else 1.0
        return pair_sum_array(rest)

    def accept(self, z, J, t, an):
        """When ``V^T V`` or ``W^T W`` is off ``I`` by more than 0.02 (entrywise), new borders:
        orthonormal bases of the bordered solutions, ``C = Q_V``, ``B = Q_W`` (``V = Q_V R_V``,
        ``W = Q_W R_W``; continuous, since ``C_old^T V = I``).  The analysed rows follow the change
        of normalisation: ``V' = V R_V^{-1}``, ``W' = W R_W^{-1}``, so ``dG' = R_W^{-T} dG R_V^{-1}``
        at the curve point; the chord rows of the next steps are the entries ``pair`` of it."""
        data = self._take_pending(z)
        rows4 = None
        if data is not None:
            V, W, rows4, ortho = data
        else:
            n = self.n
            M = self._bordered(J[:n, :n], float(z[-1]))
            V, W = la.solve(M, self._E)[:n], la.solve(M.T, self._E)[:n]
        same = rows4 is not None and ortho
        if not same:
            (self.Cb, RV), (self.Bb, RW) = qr2(V), qr2(W)
        # the Hopf test functions do not depend on which G entries are used, so the pair can be
        # re-chosen now and then to keep the Jacobian well conditioned along long (closed) curves
        self._since_choice += 1
        if rows4 is None:
            self._next_step(z, None, False)
            if self._since_choice >= 10:
                self._since_choice = 0
                self.choose_pair(z)
            return
        if not same:
            rows4 = np.einsum("kr,klj,lc->rcj", inv2(RW), rows4.reshape(2, 2, self.N), inv2(RV)).reshape(4, self.N)
        pair = self.pair
        if self._since_choice >= 10:
            self._since_choice = 0
            self._choose_from(J[: self.n, : self.n], J[: self.n, self.n: self.n + 2], rows4)
        if not same or pair != self.pair:
            J[self.n:] = rows4[self._pair_idx]    # G = 0 along the curve: every entry's row annihilates t
        self._next_step(z, rows4, same)

    def _pick(self, rows_all):
        return rows_all.take(self._pair_idx, axis=0)

    def confirm(self, kind, z, J, t, an):
        kappa = float(z[-1])
        rest = remove_nearest(an.eigenvalues, self._hopf_pair(kappa))
        if kind == "BT":
            return True, self._bt_data(z), None
        if kappa <= 0:
            return False, {}, None          # on the neutral-saddle part of the curve
        omega = float(np.sqrt(kappa))
        if kind == "ZH":
            ok = rest.size > 0 and float(np.min(np.abs(rest))) < 1e-4 * (1 + float(np.max(np.abs(an.eigenvalues))))
            return ok, {"omega": omega}, None
        if kind == "HH":
            w2 = imaginary_pair(rest, self.settings.test_tol)
            return (w2 is not None), {"omega1": omega, "omega2": w2}, None
        if kind == "GH":
            from ..normal_forms_gh import second_lyapunov   # MatCont's nf_GH: l2 at every GH point
            x, p = self.split(z)
            l2 = float("nan")
            if self.settings.compute_normal_forms:   # ~90 evaluations of f per GH point: asked for, as BT's a, b
                try:
                    l2 = second_lyapunov(self.problem, x, p, omega)["l2"]
                except (np.linalg.LinAlgError, ValueError):
                    pass
            return True, {"omega": omega, "l1": an.data.get("l1"), "l2": l2}, None
        return True, {}, None


def continue_hopf_curve(problem: ContinuationProblem, point, free: Sequence[str],
                        settings: ContinuationSettings | None = None, both_directions: bool = False,
                        omega: float | None = None) -> Branch:
    """Hopf curve in the two parameters ``free`` from ``point`` (an H ``SpecialPoint``, a
    ``BranchPoint`` or an ``(x, p)`` pair near a Hopf point; ``omega`` defaults to the point's
    ``data['omega']`` or the eigenvalue pair nearest the imaginary axis).  Detects BT, ZH, HH, GH.
    Points carry ``data['omega']`` (NaN on the neutral-saddle part), ``data['kappa'] = omega^2`` and
    ``data['l1']``.

    Branch switching at a Bogdanov-Takens point (MatCont's BT -> Hopf): ``point`` may be a BT point
    (e.g. located on a fold curve) or a neutral saddle; ``kappa`` then starts from the eigenvalue
    pair with the smallest sum, ``kappa_0 = Re(l_i l_j)`` (``omega^2`` for ``+-i omega``, ``-l^2``
    for ``+-l``, 0 at BT); with ``both_directions=True`` the curve is continued through it both ways
    (Hopf part ``kappa > 0``, neutral-saddle part ``kappa < 0``).

    Directions as :func:`~.fold.continue_fold_curve`: one by default, both with
    ``both_directions=True`` (:func:`~.drivers.run_directions`)."""
    settings = settings or ContinuationSettings()
    idx = problem.free_indices(free, 2)
    x0, p0, sp = start_of(problem, point, free)
    if omega is None and sp is not None and "omega" in sp.data and np.isfinite(sp.data["omega"]):
        omega = float(sp.data["omega"])
    if omega is not None:
        kappa0 = float(omega) ** 2
    else:
        ev = np.linalg.eigvals(problem.jac_x(x0, p0))
        if ev.size < 2:
            raise ProblemDefinitionError("a Hopf curve needs at least two state variables")
        i, j = closest_pair(ev)
        kappa0 = float((ev[i] * ev[j]).real)
    z0 = np.concatenate([x0, p0[idx], [kappa0]])
    make = system_factory(problem, idx, p0, z0,
                          lambda p, z: HopfCurveSystem(problem, idx, p, settings, z[: problem.n], float(z[-1])))
    return run_directions(make, z0, settings, "H", both_directions, problem.n)
