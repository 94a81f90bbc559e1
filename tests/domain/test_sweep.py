"""ω0 sweep: both workers used, input order kept, levels agree with a direct boundary computation."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.domain import compute_stability_boundary, polygon_area
from cdpr_stability.domain import sweep as sweep_mod
from cdpr_stability.model import CDPRParams, ClosedLoop


def test_sweep_two_workers_order_and_values():
    omegas = [0.4, 0.25, 0.3, 0.35]
    seen = []
    out = sweep_mod.sweep_omega0(CDPRParams(), "pid", omegas, max_workers=2,
                                 progress=lambda d, n, r: seen.append((d, n)))
    assert [r["omega0"] for r in out] == omegas
    assert all("error" not in r for r in out)
    assert seen[-1] == (4, 4) and len(seen) == 4
    info = sweep_mod.LAST_SWEEP
    assert info["workers"] == 2 and info["levels"] == 4 and info["wall_s"] > 0
    assert len(info["worker_pids"]) == 2                       # both cores did work
    areas = {r["omega0"]: r["area"] for r in out}
    assert areas[0.25] < areas[0.3] < areas[0.35] < areas[0.4]   # the domain grows with ω0
    b = compute_stability_boundary(ClosedLoop(CDPRParams(), "pid", 0.3), detect_gh=False)
    assert areas[0.3] == pytest.approx(polygon_area(b.q_ref), rel=1e-9)
    assert all(r["elapsed_s"] > 0 and r["curve"] == "hopf" for r in out)


def test_sweep_reports_errors_per_level():
    out = sweep_mod.sweep_omega0(CDPRParams(), "pd", [0.5, -1.0], max_workers=1)
    assert "error" not in out[0] and out[0]["curve"] == "fold"
    assert "omega0" in out[1]["error"]
