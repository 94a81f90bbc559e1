"""The closed loop as a parametrised vector field for the continuation engine (ω0 and the physical
parameters in the parameter vector).

p = (x_r, y_r, omega0, m, inertia, radius, b, xi, c_moy); the winder layout comes from ``base_params``.
For each physical tuple p[2:9] the gains are synthesised once and bound in a
:class:`~.equations.LoopEquations` (cached, least recently used first out): f(x, p) is that closed loop's
rhs at q_r = p[0:2], ``jac_x`` its analytic state Jacobian; ``jac_p`` is analytic for (x_r, y_r) and a
complex step (h = 1e-30, exact to rounding) for the others, through a design synthesised at the complex
parameters (the synthesis is holomorphic in them), cached per (p[2:9], column).  No equations here:
they are :mod:`.equations`'.

``f_and_jacobians(x, p, free=)`` returns ``(f, jac_x, jac_p[:, free])`` from one scalar pass (the
engine's combined callback, AUTO's FUNC with IJAC = 1), remembered for the last (x, p) so that a
``jac_x`` / ``jac_p`` at the same point does not evaluate it again.  ``f`` accepts complex x and p
(complex steps of the engine).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import numpy as np

from .controllers import ControllerKind, Gains, synthesise_gains
from .equations import LoopEquations
from .parameters import CDPRParams, validate_omega0

PARAM_NAMES: tuple[str, ...] = ("x_r", "y_r", "omega0", "m", "inertia", "radius", "b", "xi", "c_moy")
_COMPLEX_STEP = 1e-30
_FLOAT = np.dtype(float)
_CACHE_SIZE = 256


def _cached(cache: OrderedDict, key, build, size: int):
    """cache[key], built by ``build()`` when missing; least recently used entries beyond ``size`` dropped."""
    hit = cache.get(key)
    if hit is None:
        hit = cache[key] = build()
        if len(cache) > size:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return hit


class CDPRVectorField:
    """f(x, p), jac_x(x, p), jac_p(x, p) for one controller kind and winder layout."""

    param_names: tuple[str, ...] = PARAM_NAMES

    def __init__(self, kind: ControllerKind | str, base_params: CDPRParams | None = None) -> None:
        self.kind = ControllerKind(kind)
        self.base_params = base_params if base_params is not None else CDPRParams()
        self._winders = self.base_params.winders_array
        self._cache: OrderedDict[tuple, LoopEquations] = OrderedDict()
        self._cplx_cache: OrderedDict[tuple, tuple[np.ndarray, LoopEquations]] = OrderedDict()
        self._last_key: tuple[list, list] | None = None
        self._last_jac: np.ndarray | None = None          # [∂f/∂x | ∂f/∂(x_r, y_r)] at _last_key
        # the equations of the last physical tuple p[2:9] (consecutive calls share it)
        self._last_phys: list | None = None
        self._last_eq: LoopEquations | None = None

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

    def equations(self, p: Sequence[float]) -> LoopEquations:
        """The closed-loop equations for the physical part p[2:9] of a real p (cached per tuple)."""
        return self._eq(np.real(np.asarray(p, dtype=complex if np.iscomplexobj(p) else float)).tolist())

    def _eq(self, pl: list) -> LoopEquations:
        """:meth:`equations` for ``pl = p.tolist()`` (p real); the last one reused for the same p[2:9]."""
        key = pl[2:9]
        if key == self._last_phys:
            return self._last_eq
        eq = _cached(self._cache, tuple(key), lambda: self._bind(key), _CACHE_SIZE)
        self._last_phys, self._last_eq = key, eq
        return eq

    def gains(self, p: Sequence[float]) -> Gains:
        """The gains synthesised for p[2:9] (the same object for the same tuple, while cached)."""
        return self.equations(p).gains

    def _bind(self, phys: Sequence) -> LoopEquations:
        """Synthesise the gains for (ω0, m, I, R, b, ξ, C_moy) = ``phys`` (real or complex) and bind them."""
        omega0, m, inertia, radius, b, xi, c_moy = phys
        g = synthesise_gains(self.kind, omega0, m, inertia, radius, b, xi, c_moy, self._winders)
        return LoopEquations(g, m, inertia, radius, b, self._winders)

    def f(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Closed-loop rhs ẋ = f(x, p), shape (..., n): the scalar path for one real state; complex or
        batched arguments broadcast (complex physical parameters: a design synthesised at them)."""
        if type(x) is not np.ndarray or type(p) is not np.ndarray:
            x = np.asarray(x)
            p = np.asarray(p)
        if x.ndim == 1 and x.dtype.kind == "f" and p.dtype.kind == "f":
            pl = p.tolist()
            return np.array(self._eq(pl).rhs_floats(x.tolist(), pl[0], pl[1]))
        if p.dtype.kind == "c" and np.any(p[2:9].imag != 0):
            return self._bind(tuple(p[2:9])).rhs(x, p[0:2])
        if p.dtype.kind not in "fc":
            p = p.astype(float)
        return self.equations(p).rhs(x, p[0:2])

    def f_and_jacobians(self, x: np.ndarray, p: np.ndarray, free: Sequence[int] | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f(x, p), ∂f/∂x, ∂f/∂p[:, free])``, shapes (n,), (n, n), (n, len(free)) (default: all 9
        columns), equal to :meth:`f`, :meth:`jac_x`, :meth:`jac_p`.

        One real state: f, ∂f/∂x and ∂f/∂(x_r, y_r) from one scalar pass (remembered for the last (x, p),
        as :meth:`jac_x` does), the other columns by the cached complex-step designs of :meth:`jac_p`;
        other arguments (not one real state): the three separate methods."""
        if not (type(x) is np.ndarray and x.dtype is _FLOAT and x.ndim == 1
                and type(p) is np.ndarray and p.dtype is _FLOAT):      # (the engine's case: no conversions)
            xa, pa = np.asarray(x), np.asarray(p)
            if not (xa.ndim == 1 and xa.dtype.kind == "f" and pa.dtype.kind == "f"):
                return self.f(x, p), self.jac_x(x, p), self.jac_p(x, p, free)
            x, p = np.asarray(xa, dtype=float), np.asarray(pa, dtype=float)
        pl = p.tolist()
        xl = x.tolist()
        fl, J = self._eq(pl).fjac_floats(xl, pl[0], pl[1])
        n = len(fl)
        # jac_x / jac_p at this point (a curve system may ask for them next) reuse the pass; the
        # caller owns the returned blocks (views of J), so the remembered [A | B] is a copy of J
        self._last_key = (xl, pl)
        self._last_jac = J.copy()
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
        """(∂f/∂x, ∂f/∂(x_r, y_r)) from one scalar pass, remembered for the last (x, p)."""
        key = (x.tolist(), p.tolist())     # (== on floats: a NaN never matches, -0.0 matches 0.0)
        if key != self._last_key:
            self._last_jac = self._eq(key[1]).fjac_floats(key[0], key[1][0], key[1][1])[1]
            self._last_key = key
        n = self.n_states
        return self._last_jac[:, :n], self._last_jac[:, n:]

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂x, shape (n, n)."""
        return self._jacobians(np.asarray(x, dtype=float), np.asarray(p, dtype=float))[0].copy()

    def _complex_design(self, p: np.ndarray, j: int) -> tuple[np.ndarray, LoopEquations]:
        """(p + i h e_j, the equations designed for it), cached per (p[2:9], j): the design does not
        depend on x."""
        def build():
            pc = p.astype(complex)
            pc[j] += 1j * _COMPLEX_STEP
            return pc, self._bind(tuple(pc[2:9]))
        return _cached(self._cplx_cache, (j, *p[2:9].tolist()), build, _CACHE_SIZE * 7)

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
        _pc, eq = self._complex_design(p, j)
        return eq.rhs(x, p[0:2]).imag / _COMPLEX_STEP


def vector_field(kind: ControllerKind | str, base_params: CDPRParams | None = None) -> CDPRVectorField:
    """Parametrised closed-loop vector field for continuation (see :class:`CDPRVectorField`)."""
    return CDPRVectorField(kind, base_params)
