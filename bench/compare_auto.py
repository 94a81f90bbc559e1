#!/usr/bin/env python3
"""Side-by-side benchmark: AUTO-07p (via bifpy) vs our continuation engine, same models.

    bash bench/setup_auto.sh                 # once: gfortran + bifpy (compiles AUTO-07p)
    .venv/bin/python bench/compare_auto.py   # prints one table, writes bench/results/auto_reference.json

Models: Brusselator (Hopf; its periodic orbits: the period at b = 2.5 and 3, against a simulation
too), Lorenz (BP, Hopf), CDPR closed loop PID (Hopf; Hopf curve in (x_r, y_r))
and PD (fold; fold curve in (x_r, y_r)). AUTO runs the equation/constants files in bench/auto/ in
temporary directories; "ours" goes through the adapters in bench/ours.py. See bench/README.md.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import pathlib
import platform
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import autorun  # noqa: E402
import models  # noqa: E402
import ours  # noqa: E402

TOL = 1e-6
RAYS = (30, 60, 90, 120, 150, 180, -150, -120, -90, -60, -30)


@dataclass
class Case:
    model: str
    kind: str            # what AUTO computed: "EQ" (1 free parameter), "H curve" / "LP curve" (ISW=2)
    qid: str             # quantity id, shared with bench/ours.py
    auto: float
    run: autorun.RunResult
    info: dict = field(default_factory=dict)
    exact: float | None = None


# ============================================================================ AUTO side
def simulated_period(b: float, a: float = 1.0) -> float:
    """Period of the Brusselator's attracting cycle at ``b`` by a long solve_ivp run (DOP853, rtol 1e-13):
    the mean spacing of the last upward crossings of x = a (an independent reference for the cycles)."""
    from scipy.integrate import solve_ivp

    def rhs(t, u):
        x, y = u
        return [a - (b + 1.0) * x + x * x * y, b * x - x * x * y]

    def crossing(t, u):
        return u[0] - a
    crossing.direction = 1
    sol = solve_ivp(rhs, (0.0, 600.0), [a, 2.0], rtol=1e-13, atol=1e-13, events=crossing, method="DOP853")
    return float(np.mean(np.diff(sol.t_events[0][-20:])))


def auto_brusselator(tmp):
    am = autorun.AutoModel("bru", tmp)
    r = am.run("bru")
    hb = r.special("HB")[0]
    r2 = am.run("bru.2", restart_from="bru")          # periodic orbits from the HB (IPS = 2)
    cases = [Case("brusselator", "EQ", "HB b", hb.values["b"], r, exact=2.0)]
    for row in r2.special("UZ"):
        b = round(row.values["b"], 6)
        cases.append(Case("brusselator", "LC", f"T at b={b:g}", row.values["T"], r2, info={"b": b},
                          exact=simulated_period(b)))
    return am, cases


def auto_lorenz(tmp):
    am = autorun.AutoModel("lor", tmp)
    r1 = am.run("lor")
    r2 = am.run("lor.2", restart_from="lor")
    bp = r1.special("BP")[0]
    hb = r2.special("HB")[0]
    s, be = 10.0, 8.0 / 3.0
    return am, [Case("lorenz", "EQ", "BP r", bp.values["r"], r1, exact=1.0),
                Case("lorenz", "EQ", "HB r", hb.values["r"], r2, exact=s * (s + be + 3) / (s - be - 1))]


def _angle(v) -> float:
    return math.degrees(math.atan2(v["y_r"], v["x_r"]))


def _nearest_ray(a: float) -> int | None:
    for ray in RAYS:
        if abs(math.remainder(a - ray, 360.0)) < 1e-4:
            return ray
    return None


def auto_cdpr(kind: str, tmp):
    am = autorun.AutoModel("cdpr", tmp)
    name = f"cdpr_{kind}"
    r1 = am.run(name)                                   # +x ray
    r4 = am.run(f"{name}.4")                            # +y ray
    first = "HB" if kind == "pid" else "LP"
    ycode = "HB" if kind == "pid" else "BP"
    sp = r1.special(first)[0]
    spy = r4.special(ycode)[0]
    curve = "H curve" if kind == "pid" else "LP curve"
    cases = [Case(name, "EQ", f"{first} x_r (+x ray)", sp.values["x_r"], r1, info={"state": sp.values}),
             Case(name, "EQ", f"{ycode} y_r (+y ray)", spy.values["y_r"], r4, info={"state": spy.values})]
    r2 = am.run(f"{name}.2", restart_from=name)        # two-parameter curve, one half
    r3 = am.run(f"{name}.3", restart_from=name)        # the other half
    # one "run" for the whole closed curve: time and points of runs 2 + 3
    both = autorun.RunResult(f"{name}.2+3", r2.rows + r3.rows, r2.wall_s + r3.wall_s,
                             r2.auto_total_s + r3.auto_total_s, "", r2.workdir, r2.columns)
    seen = set()
    for r in (r2, r3):
        for row in r.special("UZ", "EP"):
            if row.ty == "EP" and row.label <= 2:
                continue
            ray = _nearest_ray(_angle(row.values))
            if ray is None or ray in seen:
                continue
            seen.add(ray)
            cases.append(Case(name, curve, f"|q_r| at {ray}deg", math.hypot(row.values["x_r"], row.values["y_r"]),
                              both, info={"x_r": row.values["x_r"], "y_r": row.values["y_r"], "run": r.name}))
    cases.sort(key=lambda c: (c.kind, RAYS.index(int(c.qid.split()[2][:-3])) if c.qid.startswith("|q_r|") else -1))
    # closure: both halves end on the -x side at y_r = 0
    e2, e3 = r2.rows[-1].values, r3.rows[-1].values
    closure = math.hypot(e2["x_r"] - e3["x_r"], e2["y_r"] - e3["y_r"])
    for r in (r2, r3):
        for row in r.special("CP", "GH"):
            a = _angle(row.values)
            tag = f"{row.ty} ({a:.0f}deg)"
            if any(c.qid.startswith(tag) for c in cases):
                continue
            for coord in ("x_r", "y_r"):
                cases.append(Case(name, curve, f"{tag} {coord}", row.values[coord], both,
                                  info={"angle": a, "x_r": row.values["x_r"], "y_r": row.values["y_r"], "run": r.name}))
    codim2 = sorted({c.qid.rsplit(" ", 1)[0] for c in cases if c.qid[:2] in ("CP", "GH")})
    return am, cases, {"closure_distance": closure, "curve_points": both.n_points, "codim2_found": codim2}


def bifpy_python_api_brusselator() -> tuple[float, float]:
    """The same Brusselator run through bifpy's own Python API (auto.run, ctypes callbacks)."""
    from bifpy import auto

    def equation(u, p):
        b, a = p[0], p[1]
        return [a - (b + 1) * u[0] + u[0] ** 2 * u[1], b * u[0] - u[0] ** 2 * u[1]]

    def stpnt(u, p, t):
        p[0], p[1] = 0.5, 1.0
        u[0], u[1] = 1.0, 0.5

    settings = dict(ips=auto.IPS_EQUILIBRIUM, ndim=2, npar=2, nmx=200, ntst=20, ncol=4, iad=3, ilp=1, isp=1, iads=1,
                    itmx=8, itnw=7, nwtn=3, jac=0, ds=0.01, dsmin=1e-5, dsmax=0.05, rl0=0.0, rl1=3.0, a0=0.0,
                    a1=100.0, epsl=1e-10, epsu=1e-10, epss=1e-8)
    t0 = time.perf_counter()
    res = auto.run(equation, stpnt, settings, icu=[1])
    dt = time.perf_counter() - t0
    hb = [pt for pt in res.branches[0].points if pt.label and pt.point_type_code == 3]
    return float(hb[0].parameters[0]), dt


# ============================================================================ model check
def check_fortran_vs_python(am: autorun.AutoModel, kind: str, n_states: int, samples: int = 5) -> dict:
    """Evaluate cdpr.f90's FUNC (with Jacobians) and the Python model at random states."""
    m = models.cdpr(kind)
    rng = np.random.default_rng(20260)
    worst = {"f": 0.0, "jac_x": 0.0, "jac_p": 0.0}
    ix = [m.param_names.index(n) for n in ("x_r", "y_r")]
    for _ in range(samples):
        x = rng.uniform(-0.25, 0.25, n_states)
        p = m.p0.copy()
        p[ix] = rng.uniform(-0.2, 0.2, 2)
        par = np.array(models.cdpr_auto_par(kind))
        par[:2] = p[ix]
        f, dfdu, dfdp = autorun.evaluate_func(am, n_states, x, par)
        worst["f"] = max(worst["f"], float(np.max(np.abs(np.array(f) - m.f(x, p)))))
        worst["jac_x"] = max(worst["jac_x"], float(np.max(np.abs(np.array(dfdu) - m.jac_x(x, p)))))
        scale = np.maximum(1.0, np.abs(m.jac_p(x, p)))
        worst["jac_p"] = max(worst["jac_p"], float(np.max(np.abs(np.array(dfdp)[:, :9] - m.jac_p(x, p)) / scale)))
    return worst


def eig_check(case: Case, kind: str) -> float | None:
    """At AUTO's special point: max |Re| of the critical eigenvalue(s) of the Python model's Jacobian."""
    try:
        m = models.cdpr(kind)
    except Exception:
        return None
    v = case.info.get("state")
    if not v:
        return None
    names = ["x", "y", "xdot", "ydot", "Ix", "Iy"][: m.x0.size]
    x = np.array([v[n] for n in names])
    p = m.p0.copy()
    for n in ("x_r", "y_r"):
        if n in v:
            p[m.param_names.index(n)] = v[n]
    ev = np.linalg.eigvals(m.jac_x(x, p))
    return float(np.min(np.abs(ev.real)))


# ============================================================================ table
def fmt_t(s):
    return "-" if s is None or not math.isfinite(s) else f"{1e3 * s:9.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default=str(HERE / "results" / "auto_reference.json"))
    ap.add_argument("--no-ours", action="store_true", help="AUTO side only")
    ap.add_argument("--models", default="brusselator,lorenz,cdpr_pid,cdpr_pd")
    args = ap.parse_args(argv)
    wanted = args.models.split(",")

    try:
        autorun.bifpy_lib()
    except autorun.AutoUnavailable as exc:
        print(f"AUTO not available: {exc}", file=sys.stderr)
        return 2

    import tempfile
    tmproot = pathlib.Path(tempfile.mkdtemp(prefix="compare_auto_"))
    cases: list[Case] = []
    notes: list[str] = []
    report = {"generated": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "bifpy": _version("bifpy"), "gfortran": _gfortran(), "python": platform.python_version(),
              "tolerance": TOL, "models": {}}
    compile_s = {}
    builders = {"brusselator": auto_brusselator, "lorenz": auto_lorenz,
                "cdpr_pid": lambda t: auto_cdpr("pid", t), "cdpr_pd": lambda t: auto_cdpr("pd", t)}
    ams = []
    for name in wanted:
        out = builders[name](tmproot)
        am, cs = out[0], out[1]
        ams.append(am)
        compile_s[name] = am.compile_s
        cases += cs
        entry = {"compile_s": am.compile_s, "runs": {}, "quantities": {}}
        for rn, r in am.runs.items():
            entry["runs"][rn] = {"wall_s": r.wall_s, "auto_total_time_s": r.auto_total_s, "n_points": r.n_points,
                                 "special_points": [{"type": row.ty, "TY": row.itp, "label": row.label, "pt": row.pt,
                                                     "values": row.values} for row in r.rows if row.label > 0]}
        for c in cs:
            entry["quantities"][c.qid] = {"value": c.auto, "kind": c.kind, **({"exact": c.exact} if c.exact else {}),
                                          **{k: v for k, v in c.info.items() if k != "state"}}
        if name.startswith("cdpr"):
            kind = name.split("_")[1]
            entry.update(out[2])
            try:
                entry["fortran_vs_python"] = chk = check_fortran_vs_python(am, kind, 6 if kind == "pid" else 4)
                notes.append(f"{name}: cdpr.f90 FUNC vs cdpr_stability.model at 5 random states: max |df| = "
                             f"{chk['f']:.1e}, |d jac_x| = {chk['jac_x']:.1e}, |d jac_p|(rel) = {chk['jac_p']:.1e}")
                for c in cs:
                    if c.kind == "EQ":
                        e = eig_check(c, kind)
                        if e is not None:
                            c.info["python_min_abs_re_eig"] = e
                            notes.append(f"{name}: at AUTO's {c.qid} = {c.auto:.10f} the Python Jacobian has "
                                         f"min |Re(eig)| = {e:.1e} (critical eigenvalue on the axis)")
            except Exception as exc:
                notes.append(f"{name}: Fortran-vs-Python check skipped: {exc!r}")
            notes.append(f"{name}: curve halves (runs .2/.3) meet on the -x side within {out[2]['closure_distance']:.1e}"
                         f" ({out[2]['curve_points']} AUTO points)")
            notes.append(f"{name}: codim-2 points AUTO flagged on the curve: {', '.join(out[2]['codim2_found']) or 'none'}"
                         " -- AUTO's CP/GH detection is direction-dependent and incomplete here (the dihedral symmetry"
                         " implies 3 CP on the PD fold curve at 90/-30/-150 deg and 6 GH on the PID Hopf curve); the +y"
                         " ray rows give the 90 deg one")
        if name == "brusselator":
            try:
                v, dt = bifpy_python_api_brusselator()
                entry["bifpy_python_api_HB_b"] = v
                notes.append(f"brusselator: same run through bifpy's Python API (auto.run, Python callbacks, FD Jacobian):"
                             f" HB b = {v:.10f} in {1e3 * dt:.1f} ms")
            except Exception as exc:
                notes.append(f"brusselator: bifpy Python-API cross-check failed: {exc!r}")
        report["models"][name] = entry

    # ------------------------------------------------------------ ours
    ours_vals: dict[str, dict] = {}
    ours_err: dict[str, str] = {}
    for name in wanted:
        if args.no_ours:
            ours_err[name] = "skipped (--no-ours)"
            continue
        ids = {c.qid: c.info for c in cases if c.model == name}
        try:
            ours_vals[name] = ours.ADAPTERS[name](ids)
            if "_unavailable" in ours_vals[name]:
                ours_err[name] = ours_vals[name].pop("_unavailable")
        except ours.EngineUnavailable as exc:
            ours_err[name] = f"engine not available: {exc}"
        except Exception as exc:  # an engine failure must not hide the AUTO side
            ours_err[name] = f"engine error: {exc!r}"
            traceback.print_exc(file=sys.stderr)

    # ------------------------------------------------------------ print
    hdr = (f"{'model':<12} {'kind':<9} {'quantity':<22} {'AUTO':>17} {'ours':>17} {'|diff|':>9} "
           f"{'AUTO ms':>9} {'ours ms':>9} {'ratio':>7} {'AUTO ms/pt':>10} {'ours ms/pt':>10}")
    print(hdr)
    print("-" * len(hdr))
    n_ok = n_cmp = 0
    for c in cases:
        o = ours_vals.get(c.model, {}).get(c.qid)
        if o is None:
            why = ours_err.get(c.model, "not computed by the adapter")
            ostr, dstr, tstr, rstr, pstr = "-", "-", "-", "-", "-"
        else:
            ov, ot, on = o
            d = abs(ov - c.auto)
            n_cmp += 1
            n_ok += d <= TOL
            ostr, dstr = f"{ov:17.10f}", f"{d:9.1e}" + ("" if d <= TOL else "!")
            tstr, rstr = fmt_t(ot), f"{ot / c.run.wall_s:7.1f}"
            pstr = fmt_t(ot / max(on, 1))
        print(f"{c.model:<12} {c.kind:<9} {c.qid:<22} {c.auto:17.10f} {ostr:>17} {dstr:>9} "
              f"{fmt_t(c.run.wall_s)} {tstr:>9} {rstr:>7} {fmt_t(c.run.wall_s / max(c.run.n_points, 1)):>10} {pstr:>10}")
    print("-" * len(hdr))
    for name in wanted:
        if name in ours_err:
            print(f"ours [{name}]: {ours_err[name]}")
    if n_cmp:
        print(f"ours vs AUTO: {n_ok}/{n_cmp} quantities within {TOL:g}")
    for c in cases:
        if c.exact is not None:
            mine = ours_vals.get(c.model, {}).get(c.qid)
            also = f"; ours {mine[0]:.10f} (|diff| {abs(mine[0] - c.exact):.1e})" if mine else ""
            what = "simulation" if c.kind == "LC" else "exact"
            print(f"AUTO vs {what}: {c.model} {c.qid}: {c.auto:.10f} vs {c.exact:.10f} "
                  f"(|diff| {abs(c.auto - c.exact):.1e}){also}")
    for n in notes:
        print(n)
    print("AUTO ms = wall time of the AUTO executable(s) for the run that gave the value (process start included;"
          " one-off gfortran compile not included: " + ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in compile_s.items())
          + "); ratio = ours / AUTO.")

    for name in wanted:
        report["models"][name]["ours"] = ({k: {"value": v[0], "seconds": v[1], "n_points": v[2]}
                                           for k, v in ours_vals[name].items()} if name in ours_vals
                                          else {"unavailable": ours_err.get(name)})
    out = pathlib.Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1, default=float))
    print(f"AUTO reference values written to {out}")
    for am in ams:
        am.cleanup()
    try:
        tmproot.rmdir()
    except OSError:
        pass
    return 0


def _version(pkg):
    try:
        from importlib.metadata import version
        return version(pkg)
    except Exception:
        return None


def _gfortran():
    try:
        return subprocess.run(["gfortran", "--version"], capture_output=True, text=True, env=autorun._TOOL_ENV).stdout.splitlines()[0]
    except Exception:
        return None


if __name__ == "__main__":
    sys.exit(main())
