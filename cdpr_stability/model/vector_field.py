"""Generic parametrised closed-loop vector field for the continuation engine.

p = (x_r, y_r, omega0, m, inertia, radius, b, xi, c_moy); the winder layout comes from ``base_params``.
f(x, p) is the closed-loop rhs, jac_x its analytic state Jacobian, jac_p the parameter Jacobian:
analytic for (x_r, y_r), complex-step (h = 1e-30, exact to rounding) for the others, since the gain
synthesis is holomorphic in them.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import numpy as np

from .closed_loop import jacobians_raw, rhs_raw
from .controllers import ControllerKind, Gains, synthesise_gains
from .parameters import CDPRParams, validate_omega0

PARAM_NAMES: tuple[str, ...] = ("x_r", "y_r", "omega0", "m", "inertia", "radius", "b", "xi", "c_moy")
_COMPLEX_STEP = 1e-30
_CACHE_SIZE = 256


class CDPRVectorField:
    """f(x, p), jac_x(x, p), jac_p(x, p) for one controller kind and winder layout."""

    param_names: tuple[str, ...] = PARAM_NAMES

    def __init__(self, kind: ControllerKind | str, base_params: CDPRParams | None = None) -> None:
        self.kind = ControllerKind(kind)
        self.base_params = base_params if base_params is not None else CDPRParams()
        self._winders = self.base_params.winders_array
        self._cache: OrderedDict[tuple, Gains] = OrderedDict()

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
        """Closed-loop rhs ẋ = f(x, p), shape (n,)."""
        p = np.asarray(p, dtype=float)
        return self._eval(np.asarray(x, dtype=float), p, self._gains(p))

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Analytic ∂f/∂x, shape (n, n)."""
        p = np.asarray(p, dtype=float)
        return jacobians_raw(np.asarray(x, dtype=float), p[0:2], self._gains(p), p[3], p[4], p[5], p[6],
                             self._winders)[0]

    def jac_p(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """∂f/∂p, shape (n, 9): analytic for (x_r, y_r), complex-step for the rest."""
        x = np.asarray(x, dtype=float)
        p = np.asarray(p, dtype=float)
        out = np.empty((self.n_states, len(PARAM_NAMES)))
        out[:, 0:2] = jacobians_raw(x, p[0:2], self._gains(p), p[3], p[4], p[5], p[6], self._winders)[1]
        for j in range(2, len(PARAM_NAMES)):
            pc = p.astype(complex)
            pc[j] += 1j * _COMPLEX_STEP
            # Complex designs are not cached: each is used once.
            g = synthesise_gains(self.kind, *pc[2:9], self._winders)
            out[:, j] = self._eval(x, pc, g).imag / _COMPLEX_STEP
        return out


def vector_field(kind: ControllerKind | str, base_params: CDPRParams | None = None) -> CDPRVectorField:
    """Parametrised closed-loop vector field for continuation (see :class:`CDPRVectorField`)."""
    return CDPRVectorField(kind, base_params)
