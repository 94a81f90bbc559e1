"""Analysis commands: ``ray``, ``domain``, ``surface``, ``margin``, ``simulate``.

Common options: ``--controller {pd,pid}``, ``--omega0`` (default: the paper's, PID 0.5, PD 0.8), physical
parameter overrides, ``--min-tension``, ``--json`` (machine-readable result on stdout), ``--plot FILE``
(.png or .svg).  Exit status: 0 ok, 2 bad command line (argparse), 1 model / continuation error (its
message on stderr).  Heavy imports happen inside the handlers (``--help`` stays fast).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

STUDY_OMEGA0 = {"pid": 0.5, "pd": 0.8}
PAPER_OMEGA0_RANGE = {"pid": (0.2, 0.65), "pd": (0.1, 1.0)}
PHYSICAL = (("mass", "m", "platform mass m [kg]"), ("inertia", "inertia", "winder inertia I [kg m²]"),
            ("radius", "radius", "winder radius R [m]"), ("friction", "b", "viscous friction b [N/(m/s)]"),
            ("damping_ratio", "xi", "design damping ratio ξ"), ("mean_torque", "c_moy", "mean winding torque C_moy [N m]"))
COMMON_JSON_KEYS = "controller, omega0, params (m, inertia, radius, b, xi, c_moy, winders), min_tension"


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def _positive(text: str) -> float:
    v = _finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def _nonneg(text: str) -> float:
    v = _finite(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _plot_file(text: str) -> str:
    if not text.lower().endswith((".png", ".svg")):
        raise argparse.ArgumentTypeError(f"plot file must end in .png or .svg, got {text!r}")
    return text


def _levels(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v


def _common() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("model")
    g.add_argument("--controller", choices=("pd", "pid"), default="pid", help="controller (default pid)")
    g.add_argument("--omega0", type=_positive, help="natural frequency ω0 [rad/s] (default: PID 0.5, PD 0.8)")
    for flag, _name, text in PHYSICAL:
        g.add_argument("--" + flag.replace("_", "-"), dest=flag, type=_finite, help=f"{text} (default: Table I)")
    g.add_argument("--min-tension", type=_nonneg, default=0.0,
                   help="minimum cable tension for the usable domain [N] (default 0)")
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    o.add_argument("--plot", type=_plot_file, metavar="FILE", help="write a figure (.png or .svg)")
    return p


def _epilog(keys: str) -> str:
    return f"JSON keys (--json): {COMMON_JSON_KEYS}; {keys}"


def _angle_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--angle", type=_finite, action="append", metavar="DEG",
                        help="direction φ in degrees (repeatable; default 0 and 90)")


def register(subparsers: argparse._SubParsersAction) -> None:
    common = _common()
    fmt = argparse.RawDescriptionHelpFormatter

    ray = subparsers.add_parser(
        "ray", parents=[common], formatter_class=fmt,
        help="continuation from the centre along rays: first loss of stability and special points",
        description="One-parameter continuation (engine) of the centre equilibrium in r, q_r = r(cos φ, sin φ), "
                    "for each --angle; the first loss of stability and every special point (LP, H, BP) on the way, "
                    "cross-checked by the independent ray oracle. --plot: branches on (x, y) (paper Figs. 4a/5a).",
        epilog=_epilog("rays: [{angle_deg, first_instability: {kind (fold|hopf|branch_point|none), r, q_ref, "
                       "position, omega, l1}, oracle: {kind, r}, special_points: [{kind, r, q_ref, position, "
                       "n_unstable_after, omega, l1, a}], termination, r_end}]"))
    _angle_option(ray)
    ray.add_argument("--rmax", type=_positive, default=0.6, help="largest r to continue to (default 0.6)")
    ray.set_defaults(handler=_guard(run_ray))

    dom = subparsers.add_parser(
        "domain", parents=[common], formatter_class=fmt,
        help="usable-domain boundary, stable boundary, special points, areas, certification, Hopf criticality",
        description="The usable domain U = stable ∩ tension-feasible ∩ workspace (load_or_compute, cached). "
                    "A Hopf stability boundary is cut at its GH points into arcs, each classified by the sign "
                    "of l1 on its middle ray: supercritical (soft: a small stable oscillation past it) or "
                    "subcritical (hard: an unstable cycle inside the domain shrinks the basin). "
                    "--plot: the boundary in the reference plane coloured by vertex kind and the stability "
                    "boundary's image in the equilibrium-position plane, with the winder triangle.",
        epilog=_epilog("domain_id, area, stable_area, boundary_curve, kind_counts {kind: vertices}, special_points "
                       "[{kind, q_ref, position, data}], certification {samples, min_decay_rate, certified, pockets}, "
                       "radial_extent {r_min, r_max}, info (timings), usable_boundary [[x_r, y_r, kind]...], "
                       "hopf_arcs [{from_deg, to_deg, mid_deg, r_mid, l1, criticality (supercritical|subcritical|"
                       "undetermined)}] (a Hopf boundary cut at its GH points; [] for a fold boundary)"))
    dom.add_argument("--cache-dir", help="domain cache directory (default ~/.cache/cdpr_stability)")
    dom.set_defaults(handler=_guard(run_domain))

    cyc = subparsers.add_parser(
        "cycles", parents=[common], formatter_class=fmt,
        help="the oscillations born where a ray crosses a Hopf boundary (limit cycles in r)",
        description="For each --angle, the first Hopf point on the ray and the family of limit cycles born "
                    "there (engine: orthogonal collocation, Floquet multipliers), continued in r: "
                    "supercritical (l1 < 0): stable cycles past the boundary, the sustained oscillation a "
                    "reference there gives; subcritical (l1 > 0): unstable cycles inside the stable domain, "
                    "each bounding the basin of attraction of the equilibrium at its r. --plot: the orbits in "
                    "the (x, y) plane and their position amplitude against r − r_H.",
        epilog=_epilog("rays: [{angle_deg, r_hopf, omega, period_at_onset, l1, criticality, cycles: [{r, period, "
                       "position_amplitude, stable, state0}]}]"))
    _angle_option(cyc)
    cyc.add_argument("--points", type=_levels, default=40, help="cycles per ray (default 40)")
    cyc.set_defaults(handler=_guard(run_cycles))

    sur = subparsers.add_parser(
        "surface", parents=[common], formatter_class=fmt,
        help="ω0 sweep of the stability boundary (isolines, 3-D surface) and the (ω0, r) continuation",
        description="Stability boundaries for --levels values of ω0 in [--omega0-min, --omega0-max] on --jobs "
                    "processes (progress on stderr), then the (ω0, r) continuation of the first instability along "
                    "fixed directions (--angle) with the codim-2 points met, and the verdict on the paper's HH "
                    "(PID) / CP (PD) at the centre at the lowest ω0.",
        epilog=_epilog("omega0_range, levels: [{omega0, curve, closed, area, n_vertices, codim2, elapsed_s, "
                       "error?}], timing {wall_s, cpu_s, workers, levels}, omega_curves: [{phi_deg, curve_kind, "
                       "start, omega0_range, r_range, omega0[], r[], codim2 [{kind, omega0, r, q_ref, position, "
                       "data}], low_end, termination}], verdict {claim, confirmed, summary, met, low_end}"))
    sur.add_argument("--omega0-min", type=_positive, help="lowest ω0 (default: paper, PID 0.2, PD 0.1)")
    sur.add_argument("--omega0-max", type=_positive, help="highest ω0 (default: paper, PID 0.65, PD 1.0)")
    sur.add_argument("--levels", type=_levels, default=10, help="number of ω0 levels (default 10)")
    sur.add_argument("--jobs", type=_levels, default=2, help="worker processes (default 2)")
    sur.add_argument("--angle", type=_finite, action="append", metavar="DEG",
                     help="direction of the (ω0, r) continuation (repeatable; default 0, 30, 90)")
    sur.add_argument("--no-omega-continuation", action="store_true", help="skip the (ω0, r) continuation")
    sur.set_defaults(handler=_guard(run_surface))

    mar = subparsers.add_parser(
        "margin", parents=[common], formatter_class=fmt,
        help="signed margin of a reference to the usable-domain boundary",
        description="Signed distance of q_r = (X_R, Y_R) to the usable-domain boundary (+ inside), the "
                    "classification reason and the nearest boundary point and kind.",
        epilog=_epilog("q_ref, margin, inside, reason, nearest_kind, nearest_point, domain_id"))
    mar.add_argument("x_r", type=_finite, metavar="X_R")
    mar.add_argument("y_r", type=_finite, metavar="Y_R")
    mar.add_argument("--cache-dir", help="domain cache directory (default ~/.cache/cdpr_stability)")
    mar.set_defaults(handler=_guard(run_margin))

    sim = subparsers.add_parser(
        "simulate", parents=[common], formatter_class=fmt,
        help="time response to a reference step (confirms a boundary from inside / outside)",
        description="Integrates the closed loop (model.simulate, DOP853) from rest at --from (default the "
                    "centre) with the reference (X_R, Y_R); reports settled / oscillating (growing|decaying) / "
                    "converging / drifting away / reached a winder / left workspace, the final position and the minimum tension.",
        epilog=_epilog("q_ref, start, duration, outcome (settled|oscillating_growing|oscillating_decaying|"
                       "converging|drifting_away|winder_reached|left_workspace|failed), termination, final_time, final_position, "
                       "equilibrium_position, min_tension, amplitude_late, amplitude_early, growth_rate (1/s, envelope of the second half), events [{kind, time, "
                       "index}]"))
    sim.add_argument("x_r", type=_finite, metavar="X_R")
    sim.add_argument("y_r", type=_finite, metavar="Y_R")
    sim.add_argument("--duration", type=_positive, default=120.0, help="simulated time [s] (default 120)")
    sim.add_argument("--from", dest="start", type=_finite, nargs=2, metavar=("X", "Y"), default=(0.0, 0.0),
                     help="start position at rest (default 0 0)")
    sim.set_defaults(handler=_guard(run_simulate))


# ------------------------------------------------------------------------------ plumbing
def _guard(handler):
    """Typed model / continuation errors → their message on stderr, exit 1."""

    def run(args: argparse.Namespace) -> int:
        from cdpr_stability.continuation import ContinuationError
        from cdpr_stability.model import ModelError

        try:
            return handler(args)
        except (ModelError, ContinuationError, ValueError, RuntimeError, ArithmeticError) as error:
            print(f"{args.command}: error: {type(error).__name__}: {error}", file=sys.stderr)
            return 1

    return run


def _setup(args):
    from cdpr_stability.model import CDPRParams, validate_omega0

    overrides = {name: getattr(args, flag) for flag, name, _ in PHYSICAL if getattr(args, flag) is not None}
    params = CDPRParams().replace(**overrides) if overrides else CDPRParams()
    omega0 = validate_omega0(args.omega0 if args.omega0 is not None else STUDY_OMEGA0[args.controller])
    return params, omega0


def _header(args, params, omega0) -> dict:
    return {"controller": args.controller, "omega0": omega0, "params": params.to_dict(),
            "min_tension": args.min_tension}


def _emit(args, result: dict, lines: list[str]) -> None:
    if args.json:
        json.dump(_jsonable(result), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print("\n".join(lines))
    sys.stdout.flush()


def _jsonable(v):
    import numpy as np

    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    return v


def _fmt_m(value: float, sign: str = "") -> str:
    """A length [m] for a line of text: 6 decimals in the workspace's range, else 4 significant digits
    (1e308 as 1e+308, not as a 309-digit number)."""
    return f"{value:{sign}.6f}" if abs(value) < 1e4 else f"{value:{sign}.4g}"


def _fmt_xy(v) -> str:
    return f"({_fmt_m(v[0])}, {_fmt_m(v[1])})"


# ----------------------------------------------------------------------------------- ray
def run_ray(args) -> int:
    from cdpr_stability.continuation import ContinuationSettings
    from cdpr_stability.domain import continue_ray, ray_oracle
    from cdpr_stability.domain.kinds import ray_direction
    from cdpr_stability.model import ClosedLoop

    params, omega0 = _setup(args)
    cl = ClosedLoop(params, args.controller, omega0)
    angles = args.angle or [0.0, 90.0]
    out = _header(args, params, omega0)
    out["rays"] = []
    lines = [f"ray: {args.controller.upper()} ω0={omega0:g}, r ≤ {args.rmax:g}"]
    plot_rays = []
    kind_names = {"LP": "fold", "H": "hopf", "BP": "branch_point"}
    for deg in angles:
        phi = math.radians(deg)
        st = ContinuationSettings(init_step=0.005, max_step=0.02, max_points=800, bounds={"r": (-1e-9, args.rmax)})
        rb = continue_ray(cl, phi, r_max=args.rmax, settings=st)
        br = rb.branch
        nun = br.n_unstable
        sps = []
        for sp in rb.special_points:
            d = {"kind": sp.kind.value, "r": float(sp.p[0]), "q_ref": (float(sp.p[0]) * ray_direction(phi)).tolist(),
                 "position": [float(sp.x[0]), float(sp.x[1])],
                 "n_unstable_after": int(nun[min(sp.index + 1, len(nun) - 1)])}
            for key in ("omega", "l1", "a"):
                if key in sp.data:
                    d[key] = float(sp.data[key])
            sps.append(d)
        first = {"kind": "none", "r": None}
        if rb.first_loss is not None:
            sp = rb.first_loss
            first = {"kind": kind_names[sp.kind.value], "r": rb.first_loss_r,
                     "q_ref": (rb.first_loss_r * ray_direction(phi)).tolist(),
                     "position": [float(sp.x[0]), float(sp.x[1])],
                     "omega": float(sp.data.get("omega", 0.0)) if sp.kind.value == "H" else 0.0,
                     "l1": float(sp.data["l1"]) if "l1" in sp.data else None}
        orc = ray_oracle(cl, phi, r_max=args.rmax, tol=1e-12)
        rays = {"angle_deg": deg, "first_instability": first,
                "oracle": {"kind": orc.kind.name.lower(), "r": orc.r if orc.kind.name != "NONE" else None},
                "special_points": sps, "termination": br.termination.value if br.termination else None,
                "r_end": float(br.param("r")[-1])}
        out["rays"].append(rays)
        plot_rays.append({"angle_deg": deg, "branch_xy": br.x[:, :2], "stable": nun == 0, "special_points": sps})
        if first["kind"] == "none":
            lines.append(f"  φ={deg:g}°: stable up to r={rays['r_end']:.4f} ({rays['termination']})")
        else:
            extra = f", ω={first['omega']:.6f} rad/s, l1={first['l1']:.4g}" if first["kind"] == "hopf" else ""
            lines.append(f"  φ={deg:g}°: first loss of stability: {first['kind']} at r={first['r']:.8f}, "
                         f"q_r={_fmt_xy(first['q_ref'])}, equilibrium {_fmt_xy(first['position'])}{extra} "
                         f"[oracle: {rays['oracle']['kind']} r={orc.r:.8f}]")
        for d in sps:
            if d["kind"] == "EP":
                continue
            extra = "".join(f" {k}={d[k]:.4g}" for k in ("omega", "l1", "a") if k in d)
            lines.append(f"     {d['kind']:>2} r={d['r']:.6f} position {_fmt_xy(d['position'])}{extra}")
    if args.plot:
        from .plots import plot_rays as _plot

        _plot(args.plot, plot_rays, cl.winders, f"{args.controller.upper()} ω0={omega0:g}: equilibrium branches")
        lines.append(f"plot: {args.plot}")
    _emit(args, out, lines)
    return 0


# -------------------------------------------------------------------------------- domain
def _domain(args, params, omega0):
    from cdpr_stability.domain import load_or_compute

    return load_or_compute(params, args.controller, omega0, min_tension=args.min_tension,
                           cache_dir=getattr(args, "cache_dir", None))


def _hopf_arcs(params, controller: str, omega0: float, special_points: list[dict]) -> list[dict]:
    from cdpr_stability.domain.criticality import hopf_arcs
    from cdpr_stability.model import ClosedLoop

    gh = [s["data"]["phi"] for s in special_points if s["kind"] == "GH"]
    return [a.to_dict() for a in hopf_arcs(ClosedLoop(params, controller, omega0), gh)]


def run_domain(args) -> int:
    import numpy as np

    from cdpr_stability.domain import BoundaryKind

    params, omega0 = _setup(args)
    dom = _domain(args, params, omega0)
    counts = {BoundaryKind(int(k)).name.lower(): int(n) for k, n in zip(*np.unique(dom.kinds, return_counts=True))}
    cert = dom.certification.to_dict()
    sps = [{"kind": s["kind"], "q_ref": s["q_ref"], "position": s["state"][:2], "data": s.get("data", {})}
           for s in dom.special_points]
    out = dict(_header(args, params, omega0), domain_id=dom.domain_id, area=dom.area, stable_area=dom.stable_area,
               boundary_curve=dom.info.get("boundary_curve"), kind_counts=counts, special_points=sps,
               certification=cert, radial_extent={"r_min": float(dom.r.min()), "r_max": float(dom.r.max())},
               info=dom.info,
               usable_boundary=np.column_stack([dom.vertices, dom.kinds]).tolist())
    lines = [f"domain: {args.controller.upper()} ω0={omega0:g}, min tension {args.min_tension:g} N (id {dom.domain_id[:12]})",
             f"  usable area {dom.area:.6f} m², stable area {dom.stable_area:.6f} m², boundary curve "
             f"{out['boundary_curve']}, r ∈ [{dom.r.min():.5f}, {dom.r.max():.5f}]",
             "  boundary vertices by kind: " + ", ".join(f"{k} {n}" for k, n in counts.items()),
             f"  certification: {cert['samples']} samples, min decay rate {cert['min_decay_rate']:.4g} 1/s, "
             f"{'certified' if cert['certified'] else 'NOT certified: %d pockets' % len(cert['pockets'])}"]
    for s in sps:
        lines.append(f"  {s['kind']:>2} at q_r={_fmt_xy(s['q_ref'])}, equilibrium {_fmt_xy(s['position'])}"
                     + ("  (branch point on its ray)" if s["data"].get("branch_point") else ""))
    out["hopf_arcs"] = _hopf_arcs(params, args.controller, omega0, sps) if out["boundary_curve"] == "hopf" else []
    for a in out["hopf_arcs"]:
        lines.append(f"  Hopf arc {a['from_deg']:7.2f}° .. {a['to_deg']:7.2f}°: {a['criticality']:<13} "
                     f"(l1 = {a['l1']:+.4g} at {a['mid_deg']:.1f}°, r = {a['r_mid']:.5f})")
    if args.plot:
        from .plots import plot_domain

        plot_domain(args.plot, dom, params.winders_array, f"{args.controller.upper()} ω0={omega0:g}")
        lines.append(f"plot: {args.plot}")
    _emit(args, out, lines)
    return 0


# -------------------------------------------------------------------------------- cycles
def run_cycles(args) -> int:
    from cdpr_stability.domain.cycles import ray_cycles
    from cdpr_stability.model import ClosedLoop

    params, omega0 = _setup(args)
    cl = ClosedLoop(params, args.controller, omega0)
    out = dict(_header(args, params, omega0), rays=[])
    lines = [f"cycles: {args.controller.upper()} ω0={omega0:g}"]
    families = []
    for deg in args.angle or [0.0, 90.0]:
        fam = ray_cycles(cl, math.radians(deg), max_points=args.points)
        families.append(fam)
        out["rays"].append({"angle_deg": deg, "r_hopf": fam.r_hopf, "omega": fam.omega,
                            "period_at_onset": 2 * math.pi / fam.omega, "l1": fam.l1, "criticality": fam.criticality,
                            "cycles": [c.to_dict() for c in fam.cycles]})
        side = "past the boundary (r > r_H)" if fam.criticality == "supercritical" else \
            "inside the stable domain (r < r_H), each bounding the basin of attraction at its r"
        lines.append(f"  φ={deg:g}°: Hopf at r={fam.r_hopf:.8f}, ω={fam.omega:.6f} rad/s "
                     f"(T={2 * math.pi / fam.omega:.4f} s), l1={fam.l1:+.4g}: {fam.criticality}; cycles {side}")
        for c in fam.cycles[:: max(1, len(fam.cycles) // 8)] + fam.cycles[-1:]:
            lines.append(f"     r={c.r:.8f} (r − r_H = {c.r - fam.r_hopf:+.3e})  T={c.period:.4f} s  "
                         f"position amplitude {c.position_amplitude:.4g} m  {'stable' if c.stable else 'unstable'}")
    if args.plot:
        from .plots import plot_cycles

        plot_cycles(args.plot, families, f"{args.controller.upper()} ω0={omega0:g}: cycles born at Hopf")
        lines.append(f"plot: {args.plot}")
    _emit(args, out, lines)
    return 0


# ------------------------------------------------------------------------------- surface
def run_surface(args) -> int:
    import numpy as np

    from cdpr_stability.domain import sweep as sweep_mod

    from .progress import Progress

    params, _ = _setup(args)
    lo = args.omega0_min if args.omega0_min is not None else PAPER_OMEGA0_RANGE[args.controller][0]
    hi = args.omega0_max if args.omega0_max is not None else PAPER_OMEGA0_RANGE[args.controller][1]
    if not lo < hi and not (lo == hi and args.levels == 1):
        print("surface: error: need --omega0-min < --omega0-max", file=sys.stderr)
        return 2
    omegas = np.linspace(lo, hi, args.levels)
    bar = Progress(len(omegas), "surface: boundaries")
    levels = sweep_mod.sweep_omega0(params, args.controller, omegas, max_workers=args.jobs,
                                    progress=lambda d, n, r: bar(d, f"ω0={r['omega0']:.3g} {r['elapsed_s']:.1f}s"))
    bar.close()
    timing = dict(sweep_mod.LAST_SWEEP)
    out = dict(_header(args, params, None), omega0_range=[lo, hi], timing=timing)
    out.pop("omega0")
    out["levels"] = [{k: v for k, v in lv.items() if k not in ("q_ref", "q_eq", "kinds")} |
                     ({"n_vertices": len(lv["q_ref"]), "q_ref": np.asarray(lv["q_ref"]).tolist()} if "q_ref" in lv else {})
                     for lv in levels]
    lines = [f"surface: {args.controller.upper()} ω0 ∈ [{lo:g}, {hi:g}], {len(omegas)} levels, "
             f"{timing['workers']} workers: {timing['wall_s']:.2f} s wall ({timing['cpu_s']:.2f} s compute)"]
    for lv in levels:
        if "error" in lv:
            lines.append(f"  ω0={lv['omega0']:.4f}: ERROR {lv['error']}")
        else:
            cps = ",".join(c["kind"] for c in lv["codim2"]) or "-"
            lines.append(f"  ω0={lv['omega0']:.4f}: {lv['curve']} boundary, area {lv['area']:.6f} m², "
                         f"{len(lv['q_ref'])} vertices, codim-2 {cps} ({lv['elapsed_s']:.2f} s)")
    curves_d = []
    if not args.no_omega_continuation:
        from cdpr_stability.domain.omega_continuation import omega_study, paper_claim_verdict

        angles = args.angle or [0.0, 30.0, 90.0]
        print(f"surface: (ω0, r) continuation along {len(angles)} directions ...", file=sys.stderr, flush=True)
        curves = omega_study(params, args.controller, [math.radians(a) for a in angles], omega0_range=(lo, hi),
                             max_workers=args.jobs)
        curves_d = [c.to_dict() for c in curves]
        verdict = paper_claim_verdict(curves)
        out["omega_curves"] = curves_d
        out["verdict"] = verdict
        lines.append("(ω0, r) continuation of the first instability:")
        for c in curves_d:
            cps = "; ".join(f"{p['kind']} ω0={p['omega0']:.5f} r={p['r']:.5f}" for p in c["codim2"]) or "none"
            lines.append(f"  φ={c['phi_deg']:g}° {c['curve_kind']}: ω0 {c['omega0_range'][0]:.3g}→"
                         f"{c['omega0_range'][1]:.3g}, r {c['r_range'][0]:.5f}→{c['r_range'][1]:.5f}, "
                         f"codim-2: {cps} ({c['elapsed_s']:.1f} s)")
        lines.append("verdict: " + verdict["summary"])
    if args.plot:
        from .plots import plot_surface

        plot_surface(args.plot, levels, params.winders_array, curves_d,
                     f"{args.controller.upper()} stability boundary over ω0")
        lines.append(f"plot: {args.plot}")
    _emit(args, out, lines)
    return 0


# -------------------------------------------------------------------------------- margin
def run_margin(args) -> int:
    import numpy as np

    from cdpr_stability.domain import BoundaryKind

    params, omega0 = _setup(args)
    dom = _domain(args, params, omega0)
    q = np.array([args.x_r, args.y_r])
    d, kinds, near = dom.margin(q[None])
    inside, reason = dom.classify(q)
    out = dict(_header(args, params, omega0), q_ref=q.tolist(), margin=float(d[0]), inside=bool(inside),
               reason=reason, nearest_kind=BoundaryKind(int(kinds[0])).name.lower(), nearest_point=near[0].tolist(),
               domain_id=dom.domain_id)
    lines = [f"margin: q_r={_fmt_xy(q)} {args.controller.upper()} ω0={omega0:g}: margin {_fmt_m(d[0], '+')} m, "
             f"{'inside' if inside else 'outside'} ({reason}); nearest boundary {out['nearest_kind']} at "
             f"{_fmt_xy(near[0])}"]
    if args.plot:
        from .plots import _pyplot, _save, _coloured_polyline, _triangle

        plt = _pyplot()
        fig, ax = plt.subplots(figsize=(6, 6))
        _coloured_polyline(ax, dom.vertices, dom.kinds)
        _triangle(ax, params.winders_array)
        ax.plot(*q, "k+", ms=10)
        ax.plot([q[0], near[0][0]], [q[1], near[0][1]], "k:")
        ax.set_aspect("equal")
        ax.legend(fontsize=8)
        ax.set_title(f"margin {d[0]:+.4f} m ({reason})")
        _save(fig, args.plot)
        lines.append(f"plot: {args.plot}")
    _emit(args, out, lines)
    return 0


# ------------------------------------------------------------------------------ simulate
def _amplitude(X) -> float:
    import numpy as np

    return float(np.max(np.ptp(X[:, 0:2], axis=0))) if len(X) else float("nan")


def run_simulate(args) -> int:
    import numpy as np

    from cdpr_stability.model import ClosedLoop, EquilibriumNotFoundError, simulate

    params, omega0 = _setup(args)
    cl = ClosedLoop(params, args.controller, omega0)
    q = np.array([args.x_r, args.y_r])
    x0 = np.zeros(cl.n_states)
    x0[0:2] = args.start
    t_eval = np.linspace(0.0, args.duration, int(max(200, 20 * args.duration)) + 1)
    res = simulate(cl, x0, q, args.duration, t_eval=t_eval, gamma_min=args.min_tension * params.radius)
    X, t = res.states, res.t
    try:
        x_eq = cl.solve_equilibrium(q, guess=X[-1])
        eq_pos = x_eq[0:2].tolist()
    except EquilibriumNotFoundError:
        eq_pos = None
    n = len(t)
    early, late = X[n // 2: 3 * n // 4], X[3 * n // 4:]
    a_early, a_late = _amplitude(early), _amplitude(late)
    # envelope growth rate over the second half: log(peak-to-peak) of 4 windows against time
    wins = np.array_split(np.arange(n // 2, n), 4)
    amps = np.array([_amplitude(X[w]) for w in wins if len(w) > 2])
    tc = np.array([t[w].mean() for w in wins if len(w) > 2])
    growth = float(np.polyfit(tc, np.log(np.maximum(amps, 1e-300)), 1)[0]) if len(amps) >= 2 else float("nan")
    term = res.termination.value
    if term in ("winder_reached", "left_workspace", "failed"):
        outcome = term
    elif a_late < 1e-5:
        outcome = "settled"
    elif growth > 0:
        outcome = "oscillating_growing" if _oscillates(late) else "drifting_away"
    else:
        outcome = "oscillating_decaying" if _oscillates(late) else "converging"
    min_t = float(np.min(res.tensions)) if res.tensions.size else float("nan")
    events = [{"kind": e.kind.value, "time": e.time, "index": e.index} for e in res.events]
    out = dict(_header(args, params, omega0), q_ref=q.tolist(), start=list(args.start), duration=args.duration,
               outcome=outcome, termination=term, final_time=float(t[-1]), final_position=X[-1, 0:2].tolist(),
               equilibrium_position=eq_pos, min_tension=min_t, amplitude_late=a_late, amplitude_early=a_early,
               growth_rate=growth,
               events=events)
    words = {"settled": "settled", "oscillating_growing": "oscillating, growing",
             "oscillating_decaying": "oscillating, decaying (not yet settled)", "converging": "converging (not yet settled)",
             "drifting_away": "drifting away (no equilibrium reached)",
             "winder_reached": "reached a winder", "left_workspace": "left the workspace", "failed": "integration failed"}
    lines = [f"simulate: {args.controller.upper()} ω0={omega0:g}, q_r={_fmt_xy(q)} from {_fmt_xy(args.start)}, "
             f"{args.duration:g} s: {words[outcome]} at t={t[-1]:.2f} s (envelope growth rate {growth:+.3g} 1/s)",
             f"  final position {_fmt_xy(X[-1, 0:2])}" + (f", equilibrium {_fmt_xy(eq_pos)}" if eq_pos else ""),
             f"  oscillation amplitude (peak-to-peak) {a_early:.3g} m → {a_late:.3g} m over the last two quarters; "
             f"min tension {min_t:.4g} N; {len(events)} events"]
    if args.plot:
        from .plots import plot_simulation

        plot_simulation(args.plot, res, cl.winders, f"{args.controller.upper()} ω0={omega0:g} q_r={_fmt_xy(q)}: "
                                                    f"{words[outcome]}")
        lines.append(f"plot: {args.plot}")
    _emit(args, out, lines)
    return 0


def _oscillates(X) -> bool:
    import numpy as np

    if len(X) < 4:
        return False
    dx = np.diff(X[:, 0] - X[:, 0].mean())
    return int(np.sum(np.sign(dx[1:]) != np.sign(dx[:-1]))) >= 2
