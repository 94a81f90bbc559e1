"""Margin query speed: vectorised throughput, scalar latency, time vs boundary size (×1, ×4, ×16
vertices), each against the brute-force baseline (all segments + matplotlib point-in-polygon) in the
same run; exactness checked against it.

    .venv/bin/python bench/bench_margin.py
"""

from __future__ import annotations

import time

import numpy as np
from matplotlib.path import Path as MplPath

from cdpr_stability.domain import MarginIndex, compute_domain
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


def refine(V, kinds, m):
    """m-fold more vertices on the same polygon (points inserted on each edge)."""
    t = np.arange(m) / m
    E = np.roll(V, -1, axis=0) - V
    return (V[:, None, :] + t[None, :, None] * E[:, None, :]).reshape(-1, 2), np.repeat(kinds, m)


def rate(fn, n, reps=3):
    best = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best / n


def main() -> None:
    rng = np.random.default_rng(0)
    for kind, w in (("pid", 0.5), ("pd", 0.8)):
        d = compute_domain(CDPRParams(), kind, w)
        V0, K0 = d.vertices, d.kinds
        span = float(np.max(np.abs(V0)))
        print(f"== {kind} ω0={w}: {len(V0)} vertices, queries uniform in ±{1.5 * span:.3f} m "
              f"(and near the boundary: vertices scaled by U(0.9, 1.1))")
        print(f"{'vertices':>9}{'build':>8}{'vec/s':>11}{'brute/s':>10}{'ratio':>7}{'scalar':>9}{'near bd':>9}"
              f"{'brute':>9}{'ratio':>7}{'max err':>9}")
        for m in (1, 4, 16):
            V, K = refine(V0, K0, m)
            t = time.perf_counter()
            ix = MarginIndex(V, K)
            tb = time.perf_counter() - t
            Q = rng.uniform(-1.5 * span, 1.5 * span, size=(100000, 2))
            Qn = V[rng.integers(0, len(V), 2000)] * rng.uniform(0.9, 1.1, (2000, 1))
            tv = rate(lambda: ix.query(Q), len(Q), reps=1)
            nb = 2000
            tbr = rate(lambda: brute(V, Q[:nb]), nb, reps=1)
            err = float(np.max(np.abs(ix.query(Q[:nb])[0] - brute(V, Q[:nb]))))
            ts = rate(lambda: [ix.query(q[None]) for q in Q[:2000]], 2000, reps=1)
            tn = rate(lambda: [ix.query(q[None]) for q in Qn], 2000, reps=1)
            tbs = rate(lambda: [brute(V, q[None]) for q in Q[:200]], 200, reps=1)
            print(f"{len(V):>9}{tb:>7.2f}s{1 / tv:>11.3g}{1 / tbr:>10.3g}{tbr / tv:>6.1f}x{ts * 1e6:>7.1f}µs"
                  f"{tn * 1e6:>7.1f}µs{tbs * 1e6:>7.0f}µs{tbs / ts:>6.1f}x{err:>9.1e}")


if __name__ == "__main__":
    main()
