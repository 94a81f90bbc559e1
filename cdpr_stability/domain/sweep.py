"""ω0 sweep: stability boundaries and usable domains for a list of ω0, on ``max_workers`` worker processes
(default 2: both cores of the target machine).

Each level is a domain by the same two paths as :func:`.artifact.compute_domain` (without its certification
and rejection radii): where the stability boundary is one closed star-shaped curve in the triangle,
:func:`.boundary.compute_stability_boundary` (the fold / Hopf curve in the (x_r, y_r) plane) clipped to the
usable domain U = S ∩ T ∩ W by :func:`.usable.compute_usable` (path ``traced``); otherwise (stability kept up
to the workspace's limit, a curve leaving the triangle or running into a winder, the engine failing) the
ray-built domain :func:`.radial.compute_ray_domain` (path ``rays``).  The curve is traced first; the
precheck's march (:func:`.radial.stability_reaches_workspace`) runs only where the curve cannot answer
it (:func:`curve_inside_workspace`), and the usable clipping needs no march where no tension floor is set
and the curve's equilibria are well inside the triangle (:func:`.usable.clipping_impossible`): a traced
level costs its trace (~0.07 s), as before the usable domains.  Every level lists the kinds of its usable
boundary in angular order (fold / Hopf / branch point / tension / workspace); the isoline ``q_ref`` is the
stability boundary (traced path) or the part of it the rays verified, capped at r* (rays path).  The
levels are independent, so they are spread over the processes (one task per level, results returned in
input order).  Every result carries ``elapsed_s`` (its own compute time) and
``worker`` (the process id), and :func:`sweep_omega0` can report progress through a callback; the
(ω0, r) continuation along fixed directions is in :mod:`.omega_continuation`.

The process pool costs ~20 ms (fork): one task per level keeps both workers busy to the end.  Timings, and
how they came down commit by commit: ``bench/RESULTS.md`` ("The ω0 sweep over the commits").
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Sequence

import numpy as np

from ..continuation import ContinuationError
from ..model import CDPRParams, ClosedLoop
from ..model.geometry import edge_distances
from .boundary import BoundaryError, StabilityBoundary, compute_stability_boundary
from .certify import connected_equilibria
from .kinds import BoundaryKind, ray_direction
from .radial import compute_ray_domain, stability_reaches_workspace, workspace_contact
from .usable import NonStarShapedDomainError, compute_usable, polygon_area

#: θ grid and march step of each level's usable domain: the domain artefact's march step, a third of its
#: θ grid (for the level's kinds and the figure; the corners where the kind switches are solved or
#: bisected all the same)
N_THETA = 240
DR = 0.004

#: The last sweep's wall time and worker count (for reporting): {"wall_s", "levels", "workers", "cpu_s"}.
LAST_SWEEP: dict = {}


def kinds_in_order(kinds) -> list[str]:
    """The distinct kinds of a closed boundary's vertices in angular order, from the first change of kind
    (a boundary of one kind: that kind), as lower-case names."""
    k = np.asarray(kinds, dtype=int)
    if not k.size:
        return []
    start = int(np.flatnonzero(k != np.roll(k, 1))[0]) if np.any(k != k[0]) else 0
    seq = np.roll(k, -start)
    names = [BoundaryKind(int(v)).name.lower() for v in seq[np.r_[True, seq[1:] != seq[:-1]]]]
    return list(dict.fromkeys(names))


def curve_inside_workspace(cl: ClosedLoop, b: StabilityBoundary) -> bool:
    """Whether the traced curve answers :func:`.radial.stability_reaches_workspace` (None) by itself: every
    vertex's reference strictly inside the triangle, every vertex's equilibrium off the edges by more than
    the march's edge tolerance and off the winders by more than its band (:func:`.radial.workspace_contact`).
    Traced from the first loss of stability on a ray (the ray oracle), the closed curve is where each ray
    loses it; inside the triangle, and with its equilibria where the march would not call the loss the
    workspace's, no ray stays stable up to the workspace's limit.  False: the march decides (it is run)."""
    on_edge, at_winder = workspace_contact(cl, b.q_eq)
    return bool(np.min(edge_distances(b.q_ref, cl.winders)) > 0 and not np.any(on_edge | at_winder))


def _rays_reason(cl: ClosedLoop, why: Exception) -> Exception:
    """Why a level takes the rays path: the stability reaching the workspace when it does (the precheck's
    finding comes first, as in :func:`.artifact.compute_domain`), else ``why`` (the trace's failure)."""
    reaches = stability_reaches_workspace(cl)
    return BoundaryError(reaches) if reaches is not None else why


def _rays_level(cl: ClosedLoop, gamma_min: float, why: Exception) -> dict:
    rd = compute_ray_domain(cl, n_theta=N_THETA, gamma_min=gamma_min, dr=DR)
    e = ray_direction(rd.theta)
    q_stable = rd.r_stable_cap[:, None] * e
    X, _ok = connected_equilibria(cl, q_stable * (1 - 1e-9), n_steps=12)
    usable = rd.r[:, None] * e
    return dict(path="rays", rays_because=f"{type(why).__name__}: {why}", curve="rays", closed=True,
                star_shaped=True, q_ref=q_stable, q_eq=X[:, 0:2].copy(), kinds=rd.stable_kinds.copy(),
                area=polygon_area(q_stable), usable_q_ref=usable, usable_kinds=rd.kinds.copy(),
                usable_area=polygon_area(usable), codim2=[])


def _level_domain(cl: ClosedLoop, gamma_min: float) -> dict:
    """One level's stability isoline and usable boundary (module docstring: the traced or the rays path).

    The curve is traced first (~0.1 s); the precheck's march (:func:`.radial.stability_reaches_workspace`)
    runs only where the curve does not answer it (:func:`curve_inside_workspace`) or the level goes to the
    rays anyway (for its reason), so the path and the reason are those of precheck-then-trace."""
    try:
        b = compute_stability_boundary(cl, detect_gh=False)
    except (BoundaryError, ContinuationError) as why:
        return _rays_level(cl, gamma_min, _rays_reason(cl, why))
    if not b.star_shaped:
        why = NonStarShapedDomainError("the stability boundary is not star-shaped about the centre")
        return _rays_level(cl, gamma_min, _rays_reason(cl, why))
    if not curve_inside_workspace(cl, b):
        reaches = stability_reaches_workspace(cl)
        if reaches is not None:
            return _rays_level(cl, gamma_min, BoundaryError(reaches))
    u, _scan = compute_usable(cl, b, n_theta=N_THETA, gamma_min=gamma_min, dr=DR)
    return dict(path="traced", curve=b.curve_kind, closed=b.closed, star_shaped=b.star_shaped, q_ref=b.q_ref,
                q_eq=b.q_eq, kinds=b.kinds, area=polygon_area(b.q_ref), usable_q_ref=u.vertices,
                usable_kinds=u.kinds.copy(), usable_area=polygon_area(u.vertices),
                codim2=[c.to_dict() for c in b.codim2])


def _one(args) -> dict:
    params_dict, kind, omega0, *rest = args
    min_tension = float(rest[0]) if rest else 0.0
    t0 = time.perf_counter()
    base = {"omega0": omega0, "worker": os.getpid()}
    try:
        params = CDPRParams.from_dict(params_dict)
        level = _level_domain(ClosedLoop(params, kind, omega0), min_tension * params.radius)
    except Exception as exc:     # report per ω0, do not lose the whole sweep
        return dict(base, error=f"{type(exc).__name__}: {exc}", elapsed_s=time.perf_counter() - t0)
    counts = {BoundaryKind(int(k)).name.lower(): int(n)
              for k, n in zip(*np.unique(level["usable_kinds"], return_counts=True))}
    return dict(base, **level, boundary_kinds=kinds_in_order(level["usable_kinds"]), kind_counts=counts,
                elapsed_s=time.perf_counter() - t0)


def mark_kind_changes(levels: list[dict]) -> list[dict]:
    """Each level's ``kind_change``: the boundary kinds it gains and loses against the previous level
    without an error (None at the first level, and where the kinds are the same)."""
    prev = None
    for lv in levels:
        lv["kind_change"] = None
        if "error" in lv:
            continue
        now = lv["boundary_kinds"]
        if prev is not None and set(now) != set(prev):
            lv["kind_change"] = {"gained": [k for k in now if k not in prev],
                                 "lost": [k for k in prev if k not in now]}
        prev = now
    return levels


def sweep_omega0(params: CDPRParams, kind: str, omegas: Sequence[float], *, max_workers: int = 2,
                 progress: Callable[[int, int, dict], None] | None = None, min_tension: float = 0.0) -> list[dict]:
    """The stability isoline and the usable domain (floor ``min_tension`` [N]) for each ω0
    (ProcessPoolExecutor, ``max_workers`` cores), in the order of ``omegas``, each level's change of
    boundary kinds marked (:func:`mark_kind_changes`).

    ``progress(done, total, result)`` is called in the parent as each level finishes."""
    kind = str(getattr(kind, "value", kind))
    jobs = [(params.to_dict(), kind, float(w), float(min_tension)) for w in omegas]
    t0 = time.perf_counter()
    out: list[dict | None] = [None] * len(jobs)
    workers = max(1, min(int(max_workers), len(jobs) or 1))
    if workers == 1:
        for i, job in enumerate(jobs):
            out[i] = _one(job)
            if progress:
                progress(i + 1, len(jobs), out[i])
    else:
        # the most expensive levels (largest domains: highest ω0) first, so both workers stay busy to the end
        order = sorted(range(len(jobs)), key=lambda i: -jobs[i][2])
        with ProcessPoolExecutor(max_workers=workers) as ex:
            futures = {ex.submit(_one, jobs[i]): i for i in order}
            for done, fut in enumerate(as_completed(futures), start=1):
                i = futures[fut]
                out[i] = fut.result()
                if progress:
                    progress(done, len(jobs), out[i])
    wall = time.perf_counter() - t0
    LAST_SWEEP.clear()
    LAST_SWEEP.update(wall_s=wall, levels=len(jobs), workers=workers,
                      cpu_s=float(np.sum([r.get("elapsed_s", 0.0) for r in out])),
                      worker_pids=sorted({r["worker"] for r in out}))
    return mark_kind_changes(out)  # type: ignore[arg-type]
