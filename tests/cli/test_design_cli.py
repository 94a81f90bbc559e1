"""``cdpr-stability continue``: a design parameter free at a fixed reference, checked against a direct
eigenvalue scan of the model (Newton for the equilibrium at each value, its eigenvalues, a root of the
largest real part): no continuation involved in the reference values."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from cdpr_stability.continuation import read_export
from cdpr_stability.model import CDPRParams, ClosedLoop
from cli_helpers import run, run_json

Q_REF = np.array([0.1, 0.0])


def largest_real_part(controller: str, omega0: float, params: CDPRParams) -> float:
    cl = ClosedLoop(params, controller, omega0)
    x = cl.solve_equilibrium(Q_REF)
    return float(np.max(np.linalg.eigvals(cl.jacobian_state(x, Q_REF)).real))


def scanned_crossing(g, lo: float, hi: float, n: int = 40) -> float:
    """The value where g changes sign on a grid of [lo, hi], refined by Brent's method."""
    grid = np.linspace(lo, hi, n)
    signs = np.sign([g(v) for v in grid])
    k = int(np.flatnonzero(np.diff(signs))[0])
    return brentq(g, grid[k], grid[k + 1], xtol=1e-12)


def test_omega0_free_finds_the_hopf_point_of_the_eigenvalue_scan(tmp_path):
    out = run_json("continue", *Q_REF, "--free", "omega0", "--range", "0.1", "2", "--export", tmp_path / "b.npz")
    crossing = scanned_crossing(lambda w: largest_real_part("pid", w, CDPRParams()), 0.2, 0.8)
    hopf = [sp for sp in out["special_points"] if sp["kind"] == "H"]
    assert len(hopf) == 1 and hopf[0]["value"] == pytest.approx(crossing, rel=1e-7)
    assert out["first_loss"] == {"kind": "H", "value": hopf[0]["value"]}
    lo, hi = out["stable_interval"]
    assert lo == hopf[0]["value"] and hi == pytest.approx(2.0)
    assert largest_real_part("pid", 0.5 * (lo + hi), CDPRParams()) < 0 < largest_real_part("pid", 0.9 * lo, CDPRParams())
    branch = read_export(tmp_path / "b.npz")
    assert branch.param("omega0").min() == pytest.approx(0.1) and branch.param("omega0").max() == pytest.approx(2.0)
    assert len(branch.points) == out["n_points"]


@pytest.mark.parametrize("name, field", [("xi", "xi"), ("c_moy", "c_moy")])
def test_other_design_parameters_free_agree_with_the_scan(name, field):
    out = run_json("continue", *Q_REF, "--free", name)
    start = getattr(CDPRParams(), field)
    crossing = scanned_crossing(lambda v: largest_real_part("pid", 0.5, CDPRParams().replace(**{field: v})),
                                0.3 * start, 3.0 * start)
    assert out["first_loss"]["kind"] == "H"
    assert out["first_loss"]["value"] == pytest.approx(crossing, rel=1e-7)


def test_a_two_parameter_curve_passes_through_the_scanned_crossings():
    out = run_json("continue", *Q_REF, "--free", "omega0", "--second", "m", "--range", "0.1", "2")
    curve = out["curve"]
    assert curve["kind"] == "hopf" and curve["free"] == ["omega0", "m"]
    omega0, mass = np.array(curve["values"]["omega0"]), np.array(curve["values"]["m"])
    for m in (0.5, 2.0):
        crossing = scanned_crossing(lambda w: largest_real_part("pid", w, CDPRParams().replace(m=m)), 0.1, 1.5)
        k = int(np.argmin(np.abs(mass - m)))      # the curve's nearest point, then linear between neighbours
        lo, hi = (k - 1, k) if (mass[k] - m) * (mass[k - 1] - m) <= 0 else (k, k + 1)
        w = np.interp(m, *zip(*sorted([(mass[lo], omega0[lo]), (mass[hi], omega0[hi])])))
        assert w == pytest.approx(crossing, rel=2e-3), m


@pytest.mark.parametrize("argv, code, message", [
    (["continue", "0.1", "0", "--range", "2", "1"], 2, "need LO < HI"),
    (["continue", "0.1", "0", "--range", "1", "2"], 2, "outside --range"),
    (["continue", "0.1", "0", "--free", "tension"], 2, "invalid choice"),
    (["continue", "0.2", "0", "--controller", "pd"], 1, "no equilibrium at q_r"),
])
def test_bad_input_is_one_line(argv, code, message):
    proc = run(*argv, timeout=60)
    assert proc.returncode == code and message in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
