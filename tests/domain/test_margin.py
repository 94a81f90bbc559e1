"""MarginIndex: exact against a brute force over all segments (distance, sign, nearest point, kind), on the
scalar and the vectorised paths, at the hard places: vertices, boundary points, the origin, far outside,
cusp tips of the PD domain, a refined (×4) polyline."""

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from cdpr_stability.domain import BoundaryKind, MarginIndex


def brute(V, kinds, Q):
    """(signed distance, nearest segment, its parameter, second-best distance) over all segments."""
    A, E = V, np.roll(V, -1, axis=0) - V
    s = np.clip(np.einsum("mkd,kd->mk", Q[:, None, :] - A[None], E) / np.sum(E * E, axis=1), 0, 1)
    d = np.sqrt(np.sum((Q[:, None, :] - A[None] - s[..., None] * E[None]) ** 2, axis=-1))
    j = np.argmin(d, axis=1)
    rows = np.arange(len(Q))
    sign = np.where(MplPath(V).contains_points(Q), 1.0, -1.0)
    dj, sj = d[rows, j], s[rows, j]
    kind = np.where(sj < 0.5, kinds[j], kinds[(j + 1) % len(V)])
    near = A[j] + sj[:, None] * E[j]
    return sign * dj, kind, near


def hard_points(V, rng):
    E = np.roll(V, -1, axis=0) - V
    r = np.hypot(V[:, 0], V[:, 1])
    tips = V[np.argsort(-r)[:12]]
    ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    span = float(np.max(np.abs(V)))
    return {
        "uniform": rng.uniform(-1.5 * span, 1.5 * span, size=(3000, 2)),
        "vertices": V.copy(),
        "on boundary": V + rng.uniform(0, 1, (len(V), 1)) * E,
        "near boundary": V * rng.uniform(0.999, 1.001, (len(V), 1)),
        "origin": np.array([[0.0, 0.0], [1e-15, 0.0], [0.0, -1e-9], [1e-6, 1e-6]]),
        "far": 10.0 * np.c_[np.cos(ang), np.sin(ang)],
        "cusp tips": np.vstack([tips * f for f in (0.99, 0.999, 1.0, 1.001, 1.01, 1.1)]
                               + [tips + 1e-4 * rng.normal(size=tips.shape)]),
        "wide": rng.uniform(-0.4, 0.4, size=(1000, 2)),
    }


def _check(ix, V, kinds, Q):
    sd, kd, near = ix.query(Q)
    bsd, bkd, bnear = brute(V, kinds, Q)
    assert np.max(np.abs(sd - bsd)) < 1e-9
    assert np.allclose(np.linalg.norm(near - Q, axis=1), np.abs(sd), atol=1e-12)
    # kind and nearest point: the brute force's wherever its nearest point is the same point (no tie)
    same = np.linalg.norm(near - bnear, axis=1) < 1e-9
    assert same.sum() >= len(Q) // 2        # (at the origin several nearest points tie)
    assert np.array_equal(kd[same], bkd[same])
    # scalar path (pure Python) is bit-identical to the vectorised one
    for i in range(0, len(Q), max(1, len(Q) // 300)):
        s1, k1, n1 = ix.query(Q[i])
        assert s1.shape == (1,) and k1.shape == (1,) and n1.shape == (1, 2)
        assert s1[0] == sd[i] and k1[0] == kd[i] and np.array_equal(n1[0], near[i])


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_margin_exact_at_hard_points(domains, kind):
    d = domains[kind]
    V, K = d.vertices, d.kinds
    ix = MarginIndex(V, K)
    for name, Q in hard_points(V, np.random.default_rng(3)).items():
        _check(ix, V, K, Q)
        if name == "origin":
            assert np.all(ix.query(Q)[0] > 0)
        if name == "far":
            assert np.all(ix.query(Q)[0] < -9)
    # StabilityDomain.margin goes through the same index
    Q = np.random.default_rng(4).uniform(-0.3, 0.3, (500, 2))
    assert np.array_equal(d.margin(Q)[0], ix.query(Q)[0])


def test_margin_refined_polyline(domains):
    """×4 vertices on the same polygon (collinear points): still exact, and sub-linear candidate lists."""
    d = domains["pd"]
    V0, K0 = d.vertices, d.kinds
    t = np.arange(4) / 4
    E = np.roll(V0, -1, axis=0) - V0
    V = (V0[:, None, :] + t[None, :, None] * E[:, None, :]).reshape(-1, 2)
    K = np.repeat(K0, 4)
    ix = MarginIndex(V, K)
    rng = np.random.default_rng(5)
    span = float(np.max(np.abs(V)))
    Q = np.vstack([rng.uniform(-1.5 * span, 1.5 * span, (1500, 2)), V[::7], V[::5] * 1.0005])
    _check(ix, V, K, Q)
    assert np.median(ix._lcnt) < 0.05 * len(V)


def test_margin_non_finite_and_shapes(domains):
    d = domains["pid"]
    sd, kd, near = d.margin(np.array([[np.nan, 0.0], [0.0, 0.0], [np.inf, 1.0]]))
    assert np.isnan(sd[0]) and np.isnan(sd[2]) and sd[1] > 0
    assert kd[0] == BoundaryKind.NONE and np.all(np.isnan(near[0]))
    sd1, kd1, near1 = d.margin(np.array([0.01, 0.02]))
    sd2, kd2, near2 = d.margin([[0.01, 0.02]])
    assert sd1.shape == (1,) and near1.shape == (1, 2) and sd1[0] == sd2[0] and kd1[0] == kd2[0]
    sd, _, _ = d.margin(np.array([[np.nan, 0.0]]))
    assert np.isnan(sd[0])
    big = np.random.default_rng(6).uniform(-0.2, 0.2, (40000, 2))   # threaded blocks
    assert np.array_equal(d.margin(big)[0], np.concatenate([d.margin(big[:20000])[0], d.margin(big[20000:])[0]]))
