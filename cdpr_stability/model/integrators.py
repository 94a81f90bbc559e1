"""Fixed-step RK4 plant simulator for a real-time node (cheap, allocation-free, never emits NaN)."""

from __future__ import annotations

import enum

import numpy as np

from math import isfinite

from .closed_loop import ClosedLoop

#: Default radius around a winder [m] below which the platform is considered to have reached it.
DEFAULT_WINDER_RADIUS = 0.02


class IntegratorStatus(str, enum.Enum):
    """Why the integrator is (or stopped) integrating. Anything but OK freezes the state."""

    OK = "ok"
    WINDER_REACHED = "winder_reached"
    LEFT_WORKSPACE = "left_workspace"
    NON_FINITE = "non_finite"


# the members as module constants: the checks of every step compare with them (an Enum attribute lookup
# costs as much as a multiply-add of the field)
_OK, _NON_FINITE = IntegratorStatus.OK, IntegratorStatus.NON_FINITE
_WINDER_REACHED, _LEFT_WORKSPACE = IntegratorStatus.WINDER_REACHED, IntegratorStatus.LEFT_WORKSPACE


class FixedStepIntegrator:
    """Classic RK4 on the closed loop:  x_{n+1} = x_n + dt/6 (k1 + 2k2 + 2k3 + k4).

    ``unilateral_cables``: the plant applies max(Γ_k, 0) (a slack cable carries no tension).
    After each step the state is checked; on a winder approach (d_k < ``winder_radius``), on leaving
    the triangle (edge distance < ``workspace_margin``) or on a non-finite value, the status changes
    and further ``step`` calls do nothing (a non-finite step is discarded, the last good state kept).
    """

    def __init__(self, closed_loop: ClosedLoop, state0: np.ndarray | None = None, q_ref=(0.0, 0.0), *,
                 unilateral_cables: bool = False, winder_radius: float = DEFAULT_WINDER_RADIUS,
                 workspace_margin: float = 0.0) -> None:
        self.closed_loop = closed_loop
        self.unilateral_cables = bool(unilateral_cables)
        self.winder_radius = float(winder_radius)
        self.workspace_margin = float(workspace_margin)
        self._n = closed_loop.n_states
        w = closed_loop.winders
        self._winders = tuple(tuple(map(float, p)) for p in w)
        # Edge k: inward unit normal n_k and offset o_k, distance = n_k·q − o_k (precomputed: cheap check).
        edges = []
        for k in range(3):
            a, b, c = w[k], w[(k + 1) % 3], w[(k + 2) % 3]
            e = c - b
            nrm = np.array([-e[1], e[0]]) / np.hypot(e[0], e[1])
            if np.dot(a - b, nrm) < 0:
                nrm = -nrm
            edges.append((float(nrm[0]), float(nrm[1]), float(np.dot(nrm, b))))
        self._edges = tuple(edges)
        self._s = (0.0,) * 6
        self.time = 0.0
        self.status = IntegratorStatus.OK
        self.set_reference(q_ref)
        self.reset(state0)

    @property
    def state(self) -> np.ndarray:
        """Current state (a read-only copy; use :meth:`reset` to change it)."""
        v = np.array(self._s[: self._n])
        v.flags.writeable = False
        return v

    @property
    def q_ref(self) -> np.ndarray:
        return np.array(self._q_ref)

    def set_reference(self, q_ref) -> None:
        """Change the reference q_r (takes effect at the next step)."""
        q = np.asarray(q_ref, dtype=float)
        self._q_ref = (float(q[0]), float(q[1]))
        # the model's float field for this reference (unrolled, constants bound: see .equations)
        self._f = self.closed_loop.equations.plant_field(self._q_ref, self.unilateral_cables)

    def reset(self, state: np.ndarray | None = None, time: float = 0.0) -> None:
        """Set the state (default: centre at rest) and time, and clear the status."""
        values = [0.0] * 6
        if state is not None:
            values[: self._n] = [float(v) for v in np.asarray(state, dtype=float)[: self._n]]
        self._s = tuple(values)
        self.time = float(time)
        self.status = self._check(self._s)

    def _check(self, s: tuple) -> IntegratorStatus:
        if not all(map(isfinite, s)):
            return _NON_FINITE
        x, y = s[0], s[1]
        r2 = self.winder_radius * self.winder_radius
        for ax, ay in self._winders:
            dx, dy = x - ax, y - ay
            if dx * dx + dy * dy < r2:
                return _WINDER_REACHED
        margin = self.workspace_margin
        for nx, ny, offset in self._edges:
            if nx * x + ny * y - offset < margin:
                return _LEFT_WORKSPACE
        return _OK

    def _rk4(self, s: tuple, h: float) -> tuple:
        """x_{n+1} = x_n + h/6 (k1 + 2k2 + 2k3 + k4), on a 6-tuple of floats."""
        f = self._f
        x0, x1, x2, x3, x4, x5 = s
        h2 = 0.5 * h
        a0, a1, a2, a3, a4, a5 = f(x0, x1, x2, x3, x4, x5)
        b0, b1, b2, b3, b4, b5 = f(x0 + h2 * a0, x1 + h2 * a1, x2 + h2 * a2, x3 + h2 * a3, x4 + h2 * a4, x5 + h2 * a5)
        c0, c1, c2, c3, c4, c5 = f(x0 + h2 * b0, x1 + h2 * b1, x2 + h2 * b2, x3 + h2 * b3, x4 + h2 * b4, x5 + h2 * b5)
        d0, d1, d2, d3, d4, d5 = f(x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4, x5 + h * c5)
        h6 = h / 6.0
        return (x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0), x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1),
                x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2), x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3),
                x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4), x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5))

    def step(self, dt: float) -> IntegratorStatus:
        """Advance the state by one RK4 step of ``dt`` [s]; returns the status."""
        if self.status is not _OK:
            return self.status
        try:
            candidate = self._rk4(self._s, dt)
        except (ZeroDivisionError, OverflowError):  # a cable length of exactly 0, or a blow-up
            self.status = _NON_FINITE
            return self.status
        status = self._check(candidate)
        if status is _NON_FINITE:
            self.status = status
            return status
        self._s = candidate
        self.time += dt
        self.status = status
        return status

    def advance(self, duration: float, dt: float) -> IntegratorStatus:
        """Take ceil(duration/dt) steps of equal size ≤ dt (stops early on a non-OK status)."""
        n = max(1, int(np.ceil(duration / dt - 1e-12)))
        h = duration / n
        for _ in range(n):
            if self.step(h) is not IntegratorStatus.OK:
                break
        return self.status

    def tensions(self) -> np.ndarray:
        """Cable tensions [N] at the current state as the plant sees them (clipped if unilateral)."""
        return self.closed_loop.cable_tensions(self.state, np.array(self._q_ref), unilateral=self.unilateral_cables)
