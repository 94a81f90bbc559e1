r"""Limit cycles ``u' = f(u, alpha)`` in one free parameter, by orthogonal collocation (MatCont's LC).

The cycle is rescaled to unit period, ``u(tau) = x(T tau)``, ``tau in [0, 1]``; unknowns
``z = (U, T, alpha)``, ``U`` the values of ``u`` at the ``M = ntst ncol + 1`` mesh nodes (``ntst``
intervals, ``ncol + 1`` equidistant nodes each, the ends shared; ``N = n M + 2``). Equations
(``N - 1``):

* collocation at the ``ncol`` Gauss-Legendre points ``c_i`` of every interval ``j`` (width ``h_j``):
  ``(1/h_j) sum_k L'_k(c_i) U_{j,k} - T f(sum_k L_k(c_i) U_{j,k}, alpha) = 0`` (``L_k`` the Lagrange
  polynomials of the interval's nodes);
* periodicity ``U_0 - U_{M-1} = 0``;
* integral phase condition ``int_0^1 <u(tau), u_old'(tau)> dtau = 0`` (Gauss quadrature), ``u_old``
  the last accepted cycle (MatCont's choice: the new cycle is the phase shift nearest to it).

**Mesh adaptation** (MatCont's Adapt, AUTO's IAD): every ``adapt`` points the interval boundaries are
moved to equidistribute ``|u^(ncol)|^(1/ncol)`` and the cycle is interpolated onto them; the driver
carries its state over (:meth:`~.engine.CurveSystem.remap`). Each point's data hold its ``mesh`` (the
node times) with its ``profile``.

**Linear algebra**: the Jacobian is kept in block form (:class:`~.collocation.CollocationJacobian`, one
``ncol n x (ncol + 1) n`` block per interval plus the ``T``, ``alpha`` columns and the phase row); the
correctors' bordered systems are solved by condensing each interval's interior unknowns (AUTO's and
MatCont's elimination, all intervals in one batched product), leaving a ``(ntst + 1) n + 2`` system on
the mesh points, ``T`` and ``alpha`` (:mod:`.collocation`); the Moore-Penrose corrector reuses a
Jacobian for chord iterations while they contract (:mod:`.corrector`).

Per point: the **Floquet multipliers**, eigenvalues of the monodromy matrix ``Y(1)``, ``Y' = T f_x(u) Y``,
``Y(0) = I``, solved by the same collocation interval by interval (``Y_{j+1} = G_j Y_j``, ``G_j`` the
interval's transfer matrix from the condensation); the trivial multiplier (closest to 1) is left out of the stability count
(``n_unstable`` = multipliers with ``|mu| > 1``). Data: ``period`` T, ``amplitude``
``max_tau |u(tau) - mean(u)|``, and the cycle itself (``profile``, the ``M x n`` node values; ``BranchPoint.x``
is ``u(0)``). Detected and located (MatCont's test functions): **LPC**, the fold of cycles (the alpha-component
of the unit tangent), **PD**, period doubling (a multiplier -1: ``prod (1 + mu_i)``), **NS**,
Neimark-Sacker (a complex pair on the unit circle: ``prod_{i<j} (mu_i mu_j - 1)``, a real pair
``mu, 1/mu`` rejected), over the nontrivial multipliers.

Starts: from a known periodic orbit (:func:`continue_limit_cycles_from_orbit`, MatCont's init_LC_LC),
or (MatCont's init_H_LC) at a Hopf point ``(x0, alpha0)`` with ``f_x q = i omega q``, the guess
``u(tau) = x0 + eps Re(q e^{2 pi i tau})``, ``T = 2 pi / omega``, corrected onto the cycle branch by
Newton on the hyperplane through the guess normal to ``(Re(q e^{2 pi i tau}), 0, 0)`` (AUTO's start:
the amplitude stays ~``eps``), which is then followed away from the equilibrium; a given orbit is
corrected by minimum-norm Newton (the nearest branch point).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .collocation import CollocationJacobian
from .corrector import gauss_newton, hyperplane_newton, tangent
from .engine import Analysis, CurveSystem, CurveTracer
from .errors import NoConvergenceError, ProblemDefinitionError
from .linalg import eigvals
from .problem import ContinuationProblem
from .results import Branch
from .settings import ContinuationSettings


def collocation_matrices(ncol: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(L, D, w)`` on the reference interval [0, 1] with nodes ``s_k = k/ncol``: ``L[i, k] = L_k(c_i)``,
    ``D[i, k] = L'_k(c_i)`` at the Gauss-Legendre points ``c_i`` with weights ``w_i`` (sum 1)."""
    g, w = np.polynomial.legendre.leggauss(ncol)
    c, w = 0.5 * (g + 1.0), 0.5 * w
    s = np.linspace(0.0, 1.0, ncol + 1)
    L = np.empty((ncol, ncol + 1))
    D = np.empty((ncol, ncol + 1))
    for k in range(ncol + 1):
        others = np.delete(s, k)
        poly = np.poly1d(others, r=True) / np.prod(s[k] - others)
        L[:, k] = poly(c)
        D[:, k] = poly.deriv()(c)
    return L, D, w


class LimitCycleSystem(CurveSystem):
    """The collocation system of the module docstring for ``problem`` with parameter ``free_index`` free."""

    kind = "LC"
    test_kinds = ("LPC", "PD", "NS")
    predictor_order = 4             # extrapolation predictor and posterior convergence (engine): about
    posterior_convergence = True    # half the corrector iterations of the tangent predictor here
    remaps = True                   # the mesh is adapted every `adapt` points (remap)

    def __init__(self, problem: ContinuationProblem, free_index: int, p: np.ndarray, ntst: int, ncol: int,
                 u_old: np.ndarray, adapt: int = 3) -> None:
        if ntst < 2 or ncol < 1:
            raise ProblemDefinitionError(f"ntst >= 2 and ncol >= 1 needed, got ntst={ntst}, ncol={ncol}")
        self.problem = problem
        self.i = int(free_index)
        self.p = np.asarray(p, dtype=float).copy()
        self.n = n = problem.n
        self.ntst, self.ncol = ntst, ncol
        self.M = ntst * ncol + 1
        self.N = n * self.M + 2
        self.free = (problem.param_names[self.i],)
        self.param_names = problem.param_names
        self.L, self.D, self.w = collocation_matrices(ncol)
        self._LD = np.vstack([self.L, self.D])         # values and derivatives at c_i in one product
        # 8 samples per interval at the fractions k/8 (the nodes among them), the same local basis on
        # every interval: the amplitude is a maximum over the polynomial
        self._samples = piecewise_interpolation(np.array([0.0, 1.0]), ncol, np.arange(8) / 8.0)
        # L[i, k] delta_ab laid out as the blocks' (i, a, k, b) axes, for interval_blocks
        self._L_ak = self.L[None, :, None, :, None]
        self.set_mesh(np.linspace(0.0, 1.0, ntst + 1))
        self.adapt = int(adapt)
        self._since_adapt = 0
        # node indices of each interval, (ntst, ncol + 1)
        self.nodes = np.arange(ntst)[:, None] * ncol + np.arange(ncol + 1)[None, :]
        self.set_reference(u_old)

    # ------------------------------------------------------------ layout
    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(U (M, n), T, alpha)``."""
        return z[: -2].reshape(self.M, self.n), float(z[-2]), float(z[-1])

    def split(self, z):
        U, _, alpha = self.unpack(z)
        p = self.p.copy()
        p[self.i] = alpha
        return U[0], p

    def free_values(self, z):
        return z[-1:]

    def _at_collocation(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``u(c_ji)`` and ``u'(c_ji)`` (per unit tau), shape (ntst, ncol, n)."""
        both = np.matmul(self._LD, U[self.nodes])               # (ntst, 2 ncol, n)
        return both[:, : self.ncol], both[:, self.ncol:] / self.h[:, None, None]

    def set_reference(self, U_old: np.ndarray) -> None:
        """The phase condition's reference cycle (its derivative at the collocation points, weighted)."""
        _, dU = self._at_collocation(np.asarray(U_old, dtype=float).reshape(self.M, self.n))
        self._phase = (self.w[None, :, None] * self.h[:, None, None]) * dU     # (ntst, ncol, n)
        # the phase row of the Jacobian: d/dU_{j,k} sum_i w_i h <L_k(c_i) U_{j,k}, u_old'(c_ji)>
        per_node = np.einsum("ik,jin->jkn", self.L, self._phase)          # (ntst, ncol + 1, n)
        row = np.zeros((self.M, self.n))
        ncol = self.ncol
        # node j ncol + k of interval j (k < ncol) is row (j, k) of the first M - 1 nodes; its last
        # node is the next interval's first: the shared nodes get both intervals' parts
        row[:-1].reshape(self.ntst, ncol, self.n)[:] = per_node[:, :ncol]
        row[ncol::ncol] += per_node[:, ncol]
        self._phase_row = row

    def set_mesh(self, boundaries: np.ndarray) -> None:
        """Interval boundaries ``0 = tau_0 < ... < tau_ntst = 1``; ``h_j`` their widths, ``node_times``
        the ``M`` node positions (``ncol + 1`` equidistant per interval, ends shared)."""
        b = np.asarray(boundaries, dtype=float)
        self.boundaries = b
        self.h = np.diff(b)
        self.node_times = np.append(interval_points(b, self.ncol), 1.0)
        self._quad = (self.h[:, None] * self.w[None, :]).reshape(-1)    # Gauss weights per collocation point
        n, ncol = self.n, self.ncol
        # the constant part of interval_blocks: D[i, k]/h_j delta_ab on the (i, a, k, b) axes
        self._D_over_h = ((self.D[None, :, :] / self.h[:, None, None])[:, :, None, :, None]
                          * np.eye(n)[None, None, :, None, :])

    def adapted_mesh(self, U: np.ndarray) -> np.ndarray:
        """Boundaries that equidistribute ``|u^(ncol)|^(1/ncol)`` (MatCont's newmeshcycle): on interval
        ``j`` the ``ncol``-th derivative of the local polynomial is the constant ``ncol! Delta^ncol U_j / h_j^ncol``
        (``Delta`` the forward difference over the interval's nodes); a floor of 1e-3 of its mean keeps
        flat stretches from emptying."""
        n, ncol = self.n, self.ncol
        blocks = U[self.nodes]                                   # (ntst, ncol + 1, n)
        diff = np.diff(blocks, n=ncol, axis=1)[:, 0, :]          # Delta^ncol, (ntst, n)
        d = np.linalg.norm(diff, axis=1) * math.factorial(ncol) / (self.h / ncol) ** ncol
        rho = d ** (1.0 / ncol)
        rho = np.maximum(rho, 1e-3 * max(float(np.mean(rho)), 1e-300))
        # the density is piecewise constant: its integral is piecewise linear, inverted exactly
        cum = np.concatenate([[0.0], np.cumsum(rho * self.h)])
        targets = np.linspace(0.0, cum[-1], self.ntst + 1)
        new = np.interp(targets, cum, self.boundaries)
        new[0], new[-1] = 0.0, 1.0
        return new

    def interpolation(self, times: np.ndarray) -> np.ndarray:
        """Matrix ``P`` with ``u(times) = P U`` on the current mesh (:func:`piecewise_interpolation`)."""
        return piecewise_interpolation(self.boundaries, self.ncol, times)

    def remesh(self, z: np.ndarray):
        """Adapt the mesh to the cycle of ``z`` (:meth:`adapted_mesh`) and return the linear map of curve
        points / tangents onto the new mesh (``U -> P U``, period and parameter unchanged)."""
        U = self.unpack(z)[0]
        new = self.adapted_mesh(U)
        P = self.interpolation(np.append(interval_points(new, self.ncol), 1.0))
        n = self.n

        def mapping(v: np.ndarray) -> np.ndarray:
            out = np.empty_like(v)
            out[:-2] = (P @ v[:-2].reshape(self.M, n)).reshape(-1)
            out[-2:] = v[-2:]
            return out

        self.set_mesh(new)
        self.set_reference((P @ U))
        return mapping

    # ---------------------------------------------------------- residual
    def _evaluate(self, z: np.ndarray, jac: bool):
        U, T, alpha = self.unpack(z)
        p = self.p.copy()
        p[self.i] = alpha
        Uc, dUc = self._at_collocation(U)
        n, shape = self.n, Uc.shape[:2]
        A = P = None
        if jac:
            Fc, A, P = self.problem.f_and_jacobians_many(Uc.reshape(-1, n), p, (self.i,))
            Fc = Fc.reshape(Uc.shape)
            A = A.reshape(shape + (n, n))
            P = P.reshape(shape + (n,))
        else:
            Fc = self.problem.f_many(Uc.reshape(-1, n), p).reshape(Uc.shape)
        F = np.empty(self.N - 1)
        m = shape[0] * shape[1] * n
        F[:m] = (dUc - T * Fc).reshape(-1)
        F[m: m + n] = U[0] - U[-1]
        F[-1] = float(np.sum(self._phase * Uc))
        return F, U, T, Fc, A, P

    def residual(self, z):
        return self._evaluate(z, False)[0]

    def partial_jacobian(self, z, J):
        """``(F(z), J)``: the locator's Newton-chord steps keep a nearby point's Jacobian whole -- its
        periodicity and phase rows do not depend on ``z`` (exact), the collocation blocks are the
        expensive part (the model's Jacobian at every collocation point)."""
        return self.residual(z), J

    def residual_jacobian(self, z):
        """``(F, F_z)``, ``F_z`` in block form (:class:`~.collocation.CollocationJacobian`: the corrector's
        bordered solves condense it interval by interval)."""
        F, U, T, Fc, A, P = self._evaluate(z, True)
        ntst = self.ntst
        J = CollocationJacobian(self.interval_blocks(A, T), -Fc.reshape(ntst, -1), -T * P.reshape(ntst, -1),
                                self._phase_row, self.n, ntst, self.ncol)
        return F, J

    def _block(self, j: int) -> tuple[slice, slice]:
        """Where interval ``j``'s collocation block sits in the Jacobian: its ``ncol n`` equations and
        the ``(ncol + 1) n`` values of its nodes."""
        w = self.ncol * self.n
        return slice(j * w, (j + 1) * w), slice(j * w, (j + 1) * w + self.n)

    def interval_blocks(self, A: np.ndarray, T: float) -> np.ndarray:
        """Jacobian of the collocation equations of each interval with respect to its node values:
        ``B_j[(i, a), (k, b)] = D[i, k]/h delta_ab - T L[i, k] f_x(u(c_ji))[a, b]``."""
        n, ncol = self.n, self.ncol
        B = self._D_over_h - T * (self._L_ak * A[:, :, :, None, :])
        return B.reshape(self.ntst, ncol * n, (ncol + 1) * n)

    # ----------------------------------------------------------- analysis
    def monodromy(self, J) -> np.ndarray:
        """``Y(1)`` of ``Y' = T f_x(u) Y``, ``Y(0) = I``, by the collocation blocks of ``J``: per interval
        ``B_j [Y_{j,0}; Y_{j,1..ncol}] = 0``, so ``Y_{j+1} = G_j Y_j``, ``G_j = -(B_j^{(1..)})^{-1} B_j^{(0)}``
        (its last node rows), which the condensation of ``J`` has computed already."""
        n = self.n
        if isinstance(J, CollocationJacobian):
            G = J.transfer_matrices()
        else:
            Bs = np.stack([np.asarray(J)[self._block(j)] for j in range(self.ntst)])
            G = np.linalg.solve(Bs[:, :, n:], -Bs[:, :, :n])[:, -n:, :]
        # the product G_{ntst-1} ... G_0, pairwise (log2(ntst) batched products instead of ntst small ones)
        while G.shape[0] > 1:
            if G.shape[0] % 2:
                last = G[-1:]
                G = np.concatenate([np.matmul(G[1:-1:2], G[0:-1:2]), last])
            else:
                G = np.matmul(G[1::2], G[0::2])
        return G[0]

    def analyse(self, z, J, t):
        U, T, _ = self.unpack(z)
        mult = eigvals(self.monodromy(J))
        trivial, others = split_trivial(mult)
        n_un = int(np.count_nonzero(np.abs(others) > 1.0 + 1e-9))
        Uc, _ = self._at_collocation(U)
        mean = self._quad @ Uc.reshape(-1, self.n)
        samples = np.matmul(self._samples, U[self.nodes]).reshape(-1, self.n)
        amp = float(np.max(np.linalg.norm(samples - mean, axis=1)))
        data = {"period": T, "amplitude": amp, "trivial_multiplier_error": float(abs(mult[trivial] - 1.0)),
                "profile": U.copy(), "mesh": self.node_times.copy(), "ncol": self.ncol}
        return Analysis(mult, n_un, {"LPC": float(t[-1]), **cycle_tests(others)}, data)

    def confirm(self, kind, z, J, t, an):
        data = {"period": an.data["period"], "amplitude": an.data["amplitude"]}
        others = split_trivial(an.eigenvalues)[1]
        if kind == "PD":
            mu = others[int(np.argmin(np.abs(others + 1.0)))]
            return abs(mu + 1.0) < 1e-4, dict(data, multiplier=float(mu.real)), None
        if kind == "NS":
            # a complex pair on the unit circle; a real pair mu, 1/mu (neutral saddle cycle) is not NS
            mu = others[int(np.argmin(np.abs(np.abs(others) - 1.0)))]
            ok = abs(abs(mu) - 1.0) < 1e-4 and abs(mu.imag) > 1e-6
            return ok, dict(data, theta=abs(float(np.angle(mu)))), None
        return True, data, None

    def accept(self, z, J, t, an):
        self.set_reference(self.unpack(z)[0])
        self._since_adapt += 1

    def remap(self, z):
        """Every ``adapt`` accepted points (0: never) the mesh follows the cycle (:meth:`remesh`)."""
        if self.adapt <= 0 or self._since_adapt < self.adapt:
            return None
        self._since_adapt = 0
        return self.remesh(z)


def interval_points(boundaries: np.ndarray, per_interval: int) -> np.ndarray:
    """``tau_j + h_j k/per_interval``, ``k = 0 .. per_interval - 1``, for every interval (the nodes of
    a mesh for ``per_interval = ncol``, without the final ``tau = 1``)."""
    b = np.asarray(boundaries, dtype=float)
    frac = np.arange(per_interval) / per_interval
    return (b[:-1, None] + np.diff(b)[:, None] * frac[None, :]).reshape(-1)


def piecewise_interpolation(boundaries: np.ndarray, ncol: int, times: np.ndarray) -> np.ndarray:
    """Matrix ``P`` (``len(times) x M``) with ``u(times) = P U`` for the piecewise polynomial of degree
    ``ncol`` through the node values ``U`` (mesh intervals ``boundaries``, ``ncol + 1`` equidistant
    nodes each, ends shared; ``times`` in [0, 1])."""
    boundaries = np.asarray(boundaries, dtype=float)
    times = np.asarray(times, dtype=float)
    ntst = boundaries.size - 1
    h = np.diff(boundaries)
    s_nodes = np.linspace(0.0, 1.0, ncol + 1)
    j = np.clip(np.searchsorted(boundaries, times, side="right") - 1, 0, ntst - 1)
    s = (times - boundaries[j]) / h[j]
    P = np.zeros((times.size, ntst * ncol + 1))
    # L_k(s) = prod_{i != k} (s - s_i) / (s_k - s_i) for all k at once: the factor i = k set to 1
    eye = np.eye(ncol + 1, dtype=bool)
    den = np.where(eye, 1.0, s_nodes[:, None] - s_nodes[None, :])                 # (k, i)
    num = np.where(eye[None], 1.0, s[:, None, None] - s_nodes[None, None, :])     # (point, k, i)
    lk = np.prod(num / den[None], axis=2)                                           # (point, k)
    P[np.arange(times.size)[:, None], j[:, None] * ncol + np.arange(ncol + 1)[None, :]] = lk
    return P


def split_trivial(mult: np.ndarray) -> tuple[int, np.ndarray]:
    """``(index of the trivial multiplier, the others)``: the trivial one (eigenvalue 1 of the monodromy,
    the phase direction) is the multiplier closest to 1."""
    trivial = int(np.argmin(np.abs(mult - 1.0)))
    return trivial, np.delete(mult, trivial)


def cycle_tests(mult: np.ndarray) -> dict[str, float]:
    """Test functions on the nontrivial Floquet multipliers ``mult`` (MatCont's): period doubling
    ``psi_PD = prod_i (1 + mu_i)`` (zero when a multiplier is -1), Neimark-Sacker
    ``psi_NS = prod_{i<j} (mu_i mu_j - 1)`` (zero when a complex pair, or a real pair mu, 1/mu, is on
    / across the unit circle: :meth:`LimitCycleSystem.confirm` keeps the complex case). Both real for
    a real monodromy matrix (conjugate pairs)."""
    pd = complex(np.prod(1.0 + mult)) if mult.size else 1.0
    ns = 1.0 + 0j
    for a in range(mult.size - 1):
        ns *= complex(np.prod(mult[a] * mult[a + 1:] - 1.0))
    return {"PD": float(pd.real), "NS": float(ns.real)}


def hopf_cycle_guess(problem: ContinuationProblem, x0: np.ndarray, p0: np.ndarray, omega: float, eps: float,
                     M: int) -> tuple[np.ndarray, np.ndarray]:
    """``(U, V)``: the nodes of ``x0 + eps Re(q e^{2 pi i tau})`` and of ``Re(q e^{2 pi i tau})``
    (``f_x q = i omega q``, ``|q| = 1``, ``Re q . Im q = 0``) at ``tau = m/(M - 1)``."""
    A = problem.jacobians(np.asarray(x0, dtype=float), np.asarray(p0, dtype=float), ())[0]
    _, _, Vh = np.linalg.svd(A - 1j * omega * np.eye(A.shape[0]))
    q = Vh[-1].conj()
    # the phase that makes Re q and Im q orthogonal: q e^{i phi}, tan(2 phi) = -2 Re.Im / (|Re|^2 - |Im|^2)
    phi = 0.5 * math.atan2(-2.0 * float(q.real @ q.imag), float(q.real @ q.real - q.imag @ q.imag))
    q = q * np.exp(1j * phi) / np.linalg.norm(q)
    tau = np.linspace(0.0, 1.0, M)
    V = np.real(q[None, :] * np.exp(2j * math.pi * tau)[:, None])
    return np.asarray(x0, dtype=float)[None, :] + eps * V, V


def continue_limit_cycles(problem: ContinuationProblem, hopf_point, free: str | None = None,
                          settings: ContinuationSettings | None = None, *, ntst: int = 20, ncol: int = 4,
                          amplitude: float = 1e-2, adapt: int = 3) -> Branch:
    """Limit cycles born at the Hopf point ``hopf_point`` (a :class:`~.results.SpecialPoint` of kind H,
    with ``data['omega']``), continued in ``free`` (default: the problem's free parameter); the first
    cycle has amplitude ~``amplitude`` (module docstring); the mesh is adapted every ``adapt`` points
    (0: uniform throughout). Raises :class:`NoConvergenceError` if no cycle is found near the guess."""
    omega = float(hopf_point.data.get("omega", math.nan))
    if not (math.isfinite(omega) and omega > 0):
        raise ProblemDefinitionError("a limit-cycle start needs a Hopf point with a positive data['omega']")
    x0, p0 = np.asarray(hopf_point.x, dtype=float), np.asarray(hopf_point.p, dtype=float)
    U, V = hopf_cycle_guess(problem, x0, p0, omega, amplitude, ntst * ncol + 1)
    return _trace(problem, free, p0, U, 2.0 * math.pi / omega, np.concatenate([V.reshape(-1), [0.0, 0.0]]),
                  settings, ntst, ncol, adapt, f"no cycle of amplitude ~{amplitude:g} near the Hopf point", True)


def continue_limit_cycles_from_orbit(problem: ContinuationProblem, orbit, period: float, p0,
                                     free: str | None = None, settings: ContinuationSettings | None = None, *,
                                     ntst: int = 20, ncol: int = 4, adapt: int = 3) -> Branch:
    """Limit cycles from a known (approximate) periodic orbit at parameters ``p0`` (MatCont's
    init_LC_LC / init_orb_LC): ``orbit`` is a callable ``u(tau)`` (``tau`` in [0, 1], one period,
    array in, ``(len(tau), n)`` out) or samples ``(K, n)`` at ``tau = k/(K - 1)`` (first = last),
    ``period`` its period; continued in ``free`` toward increasing values (``settings.backward``:
    decreasing)."""
    st = settings or ContinuationSettings()
    tau = np.linspace(0.0, 1.0, ntst * ncol + 1)
    if callable(orbit):
        U = np.asarray(orbit(tau), dtype=float).reshape(tau.size, problem.n)
    else:
        samples = np.asarray(orbit, dtype=float)
        if samples.ndim != 2 or samples.shape[1] != problem.n or samples.shape[0] < 3:
            raise ProblemDefinitionError(f"orbit samples must have shape (K >= 3, {problem.n}), got {samples.shape}")
        ts = np.linspace(0.0, 1.0, samples.shape[0])
        U = np.column_stack([np.interp(tau, ts, samples[:, a]) for a in range(problem.n)])
    if not (math.isfinite(period) and period > 0):
        raise ProblemDefinitionError(f"the orbit's period must be positive, got {period!r}")
    p0 = np.asarray(p0, dtype=float)
    direction = np.zeros(U.size + 2)
    direction[-1] = -1.0 if st.backward else 1.0
    return _trace(problem, free, p0, U, float(period), direction, st, ntst, ncol, adapt, "no cycle near the given orbit",
                  False)


def _trace(problem, free, p0, U, T, direction, settings, ntst, ncol, adapt, failure: str, at_hopf: bool) -> Branch:
    """Correct the guess ``(U, T, p0[free])`` onto the cycle branch (``at_hopf``: Newton on the
    hyperplane through it normal to ``direction``; else minimum-norm Newton, the branch point nearest
    the given orbit) and follow it, starting along ``direction``."""
    st = settings or ContinuationSettings()
    i = problem.free_indices(free, 1)[0]
    sys = LimitCycleSystem(problem, i, p0, ntst, ncol, U, adapt)
    z_guess = np.concatenate([U.reshape(-1), [T, p0[i]]])
    tol = min(st.fun_tol, 1e-9)
    if at_hopf:
        # Newton on the hyperplane through the guess normal to its direction (AUTO's start at a Hopf
        # point: the amplitude stays ~eps): a square solve per iteration instead of the minimum-norm
        # step's lstsq (Brusselator, ntst = 40: 30 ms instead of 200 ms CPU for the 3 iterations)
        corr = hyperplane_newton(sys.residual_jacobian, z_guess, direction / np.linalg.norm(direction), tol=tol,
                                 max_iters=st.max_start_iters, accept_tol=tol)
    else:
        corr = gauss_newton(sys.residual_jacobian, z_guess, tol, st.max_start_iters)
    if not corr.ok:
        raise NoConvergenceError("initial limit cycle", x=U[0], p=p0, residual=float(np.linalg.norm(corr.F))
                                 if corr.F is not None else math.nan, iterations=st.max_start_iters,
                                 detail=f"{failure} ({corr.reason})")
    z0 = corr.z
    sys.set_reference(sys.unpack(z0)[0])
    _, J0 = sys.residual_jacobian(z0)
    return CurveTracer(sys, z0, tangent(J0, direction), st, "LC").run()


def cycle_profile(point) -> np.ndarray:
    """The ``M x n`` node values of a limit-cycle branch point (at the node times :func:`cycle_mesh`)."""
    return np.asarray(point.data["profile"], dtype=float)


def cycle_mesh(point) -> np.ndarray:
    """The ``M`` node times (``tau`` in [0, 1]) of a limit-cycle branch point's profile."""
    return np.asarray(point.data["mesh"], dtype=float)


def cycle_values(point, times) -> np.ndarray:
    """The cycle of a limit-cycle branch point at ``times`` (``tau`` in [0, 1], one period), shape
    ``(len(times), n)``: its collocation polynomial, not an interpolation of the nodes."""
    ncol = int(point.data["ncol"])
    boundaries = cycle_mesh(point)[::ncol]
    return piecewise_interpolation(boundaries, ncol, np.asarray(times, dtype=float)) @ cycle_profile(point)


__all__: Sequence[str] = ("LimitCycleSystem", "continue_limit_cycles", "continue_limit_cycles_from_orbit",
                          "collocation_matrices", "cycle_tests", "hopf_cycle_guess", "cycle_profile", "cycle_mesh",
                          "cycle_values", "piecewise_interpolation")
