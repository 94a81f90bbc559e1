"""Symmetry, margin vs brute force, certification (incl. a built pocket), artefact and cache."""

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from cdpr_stability.domain import (BoundaryKind, StabilityDomain, certify_interior, domain_hash,
                                   canonical_inputs, load_or_compute, polyline_radial)
from cdpr_stability.model import ClosedLoop


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_dihedral_symmetry(domains, kind):
    V = domains[kind].vertices
    th = np.linspace(-np.pi, np.pi, 997, endpoint=False) + 1e-3
    r = polyline_radial(V, th)
    # tolerance = chord error of the polyline (step ≤ 0.004, curvature ≲ 10: h²κ/8 ≈ 2e-5, x2 for two
    # polylines); the exact curve points agree to 1e-6 with the oracle (test_boundary_oracle)
    tol = 6e-5
    for rot in (2 * np.pi / 3, 4 * np.pi / 3):
        assert np.max(np.abs(polyline_radial(V, th + rot) - r)) < tol
    # mirror about the y axis: θ -> π − θ
    assert np.max(np.abs(polyline_radial(V, np.pi - th) - r)) < tol


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_paper_cases_summary(domains, kind):
    d = domains[kind]
    assert d.info["boundary_closed"] and d.info["star_shaped"]
    assert d.certification.certified and d.certification.min_decay_rate > 0
    assert len(d.certification.pockets) == 0
    assert 0.03 < d.area <= d.stable_area + 1e-12
    kinds = set(np.unique(d.kinds))
    if kind == "pid":
        assert kinds == {BoundaryKind.HOPF}
        assert sum(sp["kind"] == "GH" for sp in d.special_points) == 6
    else:
        assert kinds == {BoundaryKind.FOLD, BoundaryKind.BRANCH_POINT}
        assert sum(sp["kind"] == "CP" for sp in d.special_points) == 3


def _brute_force(V, Q):
    A, B = V, np.roll(V, -1, axis=0)
    E = B - A
    s = np.clip(np.einsum("mkd,kd->mk", Q[:, None, :] - A[None], E) / np.sum(E * E, axis=1), 0, 1)
    P = A[None] + s[..., None] * E[None]
    d = np.sqrt(np.sum((Q[:, None, :] - P) ** 2, axis=-1))
    inside = MplPath(V).contains_points(Q)
    return np.where(inside, 1.0, -1.0) * d.min(axis=1)


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_margin_against_brute_force(domains, kind):
    d = domains[kind]
    rng = np.random.default_rng(1)
    Q = rng.uniform(-0.4, 0.4, size=(3000, 2))
    sd, kinds, near = d.margin(Q)
    bf = _brute_force(d.vertices, Q)
    assert np.max(np.abs(sd - bf)) < 1e-9
    assert np.all(np.isin(kinds, [int(k) for k in BoundaryKind]))
    assert np.allclose(np.linalg.norm(near - Q, axis=1), np.abs(sd))
    ins, reason = d.classify([0.0, 0.0])
    assert ins and reason == "inside"
    ins, reason = d.classify([0.3, 0.0])
    assert not ins and reason.startswith("outside_stable")


class PocketLoop(ClosedLoop):
    """Adds negative damping +κ φ(q_r) q̇ to the acceleration inside a small disc of references:
    equilibria unchanged, their stability destroyed there (complex-step safe, broadcasting)."""

    centre = np.array([0.03, 0.02])
    radius_pocket = 0.012

    def rhs(self, state, q_ref, *, unilateral=False):
        f = super().rhs(state, q_ref, unilateral=unilateral)
        q_ref = np.asarray(q_ref)
        d2 = np.sum((q_ref - self.centre) ** 2, axis=-1)
        bump = np.exp(-d2 / self.radius_pocket ** 2) * (d2 < 9 * self.radius_pocket ** 2)
        add = np.zeros_like(f)
        add[..., 2:4] = 5.0 * bump[..., None] * np.asarray(state)[..., 2:4]
        return f + add


def test_certifier_finds_built_pocket(params, domains):
    cl = PocketLoop(params, "pd", 0.8)
    cert = certify_interior(cl, domains["pd"].vertices)
    assert not cert.certified and len(cert.pockets) > 0
    assert np.max(np.linalg.norm(cert.pockets - PocketLoop.centre, axis=1)) < 3 * PocketLoop.radius_pocket


def test_artifact_roundtrip_cache_and_hash(params, domains, tmp_path, computations):
    d = domains["pd"]
    p = d.save(tmp_path / "d.npz")
    d2 = StabilityDomain.load(p)
    assert d2.domain_id == d.domain_id and np.array_equal(d2.vertices, d.vertices)
    assert np.array_equal(d2.kinds, d.kinds) and d2.special_points == d.special_points
    assert d2.certification.to_dict() == d.certification.to_dict()
    assert d2.parameters_flat() == d.parameters_flat()
    n0 = len(computations)
    a = load_or_compute(params, "pd", 0.8, cache_dir=tmp_path / "cache")
    assert len(computations) == n0 + 1
    b = load_or_compute(params, "pd", 0.8, cache_dir=tmp_path / "cache")
    assert len(computations) == n0 + 1 and b.domain_id == a.domain_id == d.domain_id
    base = canonical_inputs(params, "pd", 0.8, 0.0, {})
    ids = {domain_hash(base)}
    for name, val in (("m", 1.1), ("inertia", 6e-5), ("radius", 0.06), ("b", 0.8), ("xi", 0.6), ("c_moy", 0.06)):
        ids.add(domain_hash(canonical_inputs(params.replace(**{name: val}), "pd", 0.8, 0.0, {})))
    ids.add(domain_hash(canonical_inputs(params, "pid", 0.8, 0.0, {})))
    ids.add(domain_hash(canonical_inputs(params, "pd", 0.81, 0.0, {})))
    ids.add(domain_hash(canonical_inputs(params, "pd", 0.8, 0.01, {})))
    ids.add(domain_hash(canonical_inputs(params, "pd", 0.8, 0.0, {"n_theta": 360})))
    assert len(ids) == 11
