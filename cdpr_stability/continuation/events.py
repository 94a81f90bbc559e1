r"""Test functions for special points (MatCont conventions) and eigenvalue classification helpers.

On an equilibrium curve ``z = (x, alpha)`` with unit tangent ``t``:

* LP (fold):   :math:`\psi_{LP} = t_{\alpha}` (last tangent component);
* BP (branch): :math:`\psi_{BP} = \det\begin{pmatrix} f_x & f_\alpha \\ t^T \end{pmatrix}`;
* H (Hopf):    :math:`\psi_H = \prod_{i<j} (\lambda_i + \lambda_j) / (1 + |\lambda_i| + |\lambda_j|)`,
  which has the sign of ``det(2 f_x (.) I)`` (bialternate product) but is bounded; it vanishes both at
  Hopf points and at **neutral saddles** (real pair ``lambda, -lambda``), so a located zero is only
  accepted as H when the pair with the smallest sum is a complex pair ``+-i omega``, ``omega > 0``.

The location itself is done by the generic driver (:mod:`.engine`, Brent's method along the chord
with Newton correction onto the curve).

**Events.**  Everything the driver watches for along a curve is a :class:`SignChangeEvent`: a scalar
``psi(z)`` whose sign change between two accepted points ``z_A, z_B``,

.. math::  \psi(z_A)\, \psi(z_B) < 0,

marks a point to locate on the arc between them (the zero of ``s -> psi(z(s))`` on the chord
``z(s)``, :meth:`~.engine.CurveTracer._locate`).  Three kinds:

* :class:`BifurcationTestEvent`: a test function of the curve system (``LP``, ``H``, ``CP``, ...), the
  located zero confirmed by the system (e.g. a neutral saddle is no Hopf point) with its data;
* :class:`UserFunctionEvent`: a user function ``g(x, p)`` (``settings.user_functions``), a ``UZ`` point;
* :class:`ParameterBoundEvent`: ``psi = a_k - bound`` of a free parameter, a *terminal* event: the
  run ends with an ``EP`` on the bound, and no later event of the step is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Callable

import numpy as np

from .errors import ProblemDefinitionError
from .predictor import tangent

if TYPE_CHECKING:
    from .engine import Analysis, CurveSystem

# below this many eigenvalues the n(n-1)/2 pair products are cheaper as Python complex arithmetic
# than as (fancy-indexed) numpy arrays
_SCALAR_N = 12


@lru_cache(maxsize=None)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, 1)``, computed once per ``n``."""
    return np.triu_indices(n, 1)


def pair_sum_test(eig: np.ndarray) -> float:
    """``prod_{i<j} (l_i + l_j)/(1 + |l_i| + |l_j|)`` (real); 1.0 for fewer than two eigenvalues."""
    n = eig.size
    if n < 2:
        return 1.0
    if n <= _SCALAR_N:
        ev = eig.tolist()
        mag = [abs(lam) for lam in ev]
        prod = 1.0
        for a in range(n - 1):
            la, ma = ev[a], 1.0 + mag[a]
            for b in range(a + 1, n):
                prod *= (la + ev[b]) / (ma + mag[b])
        return float(prod.real)
    i, j = _pairs(n)
    s = (eig[i] + eig[j]) / (1.0 + np.abs(eig[i]) + np.abs(eig[j]))
    return float(np.prod(s).real)


def closest_pair(eig: np.ndarray) -> tuple[int, int]:
    """Indices of the eigenvalue pair with the smallest normalised sum ``|l_i + l_j|``."""
    i, j = _pairs(eig.size)
    s = np.abs(eig[i] + eig[j]) / (1.0 + np.abs(eig[i]) + np.abs(eig[j]))
    k = int(np.argmin(s))
    return int(i[k]), int(j[k])


def imaginary_pair(eig: np.ndarray, tol: float) -> float | None:
    """``omega`` if the pair with the smallest sum is ``+-i omega`` with ``omega > tol (1 + max|l|)``,
    else ``None`` (e.g. a neutral saddle ``+-lambda``)."""
    if eig.size < 2:
        return None
    i, j = closest_pair(eig)
    li, lj = eig[i], eig[j]
    scale = 1.0 + float(np.max(np.abs(eig)))
    if abs(li.imag) > tol * scale and abs(li - np.conj(lj)) <= 1e-6 * scale and abs(li.real) <= 1e-6 * scale:
        return float(abs(li.imag))
    return None


def n_unstable(eig: np.ndarray) -> int:
    """Number of eigenvalues with positive real part (tiny real parts from rounding count as zero):
    ``#{i : Re l_i > 1e-11 (1 + max_j |l_j|)}``."""
    if eig.size <= _SCALAR_N:
        ev = eig.tolist()
        if not ev:
            return 0
        thr = 1e-11 * (1.0 + max([abs(lam) for lam in ev]))
        count = 0
        for lam in ev:
            if lam.real > thr:
                count += 1
        return count
    scale = 1.0 + float(np.max(np.abs(eig)))
    return int(np.count_nonzero(eig.real > 1e-11 * scale))


def stability_and_pair_sum(eig: np.ndarray) -> tuple[int, float]:
    """``(n_unstable(eig), pair_sum_test(eig))`` in one pass over the eigenvalues (both are needed at
    every equilibrium point)."""
    n = eig.size
    if n > _SCALAR_N:
        return n_unstable(eig), pair_sum_test(eig)
    ev = eig.tolist()
    if not ev:
        return 0, 1.0
    mag = [abs(lam) for lam in ev]
    thr = 1e-11 * (1.0 + max(mag))
    n_un = 0
    for lam in ev:          # (a plain loop: a generator in sum() costs more than the count here)
        if lam.real > thr:
            n_un += 1
    prod = 1.0
    for a in range(n - 1):
        la, ma = ev[a], 1.0 + mag[a]
        for b in range(a + 1, n):
            prod *= (la + ev[b]) / (ma + mag[b])
    return n_un, float(prod.real)


def remove_nearest(eig: np.ndarray, targets) -> np.ndarray:
    """``eig`` without the entries nearest to each of ``targets`` (each removed once)."""
    keep = np.ones(eig.size, dtype=bool)
    for tg in targets:
        d = np.abs(eig - tg)
        d[~keep] = np.inf
        keep[int(np.argmin(d))] = False
    return eig[keep]


# ------------------------------------------------------------------------------------------- events
_NAN = math.nan
@dataclass(slots=True, eq=False)
class Crossing:
    """A located zero of an event function: at chord parameter ``s`` of the step, the curve point
    ``z`` with its Jacobian ``J`` and tangent ``t``; ``kind`` the point's label, ``data`` its data,
    ``analysis`` its analysis (``None``: to be computed by the driver when the point is kept)."""

    s: float
    kind: str
    z: np.ndarray
    J: np.ndarray
    t: np.ndarray
    analysis: "Analysis | None" = None
    data: dict = field(default_factory=dict)
    message: str = ""
    terminal: bool = False


class SignChangeEvent:
    """A scalar function ``psi`` along the curve, watched for sign changes (module docstring).

    The driver evaluates :meth:`value` at every accepted point (an event with an ``analysis_key``: the
    analysis's test value of that name, read directly), tests :meth:`crossed` on the values at
    the two ends of each step and locates the zero with :meth:`value_on_curve`; then :meth:`located`
    turns the located point into a :class:`Crossing` (or rejects it), and :meth:`location_failed`
    decides what a failed location gives."""

    kind: str = "?"
    # not None: ``value(z, analysis) == analysis.tests.get(analysis_key, nan)`` -- the driver then reads
    # it from the analysis itself, all such events at once, without calling :meth:`value`
    analysis_key: str | None = None
    terminal = False             # a crossing ends the run (and cuts the step's later crossings)
    full_jacobian = False        # value_on_curve needs every row of J exact (CurveSystem.test_needs_full_jacobian)
    reevaluated_after_remap = True   # value recomputed when the curve's discretisation changes

    def value(self, z: np.ndarray, analysis: "Analysis") -> float:
        """``psi`` at an accepted point ``z`` with its analysis."""
        raise NotImplementedError

    def crossed(self, psi_a: float, psi_b: float) -> bool:
        """``psi_a psi_b < 0`` with both finite (a NaN value means "undefined there": no detection).
        An override may accept more, but only pairs with ``psi_a psi_b <= 0`` (the driver tests
        that first)."""
        return psi_a * psi_b < 0.0 and math.isfinite(psi_a) and math.isfinite(psi_b)

    def value_on_curve(self, z: np.ndarray, J: np.ndarray, t: np.ndarray) -> float:
        """Accurate ``psi`` at a curve point, while locating its zero."""
        raise NotImplementedError

    def located(self, s: float, z: np.ndarray, J: np.ndarray, t: np.ndarray) -> Crossing | None:
        """The crossing at the located zero, or ``None`` if it is no point of this kind."""
        raise NotImplementedError

    def location_failed(self, err: Exception, end: Crossing) -> Crossing | None:
        """What a failed location gives (``end``: the step's end point as a crossing): by default
        nothing (the sign change is dropped)."""
        return None


class BifurcationTestEvent(SignChangeEvent):
    """Test function ``kind`` of the curve system (``analysis.tests[kind]`` at accepted points,
    :meth:`~.engine.CurveSystem.test_value` while locating); the located zero is analysed
    accurately (:meth:`~.engine.CurveSystem.analyse_special`) and confirmed by the system, which
    may move it (``z_refined``, e.g. a BP refined on its augmented system)."""

    def __init__(self, system: "CurveSystem", kind: str) -> None:
        self.system = system
        self.kind = self.analysis_key = kind
        self.full_jacobian = bool(system.test_needs_full_jacobian(kind))

    def value(self, z, analysis):
        return analysis.tests.get(self.kind, _NAN)

    def value_on_curve(self, z, J, t):
        return self.system.test_value(self.kind, z, J, t)

    def located(self, s, z, J, t):
        system = self.system
        analysis = system.analyse_special(z, J, t)
        ok, data, z_refined = system.confirm(self.kind, z, J, t, analysis)
        if not ok:
            return None
        if z_refined is not None:
            _, J = system.residual_jacobian(z_refined)
            z, t = z_refined, tangent(J, t)
            analysis = system.analyse_special(z, J, t)
        return Crossing(s, self.kind, z, J, t, analysis, data)


class UserFunctionEvent(SignChangeEvent):
    """User function ``g(x, p)`` named ``name`` (``settings.user_functions``): a ``UZ`` point with
    ``data['function'] = name``.  NaN means undefined there (no detection); a function that raises
    or returns no number is a :class:`~.errors.ProblemDefinitionError`, never a location failure."""

    kind = "UZ"
    # the user's g is not called again when only the discretisation of the point changes
    reevaluated_after_remap = False

    def __init__(self, system: "CurveSystem", name: str, function: Callable) -> None:
        if not isinstance(name, str) or not callable(function):
            raise ProblemDefinitionError(f"settings.user_functions maps names to callables g(x, p) -> float; "
                                         f"got {name!r}: {function!r}")
        self.system = system
        self.name = name
        self.function = function

    def value(self, z, analysis=None):
        x, p = self.system.split(z)
        try:
            return float(self.function(x.copy(), p))
        except Exception as exc:
            raise ProblemDefinitionError(f"user function {self.name!r} failed at x = {np.array2string(x, precision=8)}, "
                                         f"p = {np.array2string(p, precision=8)}: {exc!r}") from exc

    def value_on_curve(self, z, J, t):
        return self.value(z)

    def located(self, s, z, J, t):
        return Crossing(s, "UZ", z, J, t, self.system.analyse_special(z, J, t), {"function": self.name})

    def location_failed(self, err, end):
        if isinstance(err, ProblemDefinitionError):
            raise err       # the user's function failed: not a location problem
        return None


class ParameterBoundEvent(SignChangeEvent):
    """``psi = a_k - bound`` for free parameter ``k`` (``settings.bounds``): a terminal ``EP`` on the
    bound.  A step that ends exactly on the bound counts (``psi_a psi_b <= 0``, ``psi_a != psi_b``), and a
    failed location falls back to the step's end point."""

    kind = "EP"
    terminal = True

    def __init__(self, system: "CurveSystem", index: int, bound: float) -> None:
        self.system = system
        self.index = index
        self.bound = bound
        self.name = system.free[index]

    def value(self, z, analysis=None):
        return self.system.free_values(z)[self.index] - self.bound

    def crossed(self, psi_a, psi_b):
        return psi_a * psi_b <= 0 and psi_b != psi_a

    def value_on_curve(self, z, J, t):
        return self.value(z)

    def located(self, s, z, J, t):
        name, bound = self.name, self.bound
        return Crossing(s, "EP", z, J, t, None, {"bound": name, "value": bound},
                        message=f"parameter {name} reached its bound {bound}", terminal=True)

    def location_failed(self, err, end):
        return self.located(end.s, end.z, end.J, end.t)
