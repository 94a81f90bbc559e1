"""Domain start-up time per piece for the paper's two cases, with same-run baselines.

Pieces: stability boundary (engine fold / Hopf curve; one D3 sector), usable domain (tension / workspace
scan + corners), interior certification (batched: all rays continued outward together, one eigvals on
the stack).  Baselines measured in the same run:
* boundary: the engine's full closed curve (no symmetry reduction);
* certification: the same samples certified point by point (scalar Newton homotopy + one eigenvalue
  problem per sample), timed on a random subset of ``--pointwise`` samples and scaled per sample.

    .venv/bin/python bench/bench_domain.py [--pointwise 400] [--repeat 1]

``--repeat N``: each piece's time is the best of N runs (the machine is shared: timings are noisy).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cdpr_stability.domain import (certify_interior, certify_pointwise, compute_stability_boundary,
                                   compute_usable, polyline_radial)
from cdpr_stability.domain.certify import sample_points
from cdpr_stability.model import CDPRParams, ClosedLoop


REPEAT = 1


def timed(fn, *a, **k):
    """(result, best wall time of REPEAT calls)."""
    best = float("inf")
    for _ in range(REPEAT):
        t = time.perf_counter()
        out = fn(*a, **k)
        best = min(best, time.perf_counter() - t)
    return out, best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pointwise", type=int, default=400)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    global REPEAT
    REPEAT = max(1, args.repeat)
    params = CDPRParams()
    rows = []
    for kind, w in (("pid", 0.5), ("pd", 0.8)):
        cl = ClosedLoop(params, kind, w)
        b, t_b = timed(compute_stability_boundary, cl)
        bf, t_bf = timed(compute_stability_boundary, cl, use_symmetry=False)
        (u, _), t_u = timed(compute_usable, cl, b)
        c, t_c = timed(certify_interior, cl, u.vertices)
        V = u.vertices
        P1, G, *_ = sample_points(V, lambda t: polyline_radial(V, t), n_rays=180, n_radial=30, grid_step=0.01,
                                  shrink=0.995)
        P = np.vstack([P1.reshape(-1, 2), G])
        sub = P[np.random.default_rng(0).choice(len(P), min(args.pointwise, len(P)), replace=False)]
        t0 = time.perf_counter()                 # the slow baseline: timed once
        cp = certify_pointwise(cl, sub)
        t_p = time.perf_counter() - t0
        t_p_all = t_p / len(sub) * c.samples
        total = t_b + t_u + t_c
        rows.append((kind, w, t_b, t_bf, len(b.q_ref), b.info.get("engine_points"), bf.info.get("engine_points"),
                     t_u, t_c, c.samples, t_p_all, total, c.certified and cp.certified))
    print(f"{'case':<10}{'boundary':>10}{'(full)':>9}{'ratio':>7}{'eng.pts':>9}{'usable':>9}{'certify':>9}"
          f"{'(ptwise)':>10}{'ratio':>7}{'TOTAL':>8}{'base':>8}{'ratio':>7}")
    for kind, w, tb, tbf, nv, ep, epf, tu, tc, ns, tp, tot, ok in rows:
        base = tbf + tu + tp
        print(f"{kind + ' ' + str(w):<10}{tb:>9.3f}s{tbf:>8.3f}s{tbf / tb:>6.1f}x{ep:>4}/{epf:<4}{tu:>8.3f}s"
              f"{tc:>8.3f}s{tp:>9.2f}s{tp / tc:>6.0f}x{tot:>7.3f}s{base:>7.2f}s{base / tot:>6.1f}x"
              f"{'' if ok else '  (NOT CERTIFIED)'}")
    print("boundary (full): the engine's whole closed curve; certify (ptwise): point by point, "
          f"extrapolated from {args.pointwise} samples; base = full + usable + ptwise")


if __name__ == "__main__":
    main()
