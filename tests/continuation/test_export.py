"""Branch exports (results.Branch.to_npz / to_csv) read back (from_npz / from_csv / read_export):
the npz exactly, the CSV to 1e-12 relative (repr floats: in fact exactly), for an equilibrium branch
with H / LP data and a limit-cycle branch (Floquet multipliers, period, PD / LPC data)."""

import csv
import math

import numpy as np
import pytest

from cdpr_stability.continuation import (ContinuationProblem, ContinuationSettings, continue_equilibrium,
                                         continue_limit_cycles)
from cdpr_stability.continuation.results import Branch, read_export
from models import brusselator


@pytest.fixture(scope="module")
def eq_branch():
    pb = ContinuationProblem(brusselator, [1.0, 0.5], [1.0, 0.5], ["a", "b"])
    br = continue_equilibrium(pb, free="b", settings=ContinuationSettings(bounds={"b": (0.0, 3.0)}))
    assert br.special("H")
    return br, pb


@pytest.fixture(scope="module")
def lc_branch(eq_branch):
    br, pb = eq_branch
    st = ContinuationSettings(max_points=12, bounds={"b": (0.0, 2.6)})
    lc = continue_limit_cycles(pb, br.special("H")[0], free="b", settings=st)
    assert lc.kind == "LC" and len(lc) > 5
    return lc


def _same_number(a, b, rel):
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    if isinstance(a, complex) or isinstance(b, complex):
        return _same_number(complex(a).real, complex(b).real, rel) and _same_number(complex(a).imag, complex(b).imag, rel)
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return abs(a - b) <= rel * max(abs(a), abs(b)) if rel else a == b


def _assert_same(b1, b2, rel, point_data=True):
    assert (b1.kind, b1.free, b1.param_names, b1.termination, b1.message, b1.closed) == \
        (b2.kind, b2.free, b2.param_names, b2.termination, b2.message, b2.closed)
    assert len(b1) == len(b2) and len(b1.special_points) == len(b2.special_points)
    for a, b in zip(b1.points, b2.points):
        np.testing.assert_allclose(b.x, a.x, rtol=rel, atol=0)
        np.testing.assert_allclose(b.p, a.p, rtol=rel, atol=0)
        np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, rtol=rel, atol=0)
        assert (a.n_unstable, a.label, a.stable) == (b.n_unstable, b.label, b.stable)
        assert _same_number(a.s, b.s, rel)
        for k, v in a.data.items():
            if isinstance(v, np.ndarray):
                if point_data:
                    np.testing.assert_array_equal(np.asarray(b.data[k]), v)
                else:
                    assert k not in b.data
            else:
                assert _same_number(v, b.data[k], rel), k
    for a, b in zip(b1.special_points, b2.special_points):
        assert (a.kind, a.index, a.message) == (b.kind, b.index, b.message)
        np.testing.assert_allclose(b.x, a.x, rtol=rel, atol=0)
        np.testing.assert_allclose(b.p, a.p, rtol=rel, atol=0)
        np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, rtol=rel, atol=0)
        assert set(a.data) == set(b.data)
        for k, v in a.data.items():
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(np.asarray(b.data[k]), v)
            else:
                assert _same_number(v, b.data[k], rel), k


@pytest.mark.parametrize("which", ["eq", "lc"])
def test_npz_export_reads_back_exactly(which, eq_branch, lc_branch, tmp_path):
    br = eq_branch[0] if which == "eq" else lc_branch
    path = tmp_path / "b.npz"
    br.to_npz(path)
    for back in (Branch.from_npz(path), read_export(path)):
        _assert_same(br, back, 0.0)
    with np.load(path) as z:                      # the arrays a numpy user reads directly
        np.testing.assert_array_equal(z["x"], br.x)
        np.testing.assert_array_equal(z["p"][:, 1], br.param("b"))
        assert list(z["param_names"]) == ["a", "b"]
        assert list(z["stable"]) == [pt.stable for pt in br]
        assert list(z["label"]) == [pt.label or "" for pt in br]
        assert list(z["special_kind"]) == [sp.kind.value for sp in br.special_points]
        assert str(z["eigen_kind"]) == ("multiplier" if which == "lc" else "eigenvalue")


@pytest.mark.parametrize("which", ["eq", "lc"])
def test_csv_export_reads_back_to_1e_12(which, eq_branch, lc_branch, tmp_path):
    br = eq_branch[0] if which == "eq" else lc_branch
    path = tmp_path / "b.csv"
    br.to_csv(path)
    for back in (Branch.from_csv(path), read_export(path)):
        _assert_same(br, back, 1e-12, point_data=False)
        _assert_same(br, back, 0.0, point_data=False)    # repr floats: in fact bit for bit


def test_csv_columns_are_named_for_a_spreadsheet(eq_branch, lc_branch, tmp_path):
    br = eq_branch[0]
    path = tmp_path / "eq.csv"
    br.to_csv(path)
    with open(path, newline="") as fh:
        assert fh.readline().startswith("# cdpr_stability branch {")
        rows = list(csv.reader(fh))
    head = rows[0]
    assert head[:7] == ["index", "s", "label", "n_unstable", "stable", "a", "b"]
    assert head[7:11] == ["x0", "x1", "eigenvalue0_re", "eigenvalue0_im"]
    h = br.special("H")[0]
    row = rows[1 + h.index]
    assert row[2] == "H" and float(row[6]) == h.p[1]
    sp_head = rows[rows.index([]) + 1]
    assert sp_head[:4] == ["kind", "index", "a", "b"] and sp_head[-1] == "data"
    lc_path = tmp_path / "lc.csv"
    lc_branch.to_csv(lc_path)
    with open(lc_path, newline="") as fh:
        fh.readline()
        head = next(csv.reader(fh))
    assert "multiplier0_re" in head and "period" in head and "amplitude" in head
