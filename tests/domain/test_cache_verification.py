"""A cached domain is verified against the model of the REQUESTED configuration before use: a tampered,
foreign, truncated, garbage or oversized entry gives a WARNING naming what failed and a recomputed domain
(equal to a fresh compute) that overwrites the entry; the margin index is never built on an unverified
boundary; a legitimate entry passes (no false alarm), within the time budget."""

from __future__ import annotations

import io
import json
import logging
import time
import tracemalloc
import zipfile

import numpy as np
import pytest

from cdpr_stability.domain import (CacheVerificationError, MarginIndex, StabilityDomain,
                                   canonical_inputs, compute_domain, load_or_compute)
from cdpr_stability.domain.artifact import DEFAULT_SETTINGS
from cdpr_stability.domain.kinds import BoundaryKind

CASES = {"pid": 0.5, "pd": 0.8}
LOGGER = "cdpr_stability.domain"
RADII = ("r", "r_stable", "r_tension", "r_workspace", "r_tension_ray", "r_workspace_ray")


def _entry(dom: StabilityDomain, cache_dir):
    cache_dir.mkdir(exist_ok=True)
    return dom.save(cache_dir / f"{dom.domain_id}.npz")


def _arrays(path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _rewrite(path, **replace) -> None:
    arrays = _arrays(path)
    arrays.update(replace)
    np.savez(path, **arrays)


def _scaled(path, factor: float) -> None:
    """Every radius scaled, consistently (r = min(r_S, r_T, r_W) still holds): only the physics can tell."""
    a = _arrays(path)
    _rewrite(path, **{k: a[k] * factor for k in RADII})


def _relabelled(path, other: StabilityDomain) -> None:
    """Another configuration's domain with this entry's inputs and id: identity checks pass, physics not."""
    other_path = other.save(path.with_name("other.npz"))
    a = _arrays(other_path)
    other_path.unlink()
    meta = json.loads(str(_arrays(path)["meta"]))
    other_meta = json.loads(str(a["meta"]))
    other_meta["inputs"], other_meta["domain_id"] = meta["inputs"], meta["domain_id"]
    a["meta"] = np.array(json.dumps(other_meta))
    np.savez(path, **a)


def _huge_member(path) -> None:
    """Replace the r array by a bare .npy header declaring 10^9 float64 (8 GB) and no data."""
    members = {}
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            members[info.filename] = zf.read(info)
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**9,)})
    members["r.npy"] = header.getvalue()            # magic, version, header: the declaration alone
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)


def _tamper(case: str, path, domains) -> str | tuple[str, ...]:
    """Damage the entry at ``path`` (PID unless the case says PD); returns what the warning must name (or the
    texts one of which it must name)."""
    if case == "scaled x1.5":
        _scaled(path, 1.5)
        return "just inside it is not stable and feasible"
    if case == "scaled x0.9":
        _scaled(path, 0.9)
        return "just outside it its constraint is not violated"
    if case in ("kinds changed pid", "kinds changed pd"):
        a = _arrays(path)
        new = BoundaryKind.FOLD if case.endswith("pid") else BoundaryKind.HOPF
        _rewrite(path, kinds=np.full_like(a["kinds"], int(new)), stable_kinds=np.full_like(a["kinds"], int(new)))
        # usually a vertex whose constraint is not the one broken just outside; with no kind switch left to
        # avoid, the random sample may also take a vertex next to the PD's cusp, where just inside fails first
        return ("just outside it its constraint is not violated", "just inside it is not stable and feasible")
    if case == "inputs swapped":          # the PD's file renamed to the PID's entry
        domains["pd"].save(path)
        return "holds domain"
    if case == "inputs relabelled":
        _relabelled(path, domains["pd"])
        return "boundary vertex"
    if case == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        return "unreadable"
    if case == "garbage":
        path.write_bytes(b"not an npz file" * 100)
        return "unreadable"
    if case == "huge array":
        _huge_member(path)
        return "limit"
    if case == "nan radius":
        a = _arrays(path)
        r = a["r"].copy()
        r[7] = np.nan
        _rewrite(path, r=r)
        return "inconsistent"
    raise AssertionError(case)


DAMAGES = ["scaled x1.5", "scaled x0.9", "kinds changed pid", "kinds changed pd", "inputs swapped",
           "inputs relabelled", "truncated", "garbage", "huge array", "nan radius"]


@pytest.mark.parametrize("case", DAMAGES)
def test_damaged_entry_is_refused_logged_recomputed_and_overwritten(params, domains, tmp_path, case, caplog,
                                                                    monkeypatch, computations):
    kind = "pd" if case.endswith(" pd") else "pid"
    fresh = domains[kind]
    path = _entry(fresh, tmp_path)
    expected = _tamper(case, path, domains)
    built_on = []                        # the polylines every margin index is built or restored on
    original_init = MarginIndex.__init__

    def spy(self, vertices, kinds, *args, **kwargs):
        built_on.append(float(np.max(np.hypot(*np.asarray(vertices).T))))
        original_init(self, vertices, kinds, *args, **kwargs)
    monkeypatch.setattr(MarginIndex, "__init__", spy)
    n0 = len(computations)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        dom = load_or_compute(params, kind, CASES[kind], cache_dir=tmp_path)
    (record,) = [r for r in caplog.records if r.levelno >= logging.WARNING]
    message = record.getMessage()
    expected = (expected,) if isinstance(expected, str) else expected
    assert "failed verification" in message and any(e in message for e in expected) and str(path) in message, message
    assert "recomputing the domain" in message
    assert len(computations) == n0 + 1 and dom.origin.startswith("recomputed: cache entry")
    assert any(e in dom.origin for e in expected)
    for name in ("theta", "r", "kinds", "stable_kinds", "r_tension_ray", "r_workspace_ray"):
        assert np.array_equal(getattr(dom, name), getattr(fresh, name)), name
    assert dom.domain_id == fresh.domain_id
    # no margin index was ever built on the damaged boundary, only on the model's
    assert built_on and all(abs(r - built_on[0]) < 1e-12 for r in built_on)
    assert abs(built_on[0] - fresh.index.rmax) < 1e-12
    if case == "scaled x1.5":           # the attack: (0.14, 0) is outside the PID's usable domain
        assert dom.margin_at(0.14, 0.0)[0] < 0.0 and dom.classify([0.14, 0.0])[0] is False
    # the entry was overwritten with the verified domain: the next load is a silent, verified hit
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        again = load_or_compute(params, kind, CASES[kind], cache_dir=tmp_path)
    assert not caplog.records and len(computations) == n0 + 1
    assert again.origin.startswith("loaded from the cache, verified")


def test_huge_array_is_refused_before_it_is_read(domains, tmp_path):
    path = _entry(domains["pid"], tmp_path)
    _huge_member(path)
    inputs = domains["pid"].inputs
    tracemalloc.start()
    try:
        with pytest.raises(CacheVerificationError, match=r"shape \(1000000000,\).*limit"):
            StabilityDomain.load(path, expected_inputs=inputs, expected_id=domains["pid"].domain_id)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2 * 2**20


@pytest.fixture(scope="module")
def tension_domain(params):
    return compute_domain(params, "pid", 0.5, min_tension=0.9)


@pytest.mark.parametrize("case", ["pid", "pd", "pid_tension"])
def test_legitimate_entry_passes_verification_every_time(params, domains, tension_domain, tmp_path, case, caplog):
    """No false alarm: fresh random samples on each load (20 loads), every kind present checked."""
    dom = tension_domain if case == "pid_tension" else domains[case]
    path = _entry(dom, tmp_path)
    expected = canonical_inputs(params, dom.inputs["controller"], dom.inputs["omega0"], dom.inputs["min_tension"],
                                DEFAULT_SETTINGS)
    assert expected == dom.inputs
    times = []
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        for seed in range(20):
            t0 = time.perf_counter()
            loaded = StabilityDomain.load(path, expected_inputs=expected, expected_id=dom.domain_id,
                                          rng=np.random.default_rng(seed))
            times.append(time.perf_counter() - t0)
            assert loaded.verification.startswith("verified (24 vertices")
            assert loaded.origin == f"loaded from the cache, {loaded.verification}"
            kinds = {BoundaryKind(k).name.lower() for k in np.unique(dom.kinds)}
            assert all(k in loaded.verification for k in kinds)
    assert not caplog.records
    print(f"\n{case}: load incl. verification median {1e3 * np.median(times):.1f} ms, max {1e3 * max(times):.1f} ms")
    assert np.median(times) < 0.25            # budget 50 ms for the check (measured 10-30 ms); loose for CI load
    hit = load_or_compute(params, dom.inputs["controller"], dom.inputs["omega0"],
                          min_tension=dom.inputs["min_tension"], cache_dir=tmp_path)
    assert hit.origin.startswith("loaded from the cache, verified") and hit.index_origin == "loaded"
