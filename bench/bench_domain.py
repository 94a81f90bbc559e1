"""Domain start-up time per piece for the paper's two cases, with same-run baselines.

Pieces: stability boundary (engine fold / Hopf curve; one D3 sector), usable domain (tension / workspace
scan + corners), interior certification (batched: all rays continued outward together, one eigvals on
the stack).  Baselines measured in the same run:
* boundary: the engine's full closed curve (no symmetry reduction);
* certification: the same samples certified point by point (scalar Newton homotopy + one eigenvalue
  problem per sample), timed on a random subset of ``--pointwise`` samples and scaled per sample.

    .venv/bin/python bench/bench_domain.py [--pointwise 400] [--repeat 1] [--spread-only [--select 0,3]]

``--repeat N``: each piece's time is the best of N runs (the machine is shared: timings are noisy).
Times are CPU seconds of this process (``time.process_time``: the target is one core's work, and other
processes on the machine do not count); the per-stage split of the spread table is the domain's own
``info`` (wall clock, one run).

Then (issue 18) the time to a whole domain (``compute_domain``: boundary or rays, usable, rejection radii,
certification) for a spread of configurations beyond the paper's two, each with the path it took
(traced curve or rays from the centre), its boundary kinds and its area; target ≤ 1 s per configuration
on one core.  ``--spread-only`` skips the paper table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

# the checkout this script is in, not the (non-editable) installed package: the bench measures this tree
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cdpr_stability.domain import (certify_interior, certify_pointwise, compute_stability_boundary,
                                   compute_usable, polyline_radial)
from cdpr_stability.domain.certify import sample_points
from cdpr_stability.model import CDPRParams, ClosedLoop


REPEAT = 1


def timed(fn, *a, **k):
    """(result, best CPU time of REPEAT calls)."""
    best = float("inf")
    for _ in range(REPEAT):
        t = time.process_time()
        out = fn(*a, **k)
        best = min(best, time.process_time() - t)
    return out, best


#: (controller, ω0, Table I overrides, min tension [N]): the paper's points, the configurations that had no
#: domain before issue 18, and a spread of ω0, mass, friction, ξ, C_moy and a tension floor
SPREAD = [("pid", 0.5, {}, 0.0), ("pd", 0.8, {}, 0.0), ("pid", 1.0, {}, 0.0), ("pid", 1.5, {}, 0.0),
          ("pid", 5.0, {}, 0.0), ("pid", 20.0, {}, 0.0), ("pd", 1.2, {}, 0.0), ("pd", 3.0, {}, 0.0),
          ("pd", 0.1, {}, 0.0), ("pid", 0.05, {}, 0.0), ("pid", 2.0, {"m": 0.1}, 0.0), ("pd", 0.3, {"m": 10.0}, 0.0),
          ("pid", 0.5, {"b": 0.0}, 0.0), ("pd", 0.8, {"xi": 0.3}, 0.0), ("pid", 0.5, {"c_moy": 10.0}, 0.0),
          ("pid", 1.0, {}, 0.5), ("pd", 3.0, {}, 0.3)]


def spread(select: list[int] | None = None) -> None:
    from cdpr_stability.domain import BoundaryKind, compute_domain

    print(f"\n{'configuration':<34}{'path':>7}{'CPU':>8}{'bound.':>8}{'reasons':>8}{'certify':>8}{'area m²':>10}"
          f"  kinds (vertices)")
    totals = []
    for kind, w, over, t_min in (SPREAD if select is None else [SPREAD[i] for i in select]):
        (d, t) = timed(compute_domain, CDPRParams(**over), kind, w, min_tension=t_min)
        i = d.info
        kinds = ", ".join(f"{BoundaryKind(k).name.lower()} {int(np.sum(d.kinds == k))}" for k in np.unique(d.kinds))
        name = f"{kind} ω0={w:g}" + "".join(f" {k}={v:g}" for k, v in over.items()) + \
            (f" Tmin={t_min:g}N" if t_min else "")
        path = "rays" if i["boundary_curve"] == "rays" else "traced"
        totals.append(t)
        print(f"{name:<34}{path:>7}{t:>7.2f}s{i['time_boundary_s'] + i['time_usable_s']:>7.2f}s"
              f"{i['time_reasons_s']:>7.2f}s{i['time_certify_s']:>7.2f}s{d.area:>10.5f}  {kinds}"
              f"{'' if d.certification.certified else '  (NOT CERTIFIED)'}")
    print(f"CPU: median {np.median(totals):.2f} s, max {np.max(totals):.2f} s over {len(totals)} configurations, best "
          f"of {REPEAT} (bound. = boundary or rays + usable, reasons, certify: wall clock of one run)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pointwise", type=int, default=400)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--spread-only", action="store_true")
    ap.add_argument("--select", type=str, default=None, help="comma-separated indices into SPREAD (spread only)")
    args = ap.parse_args()
    global REPEAT
    REPEAT = max(1, args.repeat)
    if args.spread_only:
        spread(None if args.select is None else [int(i) for i in args.select.split(",")])
        return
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
        t0 = time.process_time()                 # the slow baseline: timed once
        cp = certify_pointwise(cl, sub)
        t_p = time.process_time() - t0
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
    spread()


if __name__ == "__main__":
    main()
