"""Margin query speed: scalar latency, vectorised throughput, and time vs boundary size (×1, ×4, ×16
vertices, points inserted on each edge), each as a ratio to two baselines measured in the same run:
the brute force (all segments + matplotlib point-in-polygon) and the previous cKDTree index (k = 6 nearest
vertices + their 12 segments, not exact in general).  Exactness is checked against the brute force.

Targets: scalar ≤ 20 µs, vectorised ≥ 1e6/s, sub-linear in the number of vertices, max error ≤ 1e-9.
Also shown: the index build and its restore from the stored state (what a cached domain load pays), and
the rejection reason of an outside request: ``classify`` per call (precomputed radial data) for points just
outside the boundary (near), far outside it inside the triangle or beyond it (far) and absurd ones (1e308,
inf, nan, subnormal), each against ``margin_at`` measured in the same run (ratio = classify / margin_at).

    PYTHONPATH=. .venv/bin/python bench/bench_margin.py
"""

from __future__ import annotations

import time

import numpy as np
from matplotlib.path import Path as MplPath
from scipy.spatial import cKDTree

from cdpr_stability.domain import MarginIndex, load_or_compute
from cdpr_stability.model import CDPRParams


def brute(V, Q):
    A, B = V, np.roll(V, -1, axis=0)
    E = B - A
    out = np.empty(len(Q))
    for s in range(0, len(Q), 2000):
        q = Q[s:s + 2000]
        t = np.clip(np.einsum("mkd,kd->mk", q[:, None, :] - A[None], E) / np.sum(E * E, axis=1), 0, 1)
        d = np.sqrt(np.sum((q[:, None, :] - A[None] - t[..., None] * E[None]) ** 2, axis=-1)).min(axis=1)
        out[s:s + 2000] = np.where(MplPath(V).contains_points(q), 1.0, -1.0) * d
    return out


class KDTreeIndex:
    """The previous index (baseline): cKDTree k nearest vertices, exact distance to their 2k segments."""

    def __init__(self, V, kinds, k=6):
        self.V, self.kinds, self.N, self.k = V, np.asarray(kinds), len(V), min(k, len(V))
        self.tree = cKDTree(V)
        self.E = np.roll(V, -1, axis=0) - V
        self.E2 = np.maximum(np.sum(self.E * self.E, axis=1), 1e-300)
        self.mi = MarginIndex.__new__(MarginIndex)          # only for its inside() (same radial test)
        ang = np.arctan2(V[:, 1], V[:, 0])
        o = np.argsort(ang)
        self.mi._a = np.concatenate([ang[o], [ang[o][0] + 2 * np.pi]])
        self.mi._P = np.vstack([V[o], V[o][:1]])
        self.mi.N = self.N
        self.mi.star_shaped = True                           # the domains' polygons: the radial sign
        self.mi.rmax = float(np.max(np.hypot(V[:, 0], V[:, 1])))

    def query(self, Q):
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        _, idx = self.tree.query(Q, k=self.k)
        idx = idx.reshape(len(Q), -1)
        seg = np.concatenate([idx, (idx - 1) % self.N], axis=1)
        A, E = self.V[seg], self.E[seg]
        s = np.clip(np.einsum("mkd,mkd->mk", Q[:, None, :] - A, E) / self.E2[seg], 0.0, 1.0)
        P = A + s[..., None] * E
        d2 = np.sum((Q[:, None, :] - P) ** 2, axis=-1)
        j = np.argmin(d2, axis=1)
        rows = np.arange(len(Q))
        sj, segj = s[rows, j], seg[rows, j]
        kind = np.where(sj < 0.5, self.kinds[segj], self.kinds[(segj + 1) % self.N])
        return np.where(self.mi.inside(Q), 1.0, -1.0) * np.sqrt(d2[rows, j]), kind, P[rows, j]


def refine(V, kinds, m):
    """m-fold more vertices on the same polygon (points inserted on each edge)."""
    t = np.arange(m) / m
    E = np.roll(V, -1, axis=0) - V
    return (V[:, None, :] + t[None, :, None] * E[:, None, :]).reshape(-1, 2), np.repeat(kinds, m)


def per_query(fn, n, reps=3):
    best = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best / n


def classify_rows(d, rng) -> None:
    """classify per call [µs] for near / far / absurd outside points, against margin_at in the same run."""
    V = d.vertices
    sets = {"near": V[rng.integers(0, len(V), 2000)] * rng.uniform(1.001, 1.05, (2000, 1)),
            "far": rng.uniform(-1.5, 1.5, (20000, 2)),
            "absurd": np.array([(x, y) for x in (1e308, -1e308, np.inf, -np.inf, np.nan, 5e-324, 1e200)
                                for y in (1e308, -1e308, np.inf, np.nan, 5e-324, 0.0, -3.0)])}
    print(f"{'classify (outside)':>20}{'points':>8}{'classify':>10}{'margin_at':>10}{'ratio':>8}")
    for name, Q in sets.items():
        Q = Q[~d.index.inside(Q)]
        pts = [tuple(q) for q in Q.tolist()]
        arrs = [np.array(q) for q in pts]
        tc = per_query(lambda: [d.classify(q) for q in arrs], len(arrs), reps=5)
        tm = per_query(lambda: [d.margin_at(x, y) for x, y in pts], len(pts), reps=5)
        print(f"{name:>20}{len(pts):>8}{tc * 1e6:>8.2f}µs{tm * 1e6:>8.2f}µs{tc / tm:>7.2f}x")


def main() -> None:
    rng = np.random.default_rng(0)
    for kind, w in (("pid", 0.5), ("pd", 0.8)):
        d = load_or_compute(CDPRParams(), kind, w)
        print(f"\n== {kind} ω0={w}: domain {d.origin}")
        classify_rows(d, rng)
        V0, K0 = d.vertices, d.kinds
        span = float(np.max(np.abs(V0)))
        print(f"\n== {kind} ω0={w}: {len(V0)} vertices; queries uniform in ±{1.5 * span:.3f} m, "
              f"'near' = vertices scaled by U(0.9, 1.1); ratios = baseline time / new time")
        print(f"{'vertices':>9}{'build':>8}{'restore':>8}{'leaves':>8} | {'vec/s':>9}{'÷brute':>8}{'÷kdtree':>8} | "
              f"{'scalar':>8}{'near':>8}{'brute':>8}{'kdtree':>8}{'÷brute':>8}{'÷kdtree':>8} | "
              f"{'err':>8}{'kd err':>8}")
        base = None
        for m in (1, 4, 16):
            V, K = refine(V0, K0, m)
            t = time.perf_counter()
            ix = MarginIndex(V, K)
            tb = time.perf_counter() - t
            state = ix.state()   # what a cached domain stores; restoring it is a cache hit's cost
            t = time.perf_counter()
            MarginIndex.from_state(V, K, state)
            tr = time.perf_counter() - t
            kd = KDTreeIndex(V, K)
            Q = rng.uniform(-1.5 * span, 1.5 * span, size=(200000, 2))
            Qn = V[rng.integers(0, len(V), 2000)] * rng.uniform(0.9, 1.1, (2000, 1))
            ix.query(Q[:20000])
            tv = per_query(lambda: ix.query(Q), len(Q))
            tvk = per_query(lambda: kd.query(Q[:50000]), 50000, reps=1)
            nb = 2000
            tvb = per_query(lambda: brute(V, Q[:nb]), nb, reps=1)
            ref = brute(V, np.vstack([Q[:nb], Qn]))
            err = float(np.max(np.abs(ix.query(np.vstack([Q[:nb], Qn]))[0] - ref)))
            errk = float(np.max(np.abs(kd.query(np.vstack([Q[:nb], Qn]))[0] - ref)))
            qs = [q[None] for q in Q[:5000]]
            qn = [q[None] for q in Qn]
            ts = per_query(lambda: [ix.query(q) for q in qs], len(qs))
            tn = per_query(lambda: [ix.query(q) for q in qn], len(qn))
            tsk = per_query(lambda: [kd.query(q) for q in qs[:2000]], 2000, reps=1)
            tsb = per_query(lambda: [brute(V, q) for q in qs[:200]], 200, reps=1)
            print(f"{len(V):>9}{tb:>7.2f}s{tr:>7.3f}s{ix.n_leaves:>8} | {1 / tv:>9.3g}{tvb / tv:>7.0f}x{tvk / tv:>7.1f}x | "
                  f"{ts * 1e6:>6.1f}µs{tn * 1e6:>6.1f}µs{tsb * 1e6:>6.0f}µs{tsk * 1e6:>6.0f}µs{tsb / ts:>7.1f}x"
                  f"{tsk / ts:>7.1f}x | {err:>8.1e}{errk:>8.1e}")
            if base is None:
                base = (tv, ts, tvb, tsb, tvk, tsk)
            else:
                print(f"{'':>25}time vs ×1: vectorised ×{tv / base[0]:.2f} (brute ×{tvb / base[2]:.1f}, "
                      f"kdtree ×{tvk / base[4]:.2f}), scalar ×{ts / base[1]:.2f} (brute ×{tsb / base[3]:.1f}, "
                      f"kdtree ×{tsk / base[5]:.2f}) for ×{m} vertices")


if __name__ == "__main__":
    main()
