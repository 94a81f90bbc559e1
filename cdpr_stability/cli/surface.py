"""The ``surface`` command: the ω0 sweep of the domain (a domain at every level, its boundary kinds) and the
boundary r*(ω0) along fixed directions through every change of its binding kind.

Levels: :func:`cdpr_stability.domain.sweep.sweep_omega0` (traced path, or the rays where tracing fails),
the GH points of Hopf boundaries in a second pass.  Directions: :func:`cdpr_stability.domain.omega_boundary.
omega_boundary` (the engine's (ω0, r) stability curves, the workspace / tension limits where they bind, the
switches between them typed), one direction per worker process.
"""

from __future__ import annotations

import argparse
import math
import sys

from cdpr_stability.cli.analysis import (EXIT_BAD_INPUT, PAPER_OMEGA0_RANGE, _angle_option, _degrees, _kind_name,
                                         _saved, add_command, count, emit, export_option, guarded, json_epilog,
                                         json_header, model_from_args, positive)

CURVE_END_KEYS = ("{reason (omega0_bound|workspace|tension|other_instability|codim2|step_too_small|max_points|"
                  "engine), omega0 [rad/s], r [m], detail (reference_edge|edge|winder|tension|<codim-2 kind>|"
                  "<engine reason>)}")
JSON_KEYS = (
    "omega0_range [rad/s], levels: [{omega0 [rad/s], path (traced|rays; rays_because: why not traced), curve "
    "(fold|hopf|rays), closed, star_shaped, area [m²] (inside the isoline q_ref), usable_area [m²], n_vertices, "
    "q_ref [[x_r, y_r] m] (the stability isoline: traced, or the part the rays verified, capped at r*), "
    "usable_boundary [[x_r [m], y_r [m], kind]...], boundary_kinds (the usable boundary's kinds in angular "
    "order: fold|hopf|branch_point|tension|workspace), kind_counts {kind: vertices}, kind_change {gained, "
    "lost} (kinds against the previous level; null: none), codim2 [{kind (CP|BT|ZH|HH|GH), q_ref [m], "
    "position [m], data {phi_deg [deg], ...}}], elapsed_s [s], error?, gh_error?}], timing {wall_s [s], cpu_s "
    "[s], workers, levels}, omega_boundaries: [{phi_deg [deg], controller, omega0_range [rad/s], min_tension "
    "[N], kinds (the pieces' kinds in ω0 order), pieces [{kind, omega0_range [rad/s], r_range [m], source "
    "(continuation | continuation, oracle where the curve stopped | oracle: the ray oracle at each ω0 | rays: the "
    "march at each ω0), limits (reference_edge|edge|winder|tension), ends {low, high: "
    f"{CURVE_END_KEYS}}}, engine_termination, n_points, omega0[] [rad/s], r[] [m]}}], switches [{{omega0 [rad/s], "
    "r [m], from, to (kinds), reason, detail, located (curve|curve_end|bisection), bracket [rad/s], text}], "
    "levels [{omega0 [rad/s], r [m], kind, limit}] (the march's ω0 levels), elapsed_s [s]}], omega_curves: "
    "[{phi_deg [deg], curve_kind, start, omega0_range [rad/s], r_range [m], n_points, omega0[] [rad/s], r[] "
    "[m], elapsed_s [s], codim2 [{kind, omega0 [rad/s], r [m], q_ref [m], position [m], data}], low_end, "
    f"termination (the engine's), ends {{low, high: {CURVE_END_KEYS}}}}}] (the engine's stability curves of the "
    "boundaries), verdict {claim, confirmed, summary, met, low_end}")


def register(subparsers, common: argparse.ArgumentParser) -> None:
    sur = add_command(
        subparsers, "surface", parents=[common], formatter_class=argparse.RawDescriptionHelpFormatter,
        help="ω0 sweep of the domain (isolines, 3-D surface) and the boundary r*(ω0) along directions",
        description="A domain for --levels values of ω0 in [--omega0-min, --omega0-max] on --jobs processes "
                    "(progress on stderr): the stability boundary traced where it is one closed curve in the "
                    "triangle, else the domain from rays; each level lists its usable boundary's kinds (fold, "
                    "Hopf, branch point, tension, workspace) and a level where they change is marked. Then along "
                    "fixed directions (--angle, progress on stderr) the boundary r*(ω0) over the whole range: "
                    "the (ω0, r) continuation of the first instability while it binds, the workspace or tension "
                    "limit where that comes first, each piece with its kind and why it ends, the switches typed "
                    "(e.g. fold → workspace at ω0 = …), with the codim-2 points met and the verdict on the "
                    "paper's HH (PID) / CP (PD) at the centre at the lowest ω0. The codim-2 points of each level "
                    "are those `domain --omega0 W` lists (CP, BT, ZH, HH on the boundary; GH points of a Hopf "
                    "boundary searched in a second pass). r* is the radius of the first instability or limit "
                    "along a direction.",
        epilog=json_epilog(JSON_KEYS))
    sur.add_argument("--omega0-min", type=positive, metavar="RAD_S",
                     help="lowest ω0 [rad/s] (default: the paper's, PID 0.2, PD 0.1)")
    sur.add_argument("--omega0-max", type=positive, metavar="RAD_S",
                     help="highest ω0 [rad/s] (default: the paper's, PID 0.65, PD 1.0)")
    sur.add_argument("--levels", type=count, default=10, metavar="N", help="number of ω0 levels (default 10)")
    sur.add_argument("--jobs", type=count, default=2, metavar="N", help="worker processes (default 2)")
    _angle_option(sur, "0, 30, 90; for the boundary r*(ω0)")
    sur.add_argument("--no-omega-continuation", action="store_true", help="skip the boundary r*(ω0) along directions")
    export_option(sur, "the isolines (omega0, x_r, y_r, x, y per vertex)")
    sur.set_defaults(handler=guarded(run_surface))


def _run_all(function, tasks: list, jobs: int, bar, note=lambda i: "") -> list:
    """[function(task) for task in tasks]: in this process for one job or one task, else on a pool of
    min(jobs, len(tasks)) workers; ``bar`` (a Progress) advances as each finishes, with ``note(i)``."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    out = [None] * len(tasks)
    if jobs <= 1 or len(tasks) == 1:
        for i, task in enumerate(tasks):
            out[i] = function(task)
            bar(i + 1, note(i))
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as ex:
            futures = {ex.submit(function, task): i for i, task in enumerate(tasks)}
            for done, fut in enumerate(as_completed(futures), start=1):
                i = futures[fut]
                out[i] = fut.result()
                bar(done, note(i))
    bar.close()
    return out


def _omega_boundaries(params, controller: str, angles: list[float], rng, jobs: int, min_tension: float):
    """The boundary r*(ω0) per direction, with a progress line per direction as it finishes."""
    from cdpr_stability.domain import omega_boundary as ob

    from .progress import Progress

    tasks = [(params.to_dict(), controller, math.radians(a), tuple(rng), min_tension) for a in angles]
    return _run_all(ob._one_direction, tasks, jobs, Progress(len(angles), "surface: (ω0, r) continuation"),
                    lambda i: f"φ={angles[i]:g}°")


def _gh_of_level(task) -> list[dict] | str:
    """The GH points of one level's Hopf boundary (a worker process): the domain's sweep traces its
    boundaries without GH detection, ``domain`` with it; the same ω0 must show the same points in both."""
    from cdpr_stability.domain import compute_stability_boundary
    from cdpr_stability.model import CDPRParams, ClosedLoop

    params_dict, kind, omega0 = task
    try:
        b = compute_stability_boundary(ClosedLoop(CDPRParams.from_dict(params_dict), kind, omega0), detect_gh=True)
    except Exception as exc:      # reported with the level, the other levels go on
        return f"{type(exc).__name__}: {exc}"
    return [c.to_dict() for c in b.codim2 if c.kind == "GH"]


def _add_gh(params, controller: str, levels: list[dict], jobs: int) -> None:
    from .progress import Progress

    hopf = [i for i, lv in enumerate(levels) if lv.get("curve") == "hopf"]
    if not hopf:
        return
    tasks = [(params.to_dict(), controller, float(levels[i]["omega0"])) for i in hopf]
    found = _run_all(_gh_of_level, tasks, jobs, Progress(len(hopf), "surface: GH points on the Hopf boundaries"))
    for i, gh in zip(hopf, found):
        if isinstance(gh, str):
            levels[i]["gh_error"] = gh
        else:
            levels[i]["codim2"] = list(levels[i]["codim2"]) + gh


def _codim2_text(points: list[dict]) -> str:
    from collections import Counter

    counts = Counter(p["kind"] for p in points)
    return ", ".join(f"{k} ×{n}" if n > 1 else k for k, n in counts.items()) or "none"


def _codim2_json(points: list[dict]) -> list[dict]:
    """Codim-2 points as the other commands give them: position (not the whole state), angles in degrees."""
    out = []
    for p in points:
        d = {k: v for k, v in p.items() if k not in ("state", "index")}
        if "state" in p and "position" not in p:
            d["position"] = list(p["state"][:2])
        d["data"] = _degrees(p.get("data", {}))
        out.append(d)
    return out


def _kind_change_text(change: dict | None) -> str:
    if not change:
        return ""
    parts = [f"+ {k.replace('_', ' ')}" for k in change["gained"]] + [f"− {k.replace('_', ' ')}"
                                                                      for k in change["lost"]]
    return "; kinds change here: " + ", ".join(parts)


def _level_json(lv: dict) -> dict:
    import numpy as np

    skip = ("q_ref", "q_eq", "kinds", "worker", "codim2", "usable_q_ref", "usable_kinds")
    d = {k: v for k, v in lv.items() if k not in skip}
    if "q_ref" in lv:
        U = np.asarray(lv["usable_q_ref"])
        d.update(n_vertices=len(lv["q_ref"]), q_ref=np.asarray(lv["q_ref"]).tolist(),
                 usable_boundary=[[float(x), float(y), _kind_name(k)]
                                  for (x, y), k in zip(U, lv["usable_kinds"])],
                 codim2=_codim2_json(lv["codim2"]))
    return d


def run_surface(args: argparse.Namespace) -> int:
    import numpy as np

    from cdpr_stability.domain import sweep as sweep_mod

    from .progress import Progress

    model = model_from_args(args)
    params, controller = model.params, model.controller
    lo = args.omega0_min if args.omega0_min is not None else PAPER_OMEGA0_RANGE[controller][0]
    hi = args.omega0_max if args.omega0_max is not None else PAPER_OMEGA0_RANGE[controller][1]
    if not lo < hi and not (lo == hi and args.levels == 1 and args.no_omega_continuation):
        print(f"cdpr-stability surface: error: need --omega0-min < --omega0-max, got {lo:g} and {hi:g} (one level "
              "at one ω0: --levels 1 --no-omega-continuation) (see --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    omegas = np.linspace(lo, hi, args.levels)
    bar = Progress(len(omegas), "surface: boundaries")
    levels = sweep_mod.sweep_omega0(params, controller, omegas, max_workers=args.jobs,
                                    min_tension=args.min_tension,
                                    progress=lambda d, n, r: bar(d, f"ω0={r['omega0']:.3g} {r['elapsed_s']:.1f}s"))
    bar.close()
    timing = {k: v for k, v in sweep_mod.LAST_SWEEP.items() if k != "worker_pids"}
    _add_gh(params, controller, levels, args.jobs)
    out = dict(json_header(args, model), omega0_range=[lo, hi], timing=timing)
    out.pop("omega0")
    out["levels"] = [_level_json(lv) for lv in levels]
    lines = [f"surface: {controller.upper()} ω0 ∈ [{lo:g}, {hi:g}] rad/s, {len(omegas)} levels, "
             f"{timing['workers']} workers: {timing['wall_s']:.2f} s wall ({timing['cpu_s']:.2f} s compute, GH search "
             "not included)"]
    for lv in levels:
        if "error" in lv:
            lines.append(f"  ω0={lv['omega0']:.4f} rad/s: ERROR {lv['error']}")
            continue
        gh = f" (GH search failed: {lv['gh_error']})" if "gh_error" in lv else ""
        kinds = ", ".join(k.replace("_", " ") for k in lv["boundary_kinds"])
        what = f"{lv['curve']} boundary" if lv["path"] == "traced" else "domain from rays"
        lines.append(f"  ω0={lv['omega0']:.4f} rad/s: {what}, area {lv['area']:.6f} m², "
                     f"{len(lv['q_ref'])} vertices, codim-2: {_codim2_text(lv['codim2'])}{gh}; usable boundary: "
                     f"{kinds} (area {lv['usable_area']:.6f} m²){_kind_change_text(lv.get('kind_change'))} "
                     f"({lv['elapsed_s']:.2f} s)")
    boundaries_d, curves_d = [], []
    if not args.no_omega_continuation:
        from cdpr_stability.domain.omega_continuation import paper_claim_verdict

        angles = args.angle or [0.0, 30.0, 90.0]
        boundaries = _omega_boundaries(params, controller, angles, (lo, hi), args.jobs, args.min_tension)
        boundaries_d = [b.to_dict() for b in boundaries]
        curves = [c for b in boundaries for c in b.curves]
        for c in curves:
            d = c.to_dict()
            d["codim2"] = _codim2_json(d["codim2"])
            d.pop("phi", None)                     # radians; phi_deg is the direction
            curves_d.append(d)
        out["omega_boundaries"] = boundaries_d
        out["omega_curves"] = curves_d
        lines.append("boundary r*(ω0) along each direction (r* [m] against ω0 [rad/s]), pieces by binding kind:")
        for b in boundaries:
            lines.extend("  " + t for t in b.text_lines())
        for c in curves_d:
            cps = "; ".join(f"{p['kind']} ω0={p['omega0']:.5f} r={p['r']:.5f}" for p in c["codim2"]) or "none"
            lines.append(f"  φ={c['phi_deg']:g}° {c['curve_kind']} curve: ω0 {c['omega0_range'][0]:.3g}→"
                         f"{c['omega0_range'][1]:.3g}, r* {c['r_range'][0]:.5f}→{c['r_range'][1]:.5f}, "
                         f"codim-2: {cps}; engine: {c['termination']} ({c['elapsed_s']:.1f} s)")
        if curves:
            verdict = paper_claim_verdict(curves)
            out["verdict"] = verdict
            lines.append("verdict: " + verdict["summary"])
        else:
            out["verdict"] = None
            lines.append("verdict: no stability curve in the range (every direction is bound by a limit)")
    if args.export:
        from .export import export_levels

        export_levels(args.export, levels)
        lines.append(f"export: {args.export}")
    if args.plot:
        from .plots import plot_surface

        plot_surface(args.plot, levels, params.winders_array, curves_d,
                     f"{controller.upper()}: domain boundary over ω0", dpi=args.dpi, boundaries=boundaries_d)
        _saved(args, lines)
    emit(args, out, lines, model)
    return 0
