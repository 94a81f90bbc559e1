#!/usr/bin/env python3
"""ω0-sweep benchmark: :func:`cdpr_stability.domain.sweep.sweep_omega0` on 1 and 2 worker processes.

    PYTHONPATH=. .venv/bin/python bench/bench_sweep.py [--repeat 3] [--levels 20] [--baseline REV | --no-baseline]

For each controller (PID: ω0 in [0.2, 0.65], PD: [0.1, 1.0], ``--levels`` equally spaced levels):
wall time of the whole sweep on 1 and 2 workers, the 2-core/1-core ratio, its CPU time (this process
and the pool's workers, ``RUSAGE_CHILDREN``) and the CPU time per level, also per path (traced / rays,
1 core), each the best of ``--repeat`` runs, and from those the sweep's length on 2 dedicated cores
(:func:`makespan`: what the wall time is without other jobs); then the wall time vs the number of
levels (2 workers).
``--baseline REV`` (default: 8c4b04f, the tree before the engine speed-ups of this series) exports
``cdpr_stability/`` at that commit with ``git archive`` into a temporary directory and times the same
sweeps there, each in its own subprocess, alternated with the current tree's within each repetition
(a change of the machine's load hits both); the area of the levels both trace is compared (no
assertion on times: a report).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from cdpr_stability.rosenv import child_environment

ROOT = pathlib.Path(__file__).resolve().parents[1]
RANGES = {"pid": (0.2, 0.65), "pd": (0.1, 1.0)}
DEFAULT_BASELINE = "8c4b04f"

_CHILD = r"""
import json, resource, sys, time
import numpy as np
from cdpr_stability.domain import sweep as sw
from cdpr_stability.model import CDPRParams
kind, lo, hi, levels, workers = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
om = np.linspace(lo, hi, levels)
level_cpu = {}
real_one = sw._one

def timed_one(job):
    # CPU time of one level (the 1-worker sweep runs the levels in this process)
    c0 = time.process_time()
    out = real_one(job)
    level_cpu[job[2]] = time.process_time() - c0
    return out

sw._one = timed_one
children = lambda: sum(getattr(resource.getrusage(resource.RUSAGE_CHILDREN), f) for f in ("ru_utime", "ru_stime"))
c0, k0, t0 = time.process_time(), children(), time.perf_counter()
out = sw.sweep_omega0(CDPRParams(), kind, om, max_workers=workers)
wall = time.perf_counter() - t0
# the pool's workers are joined when the sweep returns: their CPU time is in RUSAGE_CHILDREN
cpu = time.process_time() - c0 + children() - k0
print(json.dumps({"wall": wall, "cpu": cpu, "errors": sum("error" in r for r in out),
                  "areas": [float(r.get("area", float("nan"))) for r in out],
                  "paths": [r.get("path", "traced") for r in out],
                  "level_cpu": [level_cpu.get(float(w), float("nan")) for w in om]}))
"""


def _by_path(r: dict) -> str:
    """'n traced, s/level; n rays, s/level' of one sweep (a tree without paths: every level traced)."""
    out = []
    for path in ("traced", "rays"):
        t = [s for s, p in zip(r["level_cpu"], r["paths"]) if p == path]
        out.append(f"{len(t)}, {sum(t) / len(t):.3f}" if t else "0, -")
    return "; ".join(out)


def makespan(level_cpu: list[float], omegas: np.ndarray, workers: int = 2) -> float:
    """The sweep's length on ``workers`` dedicated cores from the per-level CPU times: the levels in the
    pool's order (highest ω0 first), each to the worker free first (load-independent; pool start and
    the workers' imports not included)."""
    free = [0.0] * workers
    for i in sorted(range(len(omegas)), key=lambda i: -omegas[i]):
        k = free.index(min(free))
        free[k] += level_cpu[i]
    return max(free)


def run_sweep(pythonpath: str, kind: str, levels: int, workers: int) -> dict:
    lo, hi = RANGES[kind]
    env = dict(child_environment(0), PYTHONPATH=pythonpath)
    proc = subprocess.run([sys.executable, "-c", _CHILD, kind, str(lo), str(hi), str(levels), str(workers)],
                          capture_output=True, text=True, env=env, cwd=pythonpath)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def best_of(runs: list[dict]) -> dict:
    """The best wall time and the best CPU time of repeated runs (each its own minimum), the rest
    (areas, paths, per-level CPU: the minimum per level) from the runs."""
    out = dict(runs[0])
    out["wall"] = min(r["wall"] for r in runs)
    out["cpu"] = min(r["cpu"] for r in runs)
    out["errors"] = max(r["errors"] for r in runs)
    level_cpu = np.array([r["level_cpu"] for r in runs], dtype=float)      # NaN: not measured (2 workers)
    out["level_cpu"] = (np.nanmin(level_cpu, axis=0) if np.isfinite(level_cpu).any() else level_cpu[0]).tolist()
    return out


def export_tree(rev: str) -> pathlib.Path:
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench_sweep_base_"))
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "cdpr_stability"], capture_output=True, check=True,
                          env=child_environment(0))
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=arch.stdout, check=True, env=child_environment(0))
    return tmp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--levels", type=int, default=20)
    ap.add_argument("--baseline", default=DEFAULT_BASELINE)
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--kinds", default="pid,pd")
    args = ap.parse_args(argv)
    kinds = args.kinds.split(",")
    base = None if args.no_baseline else export_tree(args.baseline)
    hdr = (f"{'impl':<10} {'ctrl':<4} {'levels':>6} {'1 core s':>9} {'2 cores s':>10} {'2c/1c':>6} {'cpu 1c s':>8} "
           f"{'cpu 2c s':>8} {'cpu/level':>9} {'errors':>6}  traced: n, cpu s/level; rays: n, cpu s/level")
    print(hdr)
    print("-" * len(hdr))
    impls = [("current", str(ROOT))] + ([(f"@{args.baseline}", str(base))] if base else [])
    runs: dict = {}
    # the implementations alternate within each repetition: a change of the machine's load hits both
    for _ in range(args.repeat):
        for name, path in impls:
            for kind in kinds:
                for workers in (1, 2):
                    runs.setdefault((name, kind, workers), []).append(run_sweep(path, kind, args.levels, workers))
    res = {}
    for name, _path in impls:
        for kind in kinds:
            r1, r2 = best_of(runs[(name, kind, 1)]), best_of(runs[(name, kind, 2)])
            res[(name, kind)] = (r1, r2)
            print(f"{name:<10} {kind:<4} {args.levels:6d} {r1['wall']:9.2f} {r2['wall']:10.2f} "
                  f"{r2['wall'] / r1['wall']:6.2f} {r1['cpu']:8.2f} {r2['cpu']:8.2f} {r1['cpu'] / args.levels:9.3f} "
                  f"{r1['errors'] + r2['errors']:6d}  {_by_path(r1)}", flush=True)
    if base:
        print("-" * len(hdr))
        for kind in kinds:
            (c1, c2), (b1, b2) = res[("current", kind)], res[(f"@{args.baseline}", kind)]
            # the stability isoline of the levels both trace (a rays level's is the part the rays verified)
            both = [(a, b) for a, b, pa, pb in zip(c2["areas"], b2["areas"], c2["paths"], b2["paths"])
                    if pa == pb == "traced"]
            dA = max((abs(a - b) / abs(b) for a, b in both), default=float("nan"))
            print(f"{kind}: speed-up vs @{args.baseline}: wall 1 core {b1['wall'] / c1['wall']:.2f}x, 2 cores "
                  f"{b2['wall'] / c2['wall']:.2f}x, CPU {b1['cpu'] / c1['cpu']:.2f}x; max relative area difference "
                  f"{dA:.1e} ({len(both)} levels traced by both)")
    print("-" * len(hdr))
    for (name, kind), (r1, _r2) in res.items():
        om = np.linspace(*RANGES[kind], args.levels)
        print(f"{name:<10} {kind:<4}: on 2 dedicated cores (the pool's order, per-level CPU) "
              f"{makespan(r1['level_cpu'], om):.2f} s")
    print("-" * len(hdr))
    print("time vs levels (current, 2 cores):")
    for kind in kinds:
        pts = []
        for lv in (5, 10, args.levels):
            best = best_of([run_sweep(str(ROOT), kind, lv, 2) for _ in range(args.repeat)])
            pts.append(f"{lv} -> {best['wall']:.2f} s")
        print(f"  {kind}: " + ", ".join(pts))
    print(f"best of {args.repeat} (implementations alternated); wall time of sweep_omega0 (process pool start "
          f"included, interpreter start not); CPU: this process and the pool's workers (RUSAGE_CHILDREN), per "
          f"level on 1 core")
    if base:
        shutil.rmtree(base, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
