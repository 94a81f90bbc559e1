"""ω0 sweep: stability boundaries for a list of ω0 (two worker processes).

Only the boundary sweep is implemented; the (ω0, r) two-parameter continuation along fixed directions
(to confirm/refute the paper's HH (PID) and CP (PD) at the lowest ω0) is NOT implemented yet.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Sequence

import numpy as np

from ..model import CDPRParams, ClosedLoop
from .boundary import compute_stability_boundary


def _one(args) -> dict:
    params_dict, kind, omega0 = args
    cl = ClosedLoop(CDPRParams.from_dict(params_dict), kind, omega0)
    try:
        b = compute_stability_boundary(cl, detect_gh=False)
    except Exception as exc:     # report per ω0, do not lose the whole sweep
        return {"omega0": omega0, "error": f"{type(exc).__name__}: {exc}"}
    from .usable import polygon_area
    return {"omega0": omega0, "curve": b.curve_kind, "closed": b.closed, "star_shaped": b.star_shaped,
            "q_ref": b.q_ref, "q_eq": b.q_eq, "kinds": b.kinds, "area": polygon_area(b.q_ref),
            "codim2": [c.to_dict() for c in b.codim2]}


def sweep_omega0(params: CDPRParams, kind: str, omegas: Sequence[float], *, max_workers: int = 2) -> list[dict]:
    """Boundary of S for each ω0 (ProcessPoolExecutor, ``max_workers`` cores)."""
    jobs = [(params.to_dict(), kind, float(w)) for w in omegas]
    with ProcessPoolExecutor(max_workers=max_workers) as ex:
        return list(ex.map(_one, jobs))
