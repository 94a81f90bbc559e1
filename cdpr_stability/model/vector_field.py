"""Generic parametrised closed-loop vector field for the continuation engine.

p = (x_r, y_r, omega0, m, inertia, radius, b, xi, c_moy); the winder layout comes from ``base_params``.
f(x, p) is the closed-loop rhs, jac_x its analytic state Jacobian, jac_p the parameter Jacobian:
analytic for (x_r, y_r), complex-step (h = 1e-30, exact to rounding) for the others, since the gain
synthesis is holomorphic in them.

Cost: ``jac_p(x, p, free=indices)`` computes only the requested columns (the continuation engine
asks for the free parameters only); the complex-step gain designs depend on p alone and are cached
per (parameter tuple, column), so a physical-parameter column costs one complex rhs evaluation.
``jac_x`` and the (x_r, y_r) columns come from one ``jacobians_raw`` call, remembered for the last
(x, p) so that ``jac_x`` followed by ``jac_p`` at the same point evaluates it once; ``f`` of one real
state is the scalar-Python :mod:`.fast_paths` (complex / batched arguments: ``rhs_raw``).
``f_and_jacobians(x, p, free=)`` returns ``(f, jac_x, jac_p[:, free])`` from one
:func:`.fast_paths.fjac_scalar` pass (the engine's combined callback, AUTO's FUNC with IJAC = 1).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import numpy as np

from .closed_loop import rhs_raw
from .controllers import ControllerKind, Gains, synthesise_gains
from .fast_paths import CableTable, cable_table, fjac_flat, fjac_scalar, rhs_scalar
from .parameters import CDPRParams, validate_omega0

PARAM_NAMES: tuple[str, ...] = ("x_r", "y_r", "omega0", "m", "inertia", "radius", "b", "xi", "c_moy")
_COMPLEX_STEP = 1e-30
_FLOAT = np.dtype(float)
_CACHE_SIZE = 256


class CDPRVectorField:
    """f(x, p), jac_x(x, p), jac_p(x, p) for one controller kind and winder layout."""

    param_names: tuple[str, ...] = PARAM_NAMES

    def __init__(self, kind: ControllerKind | str, base_params: CDPRParams | None = None) -> None:
        self.kind = ControllerKind(kind)
        self.base_params = base_params if base_params is not None else CDPRParams()
        self._winders = self.base_params.winders_array
        self._cache: OrderedDict[tuple, Gains] = OrderedDict()
        self._cplx_cache: OrderedDict[tuple, tuple[np.ndarray, Gains]] = OrderedDict()
        self._last_key: tuple[list, list] | None = None
        self._glist: dict[int, tuple] = {}
        self._last_jac: tuple[np.ndarray, np.ndarray] | np.ndarray | None = None
        self._pid = self.kind is ControllerKind.PID
        # cable table of the last physical parameter tuple p[2:9] (consecutive calls share it)
        self._last_phys: list | None = None
        self._last_table: CableTable | None = None

    @property
    def n_states(self) -> int:
        return self.kind.n_states

    @property
    def n_params(self) -> int:
        return len(PARAM_NAMES)

    def param_vector(self, q_ref: Sequence[float], omega0: float, params: CDPRParams | None = None) -> np.ndarray:
        """p = (x_r, y_r, ω0, m, I, R, b, ξ, C_moy) using ``params`` (default: ``base_params``)."""
        params = self.base_params if params is None else params
        return np.array([float(q_ref[0]), float(q_ref[1]), validate_omega0(omega0), *params.physical_tuple()])

    def params_from_vector(self, p: np.ndarray) -> CDPRParams:
        """Validated :class:`CDPRParams` for the physical part of p (winders from ``base_params``)."""
        m, inertia, radius, b, xi, c_moy = (float(v) for v in p[3:9])
        return self.base_params.replace(m=m, inertia=inertia, radius=radius, b=b, xi=xi, c_moy=c_moy)

    def _gains(self, p: np.ndarray) -> Gains:
        key = tuple(p[2:9].tolist())
        g = self._cache.get(key)
        if g is None:
            omega0, m, inertia, radius, b, xi, c_moy = key
            g = synthesise_gains(self.kind, omega0, m, inertia, radius, b, xi, c_moy, self._winders)
            self._cache[key] = g
            if len(self._cache) > _CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return g

    def _eval(self, x, p, g):
        return rhs_raw(x, p[0:2], g, p[3], p[4], p[5], p[6], self._winders)

    def f(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Closed-loop rhs ẋ = f(x, p), shape (n,) (scalar Python for one real state: :func:`.fast_paths.rhs_scalar`)."""
        if type(x) is not np.ndarray or type(p) is not np.ndarray:
            x = np.asarray(x)
            p = np.asarray(p)
        if x.ndim == 1 and x.dtype.kind == "f" and p.dtype.kind == "f":
            pl = p.tolist()
            return np.array(rhs_scalar(x.tolist(), pl[0], pl[1], self._table(pl, p), pl[3], pl[4], pl[5], pl[6],
                                       self._pid))
        p = np.asarray(p, dtype=float)
        return self._eval(np.asarray(x, dtype=float), p, self._gains(p))

    def f_and_jacobians(self, x: np.ndarray, p: np.ndarray, free: Sequence[int] | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f(x, p), ∂f/∂x, ∂f/∂p[:, free])``, shapes (n,), (n, n), (n, len(free)) (default: all 9
        columns), equal to :meth:`f`, :meth:`jac_x`, :meth:`jac_p`.

        One real state: f, ∂f/∂x and ∂f/∂(x_r, y_r) from one :func:`.fast_paths.fjac_scalar` pass
        (remembered for the last (x, p), as :meth:`jac_x` does), the other columns by the cached
        complex-step designs of :meth:`jac_p`; other arguments (not one real state): the three
        separate methods."""
        if not (type(x) is np.ndarray and x.dtype is _FLOAT and x.ndim == 1
                and type(p) is np.ndarray and p.dtype is _FLOAT):      # (the engine's case: no conversions)
            xa, pa = np.asarray(x), np.asarray(p)
            if not (xa.ndim == 1 and xa.dtype.kind == "f" and pa.dtype.kind == "f"):
                return self.f(x, p), self.jac_x(x, p), self.jac_p(x, p, free)
            x, p = np.asarray(xa, dtype=float), np.asarray(pa, dtype=float)
        pl = p.tolist()
        xl = x.tolist()
        fl, J = fjac_flat(xl, pl[0], pl[1], self._table(pl, p), pl[3], pl[4], pl[5], pl[6], self._pid)
        n = len(fl)
        # jac_x / jac_p at this point (a curve system may ask for them next) reuse the pass; the
        # caller owns the returned blocks (views of J), so the remembered [A | B] is a copy of J
        self._last_key = (xl, pl)
        self._last_jac = J.copy()             # (split into (A, B) by _jacobians when asked)
        if free is not None and len(free) == 1:
            j = free[0]
            if j == 0 or j == 1:              # one equilibrium-curve column: a slice of B
                return np.array(fl), J[:, :n], J[:, n + j: n + j + 1]
        elif free is not None and len(free) == 2 and free[0] == 0 and free[1] == 1:
            return np.array(fl), J[:, :n], J[:, n:]   # the two-parameter curves in (x_r, y_r): all of B
        A, B = J[:, :n], J[:, n:]
        cols = range(len(PARAM_NAMES)) if free is None else [int(j) for j in free]
        P = np.empty((len(fl), len(cols)))
        for k, j in enumerate(cols):
            P[:, k] = B[:, j] if j < 2 else self._cs_column(x, p, j)
        return np.array(fl), A, P

    def _jacobians(self, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x, ∂f/∂(x_r, y_r)) from one ``jacobians_raw`` call, remembered for the last (x, p)."""
        key = (x.tolist(), p.tolist())     # (== on floats: a NaN never matches, -0.0 matches 0.0)
        if key != self._last_key:
            self._last_jac = _jacobians_fast(x, p, self._cable_table(p), self._pid)
            self._last_key = key
        jac = self._last_jac
        if type(jac) is np.ndarray:           # [A | B] remembered by f_and_jacobians
            n = self.n_states
            jac = self._last_jac = (jac[:, :n], jac[:, n:])
        return jac

    def _table(self, pl: list, p: np.ndarray) -> CableTable:
        """:meth:`_cable_table` of ``p`` (``pl = p.tolist()``), the last one reused when ``p[2:9]`` is the same."""
        key = pl[2:9]
        if key == self._last_phys:
            return self._last_table
        table = self._cable_table(p)
        self._last_phys, self._last_table = key, table
        return table

    def _cable_table(self, p: np.ndarray) -> CableTable:
        """The gains of ``_gains(p)`` and the winders as per-cable float tuples (for the scalar path)."""
        g = self._gains(p)
        hit = self._glist.get(id(g))
        if hit is None or hit[0] is not g:
            hit = (g, cable_table(g, self._winders))
            self._glist[id(g)] = hit
            if len(self._glist) > 2 * _CACHE_SIZE:
                self._glist.clear()
        return hit[1]

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂x, shape (n, n)."""
        return self._jacobians(np.asarray(x, dtype=float), np.asarray(p, dtype=float))[0].copy()

    def _complex_design(self, p: np.ndarray, j: int) -> tuple[np.ndarray, Gains]:
        """(p + i h e_j, gains designed for it), cached per (p[2:9], j): the design does not depend on x."""
        key = (j, *p[2:9].tolist())
        hit = self._cplx_cache.get(key)
        if hit is None:
            pc = p.astype(complex)
            pc[j] += 1j * _COMPLEX_STEP
            hit = (pc, synthesise_gains(self.kind, *pc[2:9], self._winders))
            self._cplx_cache[key] = hit
            if len(self._cplx_cache) > _CACHE_SIZE * 7:
                self._cplx_cache.popitem(last=False)
        else:
            self._cplx_cache.move_to_end(key)
        return hit

    def jac_p(self, x: np.ndarray, p: np.ndarray, free: Sequence[int] | None = None) -> np.ndarray:
        """∂f/∂p: analytic for (x_r, y_r), complex-step for the rest.

        Shape (n, 9), or (n, len(free)) with the columns ``free`` only (indices into p)."""
        x = np.asarray(x, dtype=float)
        p = np.asarray(p, dtype=float)
        cols = range(len(PARAM_NAMES)) if free is None else [int(j) for j in free]
        out = np.empty((self.n_states, len(cols)))
        Jr = None
        for k, j in enumerate(cols):
            if j < 2:
                if Jr is None:
                    Jr = self._jacobians(x, p)[1]
                out[:, k] = Jr[:, j]
            else:
                out[:, k] = self._cs_column(x, p, j)
        return out

    def _cs_column(self, x: np.ndarray, p: np.ndarray, j: int) -> np.ndarray:
        """∂f/∂p_j (j ≥ 2) by complex step through the cached design for (p[2:9], j)."""
        pc, g = self._complex_design(p, j)
        # x_r, y_r enter pc as copies of p at design time: take them from the current p
        pc = pc.copy()
        pc[0:2] = p[0:2]
        return self._eval(x, pc, g).imag / _COMPLEX_STEP


def _jacobians_fast(x: np.ndarray, p: np.ndarray, cables: CableTable, pid: bool) -> tuple[np.ndarray, np.ndarray]:
    """``jacobians_raw(x, p[0:2], g, m, I, R, b, winders)`` for real arguments:
    :func:`.fast_paths.fjac_scalar` (same formulas, equal to rounding, see tests/model)."""
    m, inertia, R, b = (float(v) for v in p[3:7])
    _f, A, B = fjac_scalar(x.tolist(), float(p[0]), float(p[1]), cables, m, inertia, R, b, pid)
    return A, B


def vector_field(kind: ControllerKind | str, base_params: CDPRParams | None = None) -> CDPRVectorField:
    """Parametrised closed-loop vector field for continuation (see :class:`CDPRVectorField`)."""
    return CDPRVectorField(kind, base_params)
