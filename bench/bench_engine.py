#!/usr/bin/env python3
"""Engine benchmark: our continuation engine vs AUTO-07p (bifpy) on the same models, same process run.

    PYTHONPATH=. .venv/bin/python bench/bench_engine.py [--repeat 3] [--no-auto]

Two references, each its own table of the same runs:
  * bifpy's Python API (bifpy.auto.run / restart, bench/bifpy_api.py): AUTO-07p calling the *same
    Python model* as ours back through ctypes, in bifpy's worker subprocess -- the package as a
    Python user runs it, and the comparison issue 4 names ("the ratio to bifpy on the same model");
  * AUTO-07p's own executable linked with a *Fortran* version of the model (bench/auto/*.f90,
    autorun.py; bifpy's transpile=True route without its per-call compile): the engine in Fortran
    and the model compiled -- the strictest reference.
Rows:
  (a) 300-point equilibrium runs: Brusselator (b free) and the CDPR PID ray along +x (x_r free);
  (b) the closed two-parameter curves in (x_r, y_r): PID Hopf curve, PD fold curve, both tools with
      tolerances 1e-10: at the same step limit (max_step = DSMAX = 0.005, compare_auto's setting),
      and each at its fastest step limit (ours: the default max_step 0.1; AUTO: the fastest of
      DSMAX 0.005 / 0.02 / 0.05 / 0.1), plus ours at the MatCont default tolerances (1e-6);
  (c) cost growth: closed-curve time vs number of points (max_step varied);
  (d) limit cycles: the Brusselator's periodic orbits from its Hopf point to b = 3.05 (c.bru.2), and
      the same run at AUTO's step limit (max_step = DSMAX sqrt(M), M the number of mesh nodes: AUTO
      measures the cycle by its L2 norm over the period); below the tables both tools' CPU times.
Columns: time (best of --repeat), points, ms/point, and the ratio ours/AUTO of the whole run and
per point, AUTO timed in the same run (executable wall time, process start included; the one-off
gfortran compile is not). AUTO's constants are those of bench/auto/ with NMX / STOP / RL changed
where a 300-point run is wanted. No assertion on times anywhere (this is a report).
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import autorun  # noqa: E402
import bifpy_api  # noqa: E402
import models  # noqa: E402
import ours  # noqa: E402


def _auto_text(name: str, **changes) -> str:
    text = (autorun.AUTO_DIR / f"c.{name}").read_text()
    for key, val in changes.items():
        if val is None:     # drop the line (e.g. STOP)
            text = re.sub(rf"^{key}\s*=.*$", "", text, flags=re.M)
        elif re.search(rf"\b{key}\s*=", text):
            text = re.sub(rf"\b{key}\s*=\s*[^,\n]+", f"{key} = {val}", text)
        else:
            text += f"\n{key} = {val}\n"
    return text


def auto_run_text(am: autorun.AutoModel, tag: str, text: str, restart_from: str | None = None) -> autorun.RunResult:
    """Like AutoModel.run, with the constants given as text (written to fort.2)."""
    wd = am.dir / tag
    wd.mkdir()
    (wd / "fort.2").write_text(text)
    if restart_from is not None:
        shutil.copy(am.runs[restart_from].workdir / "fort.8", wd / "fort.3")
    t0 = time.perf_counter()
    proc = subprocess.run([str(am.exe)], cwd=wd, capture_output=True, text=True, env=autorun._TOOL_ENV)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"AUTO run {tag} failed:\n{proc.stdout}\n{proc.stderr}")
    cols, rows = autorun.parse_fort7(wd / "fort.7")
    res = autorun.RunResult(tag, rows, wall, float("nan"), proc.stdout, wd, cols)
    am.runs[tag] = res
    return res


AUTO_DSMAX = (0.005, 0.02, 0.05, 0.1)


def _dsmax_of(auto: dict, kind: str) -> str:
    """The DSMAX of AUTO's fastest closed-curve run."""
    bestrun = auto[f"{kind}curvebest"]
    return next(f"{ds:g}" for ds in AUTO_DSMAX if auto[f"{kind}curve{ds:g}"] is bestrun)


def _children_cpu() -> float:
    """User + system CPU seconds of the finished child processes (AUTO's executable) so far."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def best_cpu(fn, repeat):
    """``(result, best wall s, best CPU s)`` of ``repeat`` calls (CPU: this process's ``process_time``)."""
    out, wall, cpu = None, math.inf, math.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    return out, wall, cpu


def best(fn, repeat):
    out, tmin = None, float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        tmin = min(tmin, time.perf_counter() - t0)
    return out, tmin


def _bifpy_runs(repeat: int) -> dict:
    """The runs of the AUTO columns through bifpy's Python API (bifpy_api.py): key -> (wall s, points,
    note), fastest of ``repeat``."""
    def fastest(fn):
        return min((fn()[:2] for _ in range(repeat)), key=lambda r: r[0])

    out = {"bru300": fastest(bifpy_api.brusselator_300), "bru2": fastest(lambda: bifpy_api.brusselator_300(nmx=2)),
           "pid300": fastest(bifpy_api.cdpr_ray_300), "pid2": fastest(lambda: bifpy_api.cdpr_ray_300(nmx=2))}
    hb = bifpy_api.brusselator_hopf()
    out["brulc"] = fastest(lambda: bifpy_api.brusselator_cycles(hb))
    for kind in ("pid", "pd"):
        m, start = bifpy_api.cdpr_start(kind)
        runs = {ds: fastest(lambda ds=ds: bifpy_api.cdpr_closed_curve(m, start, ds)) for ds in AUTO_DSMAX}
        for ds, r in runs.items():
            out[f"{kind}curve{ds:g}"] = (*r, "")
        ds_best = min(runs, key=lambda ds: runs[ds][0])
        out[f"{kind}curvebest"] = (*runs[ds_best], f"DSMAX {ds_best:g}")
    return {k: v if len(v) == 3 else (*v, "") for k, v in out.items()}


def _table(title: str, name: str, rows: list, ref: dict, repeat: int, growth: bool) -> None:
    """One table: our rows, and where ``ref`` has the row's key, the reference run and the ratios;
    ``growth``: with the rows compared with nothing (section (c))."""
    hdr = (f"{'section':<17} {'run':<56} {'ours ms':>9} {'pts':>5} {'ms/pt':>7} {name + ' ms':>9} {'pts':>5} "
           f"{'ms/pt':>7} {'ratio':>6} {'ratio/pt':>8}")
    print(f"\n{title}; best of {repeat}; ratio = ours / {name} (whole run), ratio/pt = per point; "
          f"{name} = wall time of the run (process start included)")
    print(hdr)
    print("-" * len(hdr))
    for sec, what, t, n, key in rows:
        r = ref.get(key) if key is not None else None
        if (key is not None and r is None) or (key is None and not growth):
            continue
        label = f"{what} vs {r[2]}" if r is not None and r[2] else what
        line = f"{sec:<17} {label:<56} {1e3 * t:9.2f} {n:5d} {1e3 * t / n:7.3f}"
        if r is not None:
            ta, na = r[0], r[1]
            line += f" {1e3 * ta:9.2f} {na:5d} {1e3 * ta / na:7.3f} {t / ta:6.2f} {(t / n) / (ta / na):8.2f}"
        print(line)
    print("-" * len(hdr))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-auto", action="store_true")
    args = ap.parse_args(argv)
    import cdpr_stability.continuation as cont

    rows = []   # (section, what, ours_s, ours_pts, key of the AUTO / bifpy run compared with, or None)
    auto = {}
    auto_cpu = {}   # (d): CPU seconds of AUTO's executable, best of the repeats
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench_engine_"))
    ams = []
    if not args.no_auto:
        try:
            bru = autorun.AutoModel("bru", tmp)
            cd = autorun.AutoModel("cdpr", tmp)
            ams += [bru, cd]
            auto["bru300"] = min((auto_run_text(bru, f"bru300_{i}", _auto_text("bru", NMX=300, RL1=1e9, DSMAX=0.05))
                                  for i in range(args.repeat)), key=lambda r: r.wall_s)
            auto["pid300"] = min((auto_run_text(cd, f"pid300_{i}", _auto_text("cdpr_pid", NMX=300, STOP=None, DSMAX=0.002,
                                                                              RL1=1e9))
                                  for i in range(args.repeat)), key=lambda r: r.wall_s)
            # AUTO's fixed cost (process start, set-up, first point): the same runs stopped at 2 points
            auto["bru2"] = min((auto_run_text(bru, f"bru2_{i}", _auto_text("bru", NMX=2, RL1=1e9, DSMAX=0.05))
                                for i in range(args.repeat)), key=lambda r: r.wall_s)
            auto["pid2"] = min((auto_run_text(cd, f"pid2_{i}", _auto_text("cdpr_pid", NMX=2, STOP=None, DSMAX=0.002,
                                                                          RL1=1e9))
                                for i in range(args.repeat)), key=lambda r: r.wall_s)
            bru.run("bru")      # the HB the cycles restart from
            # (d): also the executable's CPU time (user + sys of the child process), best of the repeats
            lc_runs = []
            for i in range(args.repeat):
                c0 = _children_cpu()
                lc_runs.append(auto_run_text(bru, f"brulc_{i}", _auto_text("bru.2"), restart_from="bru"))
                auto_cpu["brulc"] = min(auto_cpu.get("brulc", math.inf), _children_cpu() - c0)
            auto["brulc"] = min(lc_runs, key=lambda r: r.wall_s)
            for kind in ("pid", "pd"):
                name = f"cdpr_{kind}"
                cd.run(name)
                for ds in AUTO_DSMAX:
                    halves = [min((auto_run_text(cd, f"{name}{half}_{ds}_{i}", _auto_text(f"{name}{half}", DSMAX=ds),
                                                 restart_from=name) for i in range(args.repeat)),
                                  key=lambda r: r.wall_s) for half in (".2", ".3")]
                    r2, r3 = halves
                    auto[f"{kind}curve{ds:g}"] = autorun.RunResult(f"{name}.2+3", r2.rows + r3.rows,
                                                                   r2.wall_s + r3.wall_s, float("nan"), "",
                                                                   r2.workdir, r2.columns)
                auto[f"{kind}curvebest"] = min((auto[f"{kind}curve{ds:g}"] for ds in AUTO_DSMAX),
                                               key=lambda r: r.wall_s)
        except autorun.AutoUnavailable as exc:
            print(f"AUTO not available ({exc}); ours only", file=sys.stderr)

    bif = {}    # the same runs through bifpy's Python API: key -> (wall s, points) of the fastest repeat
    if not args.no_auto:
        try:
            bif.update(_bifpy_runs(args.repeat))
        except bifpy_api.BifpyUnavailable as exc:
            print(f"bifpy not available ({exc}); no bifpy table", file=sys.stderr)

    # AUTO wrote its fort.* files just now: flush them, so that the kernel's write-back does not run
    # during our timings (it cost the first rows up to 40 % here)
    os.sync()
    time.sleep(0.5)
    # (a) 300-point equilibrium runs: ~15-30 ms each, so more repeats for the same robustness
    eq_repeat = max(args.repeat, 10)
    m = models.brusselator()
    pb = ours._problem(cont, m, "b")
    st = cont.ContinuationSettings(max_points=300, max_step=0.05, init_step=0.01, fun_tol=1e-10, var_tol=1e-10)
    br, t = best(lambda: cont.continue_equilibrium(pb, free="b", settings=st), eq_repeat)
    rows.append(("(a) EQ 300 pts", "Brusselator, b free", t, len(br), "bru300"))
    br2, t2 = best(lambda: cont.continue_equilibrium(pb, free="b", settings=st.copy(max_points=2)), eq_repeat)
    marginal = [("Brusselator", t, t2, len(br), "bru")]
    mp = models.cdpr("pid")
    pbp = ours._problem(cont, mp, "x_r")
    st = cont.ContinuationSettings(max_points=300, max_step=0.002, init_step=0.002, fun_tol=1e-10, var_tol=1e-10)
    br, t = best(lambda: cont.continue_equilibrium(pbp, free="x_r", settings=st), eq_repeat)
    rows.append(("(a) EQ 300 pts", "CDPR PID ray +x, x_r free", t, len(br), "pid300"))
    br2, t2 = best(lambda: cont.continue_equilibrium(pbp, free="x_r", settings=st.copy(max_points=2)), eq_repeat)
    marginal.append(("CDPR PID ray", t, t2, len(br), "pid"))

    # (b) closed curves
    starts = {}
    for kind, first in (("pid", "H"), ("pd", "LP")):
        mk = models.cdpr(kind)
        brk, _ = ours._eq(mk, "x_r", (-0.1, 0.3), max_step=0.01, init_step=0.002)
        starts[kind] = (mk, ours._problem(cont, mk, ["x_r", "y_r"]), ours._first(brk, first))

    def curve(kind, **kw):
        mk, pbk, sp = starts[kind]
        fn = cont.continue_hopf_curve if kind == "pid" else cont.continue_fold_curve
        s = cont.ContinuationSettings(max_points=4000, **kw)
        return fn(pbk, sp, free=("x_r", "y_r"), settings=s, both_directions=True)

    labels = {"pid": "CDPR PID Hopf curve", "pd": "CDPR PD fold curve"}
    tight = dict(init_step=0.002, locate_tol=1e-12, fun_tol=1e-10, var_tol=1e-10)
    for kind in ("pid", "pd"):
        c, t = best(lambda: curve(kind, max_step=0.005, **tight), args.repeat)
        assert c.closed, c.message
        rows.append(("(b) closed curve", f"{labels[kind]}, both step <= 0.005", t, len(c), f"{kind}curve0.005"))
        c, t = best(lambda: curve(kind, **tight), args.repeat)
        assert c.closed, c.message
        rows.append(("(b) closed curve", f"{labels[kind]}, fastest", t, len(c), f"{kind}curvebest"))
        c, t = best(lambda: curve(kind), args.repeat)
        rows.append(("(b) closed curve", f"{labels[kind]}, MatCont tolerances", t, len(c), f"{kind}curvebest"))

    # (c) cost growth
    for kind in ("pid", "pd"):
        for ms in (0.2, 0.1, 0.05, 0.02, 0.01, 0.005):
            c, t = best(lambda: curve(kind, max_step=ms), args.repeat)
            rows.append(("(c) growth", f"{labels[kind]}, max_step {ms:g}{'' if c.closed else ' (open!)'}", t, len(c),
                         None))

    # (d) limit cycles: the Brusselator's from its Hopf point (c.bru.2: NTST 40, NCOL 4, to b = 3.05, UZ at 2.5, 3)
    hb = ours._first(cont.continue_equilibrium(pb, free="b", settings=cont.ContinuationSettings(
        max_points=300, max_step=0.05, init_step=0.01, fun_tol=1e-10, var_tol=1e-10, bounds={"b": (0.0, 3.0)})), "H")
    st_lc = cont.ContinuationSettings(max_points=300, max_step=0.3, init_step=0.01, fun_tol=1e-10, var_tol=1e-10,
                                      bounds={"b": (0.0, 3.05)},
                                      user_functions={"b2.5": lambda x, p: p[0] - 2.5, "b3": lambda x, p: p[0] - 3.0})
    lc, t, lc_cpu = best_cpu(lambda: cont.continue_limit_cycles(pb, hb, free="b", settings=st_lc, ntst=40, ncol=4),
                             args.repeat)
    rows.append(("(d) limit cycles", "Brusselator cycles from H to b = 3.05, NTST 40", t, len(lc), "brulc"))
    # the same run at AUTO's step limit: DSMAX = 0.1 bounds AUTO's arclength, in which the cycle counts
    # by its L2 norm over the period, ~ |U| / sqrt(M) for our Euclidean norm of the M node values
    ms_auto = 0.1 * math.sqrt(40 * 4 + 1)
    lc_a, t_a, lc_a_cpu = best_cpu(lambda: cont.continue_limit_cycles(
        pb, hb, free="b", settings=st_lc.copy(max_step=ms_auto), ntst=40, ncol=4), args.repeat)
    rows.append(("(d) limit cycles", f"the same, max_step {ms_auto:.2f} (AUTO's DSMAX in its norm)", t_a, len(lc_a),
                 "brulc"))
    lc_uz = [(lc.points[sp.index].p[0], lc.points[sp.index].data["period"]) for sp in lc.special_points
             if sp.kind.value == "UZ"]

    native = {}     # AUTO-07p's own executable, Fortran model: key -> (wall s, points, note)
    for key, r in auto.items():
        native[key] = (r.wall_s, r.n_points, f"DSMAX {_dsmax_of(auto, key[:-9])}" if key.endswith("curvebest") else "")
    _table("ours vs bifpy's Python API (bifpy.auto.run / restart: AUTO-07p calling the same Python model as ours, "
           "JAC = 1 with our one-pass Jacobian)", "bifpy", rows, bif, args.repeat, False)
    _table("ours vs AUTO-07p's own executable on a Fortran version of the model (bench/auto/*.f90: bifpy's "
           "transpile=True route without its compile)", "AUTO", rows, native, args.repeat, True)
    print("(b) AUTO / bifpy = runs .2 + .3 of compare_auto (the two halves of the closed curve), EPSL = EPSU = 1e-10, "
          "at DSMAX 0.005 (first row) or its fastest DSMAX (other rows); ours with fun_tol = var_tol = 1e-10 except "
          "the 'MatCont tolerances' row (1e-6).\nAt different step limits the tools take different numbers of "
          "points: the whole-curve ratio is the comparison, per point is for information.")
    for name, ref in (("bifpy", bif), ("AUTO", native)):
        for what, t, t2, n, key in marginal:
            r300, r2 = ref.get(f"{key}300"), ref.get(f"{key}2")
            if r300 is None or r2 is None:
                continue
            ours_pt = (t - t2) / (n - 2)
            ref_pt = (r300[0] - r2[0]) / (r300[1] - r2[1])
            print(f"(a) {what}: fixed cost (a 2-point run) ours {1e3 * t2:.2f} ms, {name} {1e3 * r2[0]:.2f} ms; "
                  f"per further point ours {1e6 * ours_pt:.1f} us, {name} {1e6 * ref_pt:.1f} us, "
                  f"ratio {ours_pt / ref_pt:.2f}")
    cpu_auto = auto_cpu.get("brulc")
    line = (f"(d) CPU time, best of {args.repeat}: ours {1e3 * lc_cpu:.1f} ms ({1e3 * lc_cpu / len(lc):.3f} ms/pt; at "
            f"max_step {ms_auto:.2f}: {1e3 * lc_a_cpu:.1f} ms, {len(lc_a)} pts)")
    if cpu_auto is not None and "brulc" in auto:
        na = auto["brulc"].n_points
        line += (f", AUTO's executable {1e3 * cpu_auto:.1f} ms ({1e3 * cpu_auto / na:.3f} ms/pt): ratio "
                 f"{lc_cpu / cpu_auto:.2f}, per point {(lc_cpu / len(lc)) / (cpu_auto / na):.2f}; at max_step "
                 f"{ms_auto:.2f}: {lc_a_cpu / cpu_auto:.2f}, per point {(lc_a_cpu / len(lc_a)) / (cpu_auto / na):.2f}")
    print(line)
    print("(d) periods at the UZ points (b, T): " + ", ".join(f"({b:.12g}, {T:.15g})" for b, T in lc_uz))
    for am in ams:
        am.cleanup()
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
