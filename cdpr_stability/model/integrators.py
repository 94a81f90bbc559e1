"""Fixed-step RK4 plant simulator for a real-time node (cheap, allocation-light, never emits NaN)."""

from __future__ import annotations

import enum

import numpy as np

from .closed_loop import ClosedLoop, rhs_raw

#: Default radius around a winder [m] below which the platform is considered to have reached it.
DEFAULT_WINDER_RADIUS = 0.02


class IntegratorStatus(str, enum.Enum):
    """Why the integrator is (or stopped) integrating. Anything but OK freezes the state."""

    OK = "ok"
    WINDER_REACHED = "winder_reached"
    LEFT_WORKSPACE = "left_workspace"
    NON_FINITE = "non_finite"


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
        n = closed_loop.n_states
        self._x = np.zeros(n)
        self._tmp = np.empty(n)
        self._k = np.empty((4, n))
        self._q_ref = np.zeros(2)
        self._args = (closed_loop.design.gains, *closed_loop._phys, closed_loop.winders)
        w = closed_loop.winders
        # Edge k: inward unit normal n_k and offset o_k, distance = n_k·q − o_k (precomputed: cheap check).
        normals, offsets = [], []
        for k in range(3):
            a, b, c = w[k], w[(k + 1) % 3], w[(k + 2) % 3]
            e = c - b
            nrm = np.array([-e[1], e[0]]) / np.hypot(e[0], e[1])
            if np.dot(a - b, nrm) < 0:
                nrm = -nrm
            normals.append(nrm)
            offsets.append(np.dot(nrm, b))
        self._normals = np.array(normals)
        self._offsets = np.array(offsets)
        self.time = 0.0
        self.status = IntegratorStatus.OK
        self.set_reference(q_ref)
        self.reset(state0)

    @property
    def state(self) -> np.ndarray:
        """Current state (read-only view; use :meth:`reset` to change it)."""
        v = self._x.view()
        v.flags.writeable = False
        return v

    @property
    def q_ref(self) -> np.ndarray:
        return self._q_ref.copy()

    def set_reference(self, q_ref) -> None:
        """Change the reference q_r (takes effect at the next step)."""
        self._q_ref[:] = np.asarray(q_ref, dtype=float)

    def reset(self, state: np.ndarray | None = None, time: float = 0.0) -> None:
        """Set the state (default: centre at rest) and time, and clear the status."""
        if state is None:
            self._x[:] = 0.0
        else:
            self._x[:] = np.asarray(state, dtype=float)
        self.time = float(time)
        self.status = IntegratorStatus.OK
        self.status = self._check(self._x)

    def _f(self, x: np.ndarray) -> np.ndarray:
        return rhs_raw(x, self._q_ref, *self._args, self.unilateral_cables)

    def _check(self, x: np.ndarray) -> IntegratorStatus:
        if not np.all(np.isfinite(x)):
            return IntegratorStatus.NON_FINITE
        q = x[0:2]
        diff = q - self._args[-1]
        if np.min(diff[:, 0] ** 2 + diff[:, 1] ** 2) < self.winder_radius**2:
            return IntegratorStatus.WINDER_REACHED
        if np.min(self._normals @ q - self._offsets) < self.workspace_margin:
            return IntegratorStatus.LEFT_WORKSPACE
        return IntegratorStatus.OK

    def step(self, dt: float) -> IntegratorStatus:
        """Advance the state by one RK4 step of ``dt`` [s] in place; returns the status."""
        if self.status is not IntegratorStatus.OK:
            return self.status
        x, k, tmp = self._x, self._k, self._tmp
        with np.errstate(all="ignore"):
            k[0] = self._f(x)
            np.multiply(k[0], 0.5 * dt, out=tmp)
            tmp += x
            k[1] = self._f(tmp)
            np.multiply(k[1], 0.5 * dt, out=tmp)
            tmp += x
            k[2] = self._f(tmp)
            np.multiply(k[2], dt, out=tmp)
            tmp += x
            k[3] = self._f(tmp)
            # tmp = x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
            np.add(k[1], k[2], out=tmp)
            tmp *= 2.0
            tmp += k[0]
            tmp += k[3]
            tmp *= dt / 6.0
            tmp += x
        status = self._check(tmp)
        if status is IntegratorStatus.NON_FINITE:
            self.status = status
            return status
        x[:] = tmp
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
        return self.closed_loop.cable_tensions(self._x, self._q_ref, unilateral=self.unilateral_cables)
