"""The slow continuation reference of the rejection reasons (what ``StabilityDomain.classify`` did per
request, 60-500 ms, until the reasons were precomputed): the tests compare the two."""

from __future__ import annotations

import numpy as np

from cdpr_stability.domain._batch import batch_newton
from cdpr_stability.domain.margin import OUTSIDE_WORKSPACE, TENSION_INFEASIBLE, outside_stable
from cdpr_stability.model.geometry import edge_distances


def classify_outside_batch(cl, Q: np.ndarray, gamma_min: float, stable_kinds, *, dr: float = 0.004) -> list[str]:
    """The reasons of :class:`~cdpr_stability.domain.margin.RejectionReasons` by continuation, batched over the
    references Q (M, 2).

    For each q the equilibrium connected to the centre is followed along the ray of q up to |q| (batched
    Newton, steps dr, clipped Newton steps 5 dr; a step that fails or jumps by more than 20 dr loses the
    branch).  outside_workspace: its position leaves the winder triangle on the way (or the branch is lost
    before |q| and q itself is outside the triangle); tension_infeasible: some Γ_k < Γ_min on the way;
    otherwise outside_stable:<stable_kinds[m]>.  Every row is independent (row m gives exactly what a
    one-row call gives)."""
    Q = np.asarray(Q, dtype=float).reshape(-1, 2)
    M = len(Q)
    r_q = np.hypot(Q[:, 0], Q[:, 1])
    E = np.where(r_q[:, None] > 0, Q / np.where(r_q > 0, r_q, 1.0)[:, None], np.array([1.0, 0.0]))
    X, r = np.zeros((M, cl.n_states)), np.zeros(M)
    tension_bad, lost, workspace = (np.zeros(M, dtype=bool) for _ in range(3))
    active = r < r_q
    while active.any():
        i = np.flatnonzero(active)
        r_new = np.minimum(r[i] + dr, r_q[i])
        Xn, ok = batch_newton(cl, X[i], r_new[:, None] * E[i], max_step=5 * dr)
        ok &= ~(np.hypot(Xn[:, 0] - X[i, 0], Xn[:, 1] - X[i, 1]) > 20 * dr)
        lost[i[~ok]] = True
        active[i[~ok]] = False
        i, Xn, r_new = i[ok], Xn[ok], r_new[ok]
        X[i], r[i] = Xn, r_new
        out = np.min(edge_distances(Xn[:, :2], cl.winders), axis=1) <= 0.0
        workspace[i[out]] = True
        active[i[out]] = False
        i, Xn, r_new = i[~out], Xn[~out], r_new[~out]
        tension_bad[i[np.min(cl.winding_torques(Xn, r_new[:, None] * E[i]), axis=1) < gamma_min]] = True
        active[i[r_new >= r_q[i]]] = False
    workspace |= lost & (np.min(edge_distances(Q, cl.winders), axis=1) <= 0.0)
    kinds = np.broadcast_to(np.asarray(stable_kinds), (M,)).tolist()
    return [OUTSIDE_WORKSPACE if w else TENSION_INFEASIBLE if t else outside_stable(k)
            for w, t, k in zip(workspace.tolist(), tension_bad.tolist(), kinds)]


def classify_outside(cl, q: np.ndarray, gamma_min: float, stable_kind: int, *, dr: float = 0.004) -> str:
    """:func:`classify_outside_batch` of one reference."""
    return classify_outside_batch(cl, np.asarray(q, dtype=float).reshape(1, 2), gamma_min, [stable_kind], dr=dr)[0]
