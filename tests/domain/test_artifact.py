"""Cached artefact with a persisted margin index: a cache hit restores the index from the file (no cell build),
the restored index answers exactly like a freshly built one and like a brute force over the polyline, and
an old-format, tampered, mismatched or unreadable entry falls back to rebuilding (logged) and is rewritten."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from cdpr_stability.domain import MarginIndex, StabilityDomain, load_or_compute
from cdpr_stability.domain.artifact import _INDEX_KEY
from cdpr_stability.domain.margin import IndexStateError, _digest
from test_margin import brute, hard_points

CASES = {"pid": 0.5, "pd": 0.8}    # as tests/domain/conftest.py: the domains fixture is their fresh compute
LOGGER = "cdpr_stability.domain.artifact"


def _no_cell_build(monkeypatch) -> None:
    def fail(self):
        raise AssertionError("the margin index was rebuilt instead of restored")
    monkeypatch.setattr(MarginIndex, "_build_cells", fail)


def _cached(domains, kind, cache_dir):
    """Put the session's fresh domain in a cache folder, as load_or_compute names it."""
    cache_dir.mkdir(exist_ok=True)
    return domains[kind].save(cache_dir / f"{domains[kind].domain_id}.npz")


def _rewrite(path, drop=(), **replace_arrays) -> None:
    """Rewrite an npz entry with some arrays replaced or dropped (a hand-made old or tampered file)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k not in drop}
    arrays.update(replace_arrays)
    np.savez(path, **arrays)


def _same_answers(a, b, Q) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a.margin(Q), b.margin(Q)))


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_cache_hit_restores_the_index_identical_to_a_fresh_build_and_exact(params, domains, kind, tmp_path,
                                                                         monkeypatch, caplog, computations):
    fresh = domains[kind]
    _cached(domains, kind, tmp_path)
    n0 = len(computations)
    _no_cell_build(monkeypatch)
    with caplog.at_level(logging.INFO, logger=LOGGER):
        loaded = load_or_compute(params, kind, CASES[kind], cache_dir=tmp_path)
    assert len(computations) == n0 and loaded.index_origin == "loaded" and not caplog.records
    assert loaded.domain_id == fresh.domain_id
    # the restored structure is the fresh one, array for array
    for name, array in fresh.index.state().items():
        assert np.array_equal(loaded.index.state()[name], array), name
    V, K = loaded.vertices, loaded.kinds
    for name, Q in hard_points(V, np.random.default_rng(11)).items():
        sd, kd, near = loaded.margin(Q)
        fsd, fkd, fnear = fresh.margin(Q)
        assert np.array_equal(sd, fsd) and np.array_equal(kd, fkd) and np.array_equal(near, fnear), name
        # independent reference: the brute-force distance to the polyline (and its side)
        bsd, _, _ = brute(V, K, Q)
        assert np.max(np.abs(sd - bsd)) < 1e-9, name
        for i in range(0, len(Q), max(1, len(Q) // 100)):   # scalar path of the restored index
            s1, k1, n1 = loaded.margin(Q[i])
            assert s1[0] == sd[i] and k1[0] == kd[i] and np.array_equal(n1[0], near[i])
    assert loaded.classify(np.array([0.0, 0.0])) == (True, "inside")


def test_old_format_entry_keeps_its_domain_rebuilds_the_index_logs_and_is_upgraded(params, domains, tmp_path,
                                                                                  caplog, computations):
    path = _cached(domains, "pid", tmp_path)
    with np.load(path) as z:
        index_keys = [k for k in z.files if k.startswith(_INDEX_KEY)]
    assert index_keys
    _rewrite(path, drop=index_keys)   # what an entry written before the index was persisted holds
    n0 = len(computations)
    with caplog.at_level(logging.INFO, logger=LOGGER):
        dom = load_or_compute(params, "pid", 0.5, cache_dir=tmp_path)
    assert len(computations) == n0                       # the domain itself is still read from the file
    assert dom.index_origin.startswith("rebuilt") and "older cache format" in dom.index_origin
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "no margin index" in warnings[0].getMessage()
    assert "rebuilt the margin index" in warnings[0].getMessage() and str(path) in warnings[0].getMessage()
    Q = np.random.default_rng(12).uniform(-0.3, 0.3, (2000, 2))
    assert _same_answers(dom, domains["pid"], Q)
    # the entry was rewritten with its index: the next load is a plain read, silent
    caplog.clear()
    with caplog.at_level(logging.INFO, logger=LOGGER):
        again = load_or_compute(params, "pid", 0.5, cache_dir=tmp_path)
    assert again.index_origin == "loaded" and not caplog.records


@pytest.mark.parametrize("damage", ["tampered", "other polyline", "other format", "inconsistent", "wrong but sealed"])
def test_unusable_stored_index_is_rebuilt_with_a_clear_message(params, domains, tmp_path, damage, caplog, computations):
    path = _cached(domains, "pd", tmp_path)
    with np.load(path) as z:
        state = {k[len(_INDEX_KEY):]: z[k] for k in z.files if k.startswith(_INDEX_KEY)}
    cand = state["cand"].copy()
    if damage == "tampered":            # a candidate changed, the seal not updated
        cand[len(cand) // 2] = (cand[len(cand) // 2] + 1) % len(domains["pd"].r)
        new, expected = {"cand": cand}, "digest mismatch"
    elif damage == "other polyline":    # a valid index, but of the PID domain
        new, expected = domains["pid"].index.state(), "fingerprint mismatch"
    elif damage == "other format":
        new, expected = {"format": np.array(999)}, "format 999"
    else:
        if damage == "inconsistent":    # resealed by hand, but a candidate leaves the polyline
            cand[0] = 10**6
            expected = "candidate segment out of range"
        else:                           # resealed, structurally valid, but wrong candidates: only a check can tell
            cand[:] = 0
            expected = "spot check"
        arrays = {k: state[k] for k in ("lcnt", "bp_r", "bp_leaf", "bin_off")} | {"cand": cand}
        new = {"cand": cand, "digest": np.array(_digest(arrays))}
    _rewrite(path, **{_INDEX_KEY + k: v for k, v in new.items()})
    n0 = len(computations)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        dom = load_or_compute(params, "pd", 0.8, cache_dir=tmp_path)
    assert len(computations) == n0 and dom.index_origin.startswith("rebuilt")
    (record,) = caplog.records
    assert expected in record.getMessage() and "rebuilt the margin index" in record.getMessage()
    Q = np.vstack([domains["pd"].vertices * 1.001, np.random.default_rng(13).uniform(-0.3, 0.3, (2000, 2))])
    assert _same_answers(dom, domains["pd"], Q)
    assert StabilityDomain.load(path).index_origin == "loaded"      # rewritten


def test_from_state_refuses_what_it_cannot_trust(domains):
    d = domains["pid"]
    state = d.index.state()
    with pytest.raises(IndexStateError, match="lacks"):
        MarginIndex.from_state(d.vertices, d.kinds, {k: v for k, v in state.items() if k != "bp_r"})
    moved = d.vertices.copy()
    moved[3, 0] += 1e-12        # the slightest change of the polyline invalidates the stored index
    with pytest.raises(IndexStateError, match="fingerprint"):
        MarginIndex.from_state(moved, d.kinds, state)
    kinds = d.kinds.copy()
    kinds[0] = (kinds[0] + 1) % 6
    with pytest.raises(IndexStateError, match="fingerprint"):
        MarginIndex.from_state(d.vertices, kinds, state)
    restored = MarginIndex.from_state(d.vertices, d.kinds, state)
    Q = np.random.default_rng(14).uniform(-0.3, 0.3, (3000, 2))
    assert all(np.array_equal(a, b) for a, b in zip(restored.query(Q), d.index.query(Q)))


@pytest.mark.parametrize("damage", ["truncated", "garbage", "other domain"])
def test_unreadable_entry_is_recomputed_with_a_clear_message(params, domains, tmp_path, damage, caplog, computations):
    path = _cached(domains, "pid", tmp_path)
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "garbage":
        path.write_bytes(b"not an npz file")
    else:
        domains["pd"].save(path)
    n0 = len(computations)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        dom = load_or_compute(params, "pid", 0.5, cache_dir=tmp_path)
    assert len(computations) == n0 + 1 and dom.domain_id == domains["pid"].domain_id
    (record,) = caplog.records
    expected = "holds domain" if damage == "other domain" else "unreadable"
    assert "failed verification" in record.getMessage() and expected in record.getMessage()
    assert "recomputing the domain" in record.getMessage() and dom.origin.startswith("recomputed: cache entry")
    again = StabilityDomain.load(path)
    assert again.domain_id == dom.domain_id and again.index_origin == "loaded"
