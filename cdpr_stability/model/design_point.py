"""Is the design point of a configuration usable? The plant's check before it runs a configuration.

The controllers are designed at the centre (q_r = 0), and every stability domain the monitor computes
is continued from the equilibrium there. A configuration (params, controller, ω0) is usable at its
design point iff

1. the closed loop builds: the gains are synthesised and finite;
2. the centre equilibrium exists: Newton on f(x, 0) = 0 from the designed state x = 0 converges to a
   state whose position is the centre (the bias of Γ_c makes f(0, 0) = 0 for every layout);
3. it is asymptotically stable: max_i Re λ_i(∂f/∂x (x*, 0)) < 0;
4. every cable pulls: T_k = Γ_k(x*, 0) / R > 0 for k = 1, 2, 3 (positive pretension).

What the model guarantees (and the tests check): at the centre Γ = Γ_c = C_moy·Π·1, with Π the
orthogonal projection onto null(J0ᵀ). For a winder triangle with the origin strictly inside,
0 = Σ μ_k A_k with μ_k > 0, so null(J0ᵀ) is spanned by n_k = μ_k |A_k| > 0 and
Γ_c = C_moy (n·1 / |n|²) n: every centre tension has the sign of C_moy, and C_moy ≤ 0 never gives
a positive pretension. The poles are placed at the centre by design (−ξω0 ± jω0√(1−ξ²), PID also
−ξω0), so 3 holds for every ω0 > 0, ξ > 0 up to round-off. The check still computes all four from
the model: it is what the plant refuses on, whatever the parameter ranges let through.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .closed_loop import ClosedLoop
from .controllers import ControllerKind
from .errors import EquilibriumNotFoundError, ModelError
from .parameters import CDPRParams

#: the position of the centre equilibrium may differ from (0, 0) by this fraction of the winders' scale
CENTRE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class DesignPointCheck:
    """The outcome of :func:`check_design_point`: ``reason`` is '' when the design point is usable, else
    one line saying what fails, with the values involved."""

    reason: str
    equilibrium: np.ndarray | None = field(default=None, repr=False)
    eigenvalues: np.ndarray | None = field(default=None, repr=False)
    tensions: np.ndarray | None = field(default=None, repr=False)

    @property
    def usable(self) -> bool:
        return not self.reason


def check_design_point(params: CDPRParams, kind: ControllerKind | str, omega0: float, *,
                       names: Mapping[str, str] | None = None) -> DesignPointCheck:
    """Check the four conditions of the module doc at q_r = 0 (stops at the first that fails).

    ``names`` maps the model's field names (``c_moy``, ``xi``, ``omega0`` ...) to the names the reason
    should use for them (a node's parameter names); by default the field names.
    """
    name = dict(names or {}).get
    try:
        closed_loop = ClosedLoop(params, kind, omega0)
    except (ModelError, ValueError, ArithmeticError) as error:   # LinAlgError is a ValueError
        return DesignPointCheck(f"the controller cannot be synthesised: {_one_line(error)}")
    gains = closed_loop.design.gains
    if not all(np.all(np.isfinite(g)) for g in gains if isinstance(g, np.ndarray)):
        return DesignPointCheck(f"the controller gains are not finite ({closed_loop.kind.value}, "
                                f"{name('omega0', 'omega0')} {omega0:g} rad/s)")
    q_ref = np.zeros(2)
    try:
        x = closed_loop.solve_equilibrium(q_ref)
    except EquilibriumNotFoundError as error:
        return DesignPointCheck(f"no equilibrium at the centre: {_one_line(error)}")
    scale = float(np.max(np.hypot(*params.winders_array.T)))
    if float(np.hypot(x[0], x[1])) > CENTRE_TOLERANCE * scale:
        return DesignPointCheck(f"the equilibrium for the centre reference is at ({x[0]:.3g}, {x[1]:.3g}) m, "
                                f"not at the centre", equilibrium=x)
    eigenvalues = np.linalg.eigvals(closed_loop.jacobian_state(x, q_ref))
    worst = eigenvalues[int(np.argmax(eigenvalues.real))]
    if not worst.real < 0.0:
        return DesignPointCheck(
            f"the centre equilibrium is not asymptotically stable: eigenvalue {worst.real:+.3g}"
            f"{worst.imag:+.3g}j has Re >= 0 ({closed_loop.kind.value}, {name('omega0', 'omega0')} {omega0:g} rad/s, "
            f"{name('xi', 'xi')} {params.xi:g})", equilibrium=x, eigenvalues=eigenvalues)
    tensions = closed_loop.cable_tensions(x, q_ref)
    slack = [k for k in range(len(tensions)) if not tensions[k] > 0.0]
    if slack:
        # every slack cable is named: equal tensions (the paper's triangle) differ only by round-off
        which = (f"cable {slack[0] + 1} tension" if len(slack) == 1 else
                 f"cables {', '.join(str(k + 1) for k in slack)} tensions")
        values = ", ".join(f"{tensions[k]:.3g}" for k in slack)
        return DesignPointCheck(
            f"{which} at the centre {values} N ({name('c_moy', 'c_moy')} {params.c_moy:g} N m gives no positive "
            f"pretension: the centre tensions have the sign of {name('c_moy', 'c_moy')})",
            equilibrium=x, eigenvalues=eigenvalues, tensions=tensions)
    return DesignPointCheck("", equilibrium=x, eigenvalues=eigenvalues, tensions=tensions)


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())


__all__ = ["CENTRE_TOLERANCE", "DesignPointCheck", "check_design_point"]
