"""The cache keeps at most max_entries entries (least recently used evicted, a hit refreshes its entry,
files that are not entries are never deleted), and a superseded computation is abandoned between stages
with DomainComputationCancelled (nothing stored)."""

from __future__ import annotations

import os

import pytest

from cdpr_stability.domain import (DomainComputationCancelled, compute_domain,
                                   evict_least_recently_used, load_or_compute)
import cdpr_stability.domain.artifact as artifact


def _fake_entries(cache_dir, n, first_mtime=1_000_000):
    """n files named like entries, oldest first (mtimes 1e6, 1e6 + 10, ...)."""
    paths = []
    for k in range(n):
        p = cache_dir / f"{k:064x}.npz"
        p.write_bytes(b"x")
        os.utime(p, (first_mtime + 10 * k, first_mtime + 10 * k))
        paths.append(p)
    return paths


def test_evict_keeps_the_most_recent_entries_and_never_other_files(tmp_path):
    old = _fake_entries(tmp_path, 5)
    others = [tmp_path / "README.txt", tmp_path / f"{'a' * 64}.npz.tmp123.npz", tmp_path / "notes.npz",
              tmp_path / f"{'B' * 64}.npz"]
    for p in others:
        p.write_bytes(b"keep me")
        os.utime(p, (1, 1))                    # older than every entry: still never deleted
    (tmp_path / "sub").mkdir()
    deleted = evict_least_recently_used(tmp_path, 2)
    assert sorted(deleted) == sorted(old[:3])
    assert all(p.exists() for p in old[3:] + others) and (tmp_path / "sub").is_dir()
    assert evict_least_recently_used(tmp_path, 2) == []
    # an entry that vanished meanwhile (another process evicted it) is skipped, not an error
    real_unlink = type(old[3]).unlink

    def racing_unlink(self, *a, **k):
        real_unlink(self, *a, **k)
        raise FileNotFoundError(self)
    try:
        type(old[3]).unlink = racing_unlink
        assert evict_least_recently_used(tmp_path, 0) == []
    finally:
        type(old[3]).unlink = real_unlink
    assert not any(p.exists() for p in old) and all(p.exists() for p in others)


def test_load_or_compute_bounds_the_cache_and_a_hit_refreshes_its_entry(params, domains, tmp_path, computations):
    pid = domains["pid"]
    pid_path = pid.save(tmp_path / f"{pid.domain_id}.npz")
    os.utime(pid_path, (500_000, 500_000))                 # the oldest entry of all...
    fakes = _fake_entries(tmp_path, 3)
    n0 = len(computations)
    hit = load_or_compute(params, "pid", 0.5, cache_dir=tmp_path, max_entries=3)
    assert len(computations) == n0 and hit.origin.startswith("loaded from the cache, verified")
    assert pid_path.stat().st_mtime > fakes[-1].stat().st_mtime    # ...until this hit refreshed it
    # a store (the PD is not cached) evicts the least recently used down to max_entries
    pd = load_or_compute(params, "pd", 0.8, cache_dir=tmp_path, max_entries=3)
    assert len(computations) == n0 + 1 and pd.origin == "computed (no cache entry)"
    pd_path = tmp_path / f"{pd.domain_id}.npz"
    left = sorted(p.name for p in tmp_path.glob("*.npz"))
    assert left == sorted([pid_path.name, pd_path.name, fakes[-1].name])
    # no bound: nothing evicted
    load_or_compute(params, "pid", 0.5, cache_dir=tmp_path, max_entries=None)
    assert len(list(tmp_path.glob("*.npz"))) == 3


@pytest.mark.parametrize("stage", [0, 1, 2, 3])
def test_compute_domain_is_abandoned_between_stages(params, stage, monkeypatch):
    """cancelled() is asked before the boundary, the usable domain, the rejection radii and the
    certification; the stage where it turns True is the last one started."""
    asked = []

    def cancelled():
        asked.append(len(asked))
        return len(asked) > stage

    ran = []
    for name in ("compute_stability_boundary", "compute_usable", "scan_rejection_radii", "certify_interior"):
        real = getattr(artifact, name)
        monkeypatch.setattr(artifact, name, lambda *a, _real=real, _name=name, **k: (ran.append(_name), _real(*a, **k))[1])
    with pytest.raises(DomainComputationCancelled, match="cancelled before"):
        compute_domain(params, "pid", 0.5, cancelled=cancelled)
    assert len(asked) == stage + 1 and len(ran) == stage


def test_load_or_compute_cancelled_stores_nothing(params, tmp_path):
    with pytest.raises(DomainComputationCancelled):
        load_or_compute(params, "pd", 0.8, cache_dir=tmp_path, cancelled=lambda: True)
    assert not tmp_path.exists() or not list(tmp_path.iterdir())
    # cancelled only after the computation, before the store: still nothing stored
    calls = []

    def late(stage_count=5):
        calls.append(1)
        return len(calls) >= stage_count
    with pytest.raises(DomainComputationCancelled, match="storing"):
        load_or_compute(params, "pd", 0.8, cache_dir=tmp_path, cancelled=late)
    assert not tmp_path.exists() or not list(tmp_path.glob("*.npz"))
    dom = load_or_compute(params, "pd", 0.8, cache_dir=tmp_path, cancelled=lambda: False)
    assert (tmp_path / f"{dom.domain_id}.npz").exists()
