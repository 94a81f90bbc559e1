"""ω0 sweep: stability boundaries for a list of ω0, on ``max_workers`` worker processes (default 2: both
cores of the target machine).

Each level is one :func:`.boundary.compute_stability_boundary` (the closed fold / Hopf curve in the
(x_r, y_r) plane); the levels are independent, so they are spread over the processes (one task per
level, results returned in input order).  Every result carries ``elapsed_s`` (its own compute time) and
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

from ..model import CDPRParams, ClosedLoop
from .boundary import compute_stability_boundary

#: The last sweep's wall time and worker count (for reporting): {"wall_s", "levels", "workers", "cpu_s"}.
LAST_SWEEP: dict = {}


def _one(args) -> dict:
    params_dict, kind, omega0 = args
    t0 = time.perf_counter()
    base = {"omega0": omega0, "worker": os.getpid()}
    try:
        cl = ClosedLoop(CDPRParams.from_dict(params_dict), kind, omega0)
        b = compute_stability_boundary(cl, detect_gh=False)
    except Exception as exc:     # report per ω0, do not lose the whole sweep
        return dict(base, error=f"{type(exc).__name__}: {exc}", elapsed_s=time.perf_counter() - t0)
    from .usable import polygon_area
    return dict(base, curve=b.curve_kind, closed=b.closed, star_shaped=b.star_shaped, q_ref=b.q_ref, q_eq=b.q_eq,
                kinds=b.kinds, area=polygon_area(b.q_ref), codim2=[c.to_dict() for c in b.codim2],
                elapsed_s=time.perf_counter() - t0)


def sweep_omega0(params: CDPRParams, kind: str, omegas: Sequence[float], *, max_workers: int = 2,
                 progress: Callable[[int, int, dict], None] | None = None) -> list[dict]:
    """Boundary of S for each ω0 (ProcessPoolExecutor, ``max_workers`` cores), in the order of ``omegas``.

    ``progress(done, total, result)`` is called in the parent as each level finishes."""
    kind = str(getattr(kind, "value", kind))
    jobs = [(params.to_dict(), kind, float(w)) for w in omegas]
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
    return out  # type: ignore[return-value]
