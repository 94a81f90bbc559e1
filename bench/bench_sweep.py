#!/usr/bin/env python3
"""ω0-sweep benchmark: :func:`cdpr_stability.domain.sweep.sweep_omega0` on 1 and 2 worker processes.

    PYTHONPATH=. .venv/bin/python bench/bench_sweep.py [--repeat 3] [--levels 20] [--baseline REV | --no-baseline]

For each controller (PID: ω0 in [0.2, 0.65], PD: [0.1, 1.0], ``--levels`` equally spaced levels):
wall time of the whole sweep on 1 and 2 workers (best of ``--repeat``), the 2-core/1-core ratio, the
summed per-level compute time and the time per level; then the wall time vs the number of levels
(2 workers).  ``--baseline REV`` (default: 8c4b04f, the tree before the engine speed-ups of this
series) exports ``cdpr_stability/`` at that commit with ``git archive`` into a temporary directory
and times the same sweep there in a subprocess, in the same run (no assertion on times: a report).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

from cdpr_stability.rosenv import child_environment

ROOT = pathlib.Path(__file__).resolve().parents[1]
RANGES = {"pid": (0.2, 0.65), "pd": (0.1, 1.0)}
DEFAULT_BASELINE = "8c4b04f"

_CHILD = r"""
import json, sys, time
import numpy as np
from cdpr_stability.domain import sweep as sw
from cdpr_stability.model import CDPRParams
kind, lo, hi, levels, workers, repeat = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])
om = np.linspace(lo, hi, levels)
best = None
for _ in range(repeat):
    t0 = time.perf_counter()
    out = sw.sweep_omega0(CDPRParams(), kind, om, max_workers=workers)
    wall = time.perf_counter() - t0
    if best is None or wall < best[0]:
        best = (wall, sum(r.get("elapsed_s", 0.0) for r in out), sum("error" in r for r in out),
                [float(r.get("area", float("nan"))) for r in out])
print(json.dumps({"wall": best[0], "cpu": best[1], "errors": best[2], "areas": best[3]}))
"""


def run_sweep(pythonpath: str, kind: str, levels: int, workers: int, repeat: int) -> dict:
    lo, hi = RANGES[kind]
    env = dict(child_environment(0), PYTHONPATH=pythonpath)
    proc = subprocess.run([sys.executable, "-c", _CHILD, kind, str(lo), str(hi), str(levels), str(workers), str(repeat)],
                          capture_output=True, text=True, env=env, cwd=pythonpath)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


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
    hdr = f"{'impl':<10} {'ctrl':<4} {'levels':>6} {'1 core s':>9} {'2 cores s':>10} {'2c/1c':>6} {'cpu s':>7} {'s/level':>8} {'errors':>6}"
    print(hdr)
    print("-" * len(hdr))
    res = {}
    impls = [("current", str(ROOT))] + ([(f"@{args.baseline}", str(base))] if base else [])
    for name, path in impls:
        for kind in kinds:
            r1 = run_sweep(path, kind, args.levels, 1, args.repeat)
            r2 = run_sweep(path, kind, args.levels, 2, args.repeat)
            res[(name, kind)] = (r1, r2)
            print(f"{name:<10} {kind:<4} {args.levels:6d} {r1['wall']:9.2f} {r2['wall']:10.2f} {r2['wall'] / r1['wall']:6.2f} "
                  f"{r1['cpu']:7.2f} {r1['cpu'] / args.levels:8.3f} {r1['errors'] + r2['errors']:6d}", flush=True)
    if base:
        print("-" * len(hdr))
        for kind in kinds:
            (c1, c2), (b1, b2) = res[("current", kind)], res[(f"@{args.baseline}", kind)]
            dA = max(abs(a - b) / abs(b) for a, b in zip(c2["areas"], b2["areas"]))
            print(f"{kind}: speed-up vs @{args.baseline}: 1 core {b1['wall'] / c1['wall']:.2f}x, 2 cores "
                  f"{b2['wall'] / c2['wall']:.2f}x; max relative area difference {dA:.1e}")
    print("-" * len(hdr))
    print("time vs levels (current, 2 cores):")
    for kind in kinds:
        pts = []
        for lv in (5, 10, args.levels):
            pts.append(f"{lv} -> {run_sweep(str(ROOT), kind, lv, 2, args.repeat)['wall']:.2f} s")
        print(f"  {kind}: " + ", ".join(pts))
    print(f"best of {args.repeat}; wall time of sweep_omega0 (process pool start included, interpreter start not)")
    if base:
        shutil.rmtree(base, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
