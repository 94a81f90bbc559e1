"""``cdpr-stability continue``: any design parameter free at a fixed reference, and two-parameter curves.

The questions a designer asks after the paper's figures: at this reference, how far can ω0 (or the mass,
the friction, ξ, C_moy, I, R) move before the equilibrium loses stability, and how does that limit move
with a second parameter?  The engine continues the equilibrium at q_r in the chosen parameter
(:class:`~cdpr_stability.domain.problems.RayProblem`, p = (r, φ, ω0, m, I, R, b, ξ, C_moy), gains
re-synthesised at every ω0 / ξ / m ... as the controller design does), locates LP / H / BP, and with
``--second`` traces the fold or Hopf curve of the first loss of stability in the two parameters.
"""

from __future__ import annotations

import argparse
import math

from cdpr_stability.cli.analysis import (add_command, count, emit, export_option, guarded, json_epilog,
                                         json_header, model_from_args, model_options, reference_arguments)
from cdpr_stability.cli.arguments import EXIT_BAD_INPUT, positive

#: free-able parameter -> (unit, the CLI option that sets its start value)
DESIGN_PARAMETERS = {"omega0": ("rad/s", "--omega0"), "m": ("kg", "--mass"), "inertia": ("kg m²", "--inertia"),
                     "radius": ("m", "--radius"), "b": ("N s/m", "--friction"), "xi": ("-", "--damping-ratio"),
                     "c_moy": ("N m", "--mean-torque"), "r": ("m", "X_R Y_R")}
#: the plant's declared ω0 range [rad/s]; other parameters: a decade either side of the start
OMEGA0_RANGE = (0.01, 20.0)
CURVE_KINDS = {"LP": "fold", "H": "hopf"}


def register(subparsers: argparse._SubParsersAction) -> None:
    names = ", ".join(f"{name} [{unit}]" for name, (unit, _o) in DESIGN_PARAMETERS.items())
    cont = add_command(
        subparsers, "continue", parents=[model_options()], formatter_class=argparse.RawDescriptionHelpFormatter,
        help="continuation in any design parameter at a fixed reference; two-parameter curves",
        description="One-parameter continuation (engine) of the equilibrium at q_r = (X_R, Y_R) in --free, one "
                    "of: " + names + " (r: along the ray through q_r), the controller re-designed at every value "
                    "as the paper designs it (gains from ω0, ξ, m, ...). Reports every special point (LP, H, BP) "
                    "and the interval of --free around its start value where the equilibrium is stable. With "
                    "--second NAME, the fold or Hopf curve of the first loss of stability is traced in (--free, "
                    "--second) with its codim-2 points (CP, BT, ZH, HH, GH).",
        epilog=json_epilog("q_ref [m], free, unit, start_value, range [lo, hi], n_points, termination, "
                           "special_points [{kind (LP|H|BP|EP), value, position [m], n_unstable_after, omega "
                           "[rad/s], l1, a}], stable_interval [lo, hi] (null: unstable at the start; an end at "
                           "the range is not a loss of stability), first_loss {kind, value} (nearest to the start "
                           "on either side), curve {kind (fold|hopf), free [a, b], n_points, closed, termination, "
                           "range {name: [lo, hi]}, codim2 [{kind, values {name: v}, position [m], data}], "
                           "values {name: [...]} (the curve's points)}"))
    reference_arguments(cont)
    cont.add_argument("--free", choices=tuple(DESIGN_PARAMETERS), default="omega0",
                      help="the parameter to continue in (default omega0)")
    cont.add_argument("--range", type=positive, nargs=2, metavar=("LO", "HI"),
                      help="bounds of --free in its unit (default: ω0 0.01 to 20 rad/s, the plant's range; r 0 to "
                           "1 m; others a decade either side of the start value)")
    cont.add_argument("--second", choices=tuple(n for n in DESIGN_PARAMETERS if n != "r"),
                      help="trace the first loss of stability in (--free, --second)")
    cont.add_argument("--max-points", type=count, default=2000, metavar="N",
                      help="most continuation points per direction (default 2000)")
    export_option(cont, "the one-parameter branch (Branch.to_csv / to_npz: parameters, state, eigenvalues, "
                        "stability, special points)")
    cont.set_defaults(handler=guarded(run_continue))


# ------------------------------------------------------------------------------ the run
def _bounds(name: str, start: float, given) -> tuple[float, float]:
    """The interval --free (or --second) is continued in: --range, else the defaults of --help."""
    if given is not None:
        return float(given[0]), float(given[1])
    if name == "omega0":
        return OMEGA0_RANGE
    if name == "r":
        return 0.0, 1.0
    return start / 10.0, start * 10.0


def _special(sp, k: int, n_unstable) -> dict:
    out = {"kind": sp.kind.value, "value": float(sp.p[k]), "position": [float(sp.x[0]), float(sp.x[1])],
           "n_unstable_after": int(n_unstable[min(sp.index + 1, len(n_unstable) - 1)])}
    for key in ("omega", "l1", "a"):
        if key in sp.data:
            out[key] = float(sp.data[key])
    return out


def stable_interval(values, n_unstable, special, start_index: int, k: int) -> tuple[list | None, list[str]]:
    """The values of the free parameter (index ``k`` of p) over the run of stable points (n_unstable = 0)
    that holds the start, its ends moved to the special point located there; and what ends it on each side (a special-point kind,
    or "range" where the branch itself ends).  (None, []) if the start is unstable."""
    if n_unstable[start_index] != 0:
        return None, []
    lo = start_index
    while lo > 0 and n_unstable[lo - 1] == 0:
        lo -= 1
    hi = start_index
    while hi < len(values) - 1 and n_unstable[hi + 1] == 0:
        hi += 1
    ends = []
    for edge, beyond in ((lo, lo - 1), (hi, hi + 1)):
        if beyond < 0 or beyond >= len(values):
            ends.append((float(values[edge]), "range"))
            continue
        located = [sp for sp in special if sp.kind.value in ("LP", "H", "BP") and sp.index in (edge, beyond)]
        ends.append((float(located[0].p[k]), located[0].kind.value) if located else (float(values[edge]), "?"))
    ends.sort()
    return [ends[0][0], ends[1][0]], [ends[0][1], ends[1][1]]


def run_continue(args: argparse.Namespace) -> int:
    import sys

    import numpy as np

    from cdpr_stability.continuation import ContinuationSettings, continue_equilibrium
    from cdpr_stability.domain.problems import RAY_PARAM_NAMES, RayProblem
    from cdpr_stability.model import ClosedLoop, EquilibriumNotFoundError

    model = model_from_args(args)
    params, controller, omega0 = model.params, model.controller, model.omega0
    if args.range is not None and not args.range[0] < args.range[1]:
        print(f"cdpr-stability continue: error: argument --range: need LO < HI, got {args.range[0]:g} "
              f"{args.range[1]:g} (see --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    cl = ClosedLoop(params, controller, omega0)
    q_ref = np.array([args.x_r, args.y_r])
    r, phi = float(np.hypot(*q_ref)), float(np.arctan2(q_ref[1], q_ref[0]))
    try:
        x0 = cl.solve_equilibrium(q_ref)
    except EquilibriumNotFoundError:
        print(f"cdpr-stability continue: no equilibrium at q_r = ({args.x_r:g}, {args.y_r:g}) m connected to the "
              "centre for this configuration (past a fold, or outside the winder triangle)", file=sys.stderr)
        return 1
    problem = RayProblem(cl, phi).problem(r, x0)
    k = RAY_PARAM_NAMES.index(args.free)
    start = float(problem.p0[k])
    lo, hi = _bounds(args.free, start, args.range)
    if not lo <= start <= hi:
        print(f"cdpr-stability continue: error: the start value {args.free} = {start:g} lies outside --range "
              f"[{lo:g}, {hi:g}] (see --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    scale = abs(start) if start else 0.1     # steps relative to the parameter's own size
    settings = ContinuationSettings(max_points=args.max_points, bounds={args.free: (lo, hi)},
                                    init_step=0.01 * scale, max_step=0.1 * scale, min_step=1e-9 * scale,
                                    fun_tol=1e-10, var_tol=1e-10)
    branch = continue_equilibrium(problem, free=args.free, settings=settings, both_directions=True)
    values, n_unstable = branch.param(args.free), branch.n_unstable
    # the start: the point at the start value on the start's sheet (a folded branch passes it twice)
    start_index = int(np.argmin(np.abs(values - start) + np.linalg.norm(branch.x - x0, axis=1)))
    interval, ends = stable_interval(values, n_unstable, branch.special_points, start_index, k)
    unit = DESIGN_PARAMETERS[args.free][0]
    shown_unit = "" if unit == "-" else f" {unit}"
    special = [_special(sp, k, n_unstable) for sp in branch.special_points]
    losses = [(abs(v - start), v, kind) for v, kind in zip(interval or [], ends) if kind in ("LP", "H", "BP")]
    first_loss = None if not losses else {"kind": min(losses)[2], "value": min(losses)[1]}
    result = json_header(args, model) | {
        "q_ref": q_ref.tolist(), "free": args.free, "unit": unit, "start_value": start, "range": [lo, hi],
        "n_points": len(values), "termination": branch.termination.value if branch.termination else None,
        "special_points": special, "stable_interval": interval, "first_loss": first_loss}
    lines = [f"{controller.upper()} ω0 = {omega0:g} rad/s at q_r = ({args.x_r:g}, {args.y_r:g}) m: "
             f"equilibrium continued in {args.free} [{unit}] from {start:g} over [{lo:g}, {hi:g}] "
             f"({len(values)} points, {result['termination']})"]
    for sp in special:
        extra = "".join(f", {key} {sp[key]:.6g}" for key in ("omega", "l1", "a") if key in sp)
        lines.append(f"  {sp['kind']:<3} {args.free} = {sp['value']:.8g}{shown_unit}, equilibrium "
                     f"({sp['position'][0]:.6f}, {sp['position'][1]:.6f}) m{extra}")
    if interval is None:
        lines.append(f"  the equilibrium is unstable at {args.free} = {start:g}")
    else:
        words = {"range": "end of the range", "?": "branch end"} | {key: key for key in ("LP", "H", "BP")}
        lines.append(f"  stable for {args.free} in [{interval[0]:.8g}, {interval[1]:.8g}]{shown_unit} "
                     f"(ends: {words[ends[0]]}, {words[ends[1]]})")
    if args.second:
        curve, text = _second_parameter(args, problem, branch, first_loss, k)
        result["curve"] = curve
        lines += text
    if args.export:
        path = branch.to_npz(args.export) if args.export.lower().endswith(".npz") else branch.to_csv(args.export)
        lines.append(f"export: {path}")
    emit(args, result, lines, model)
    return 0


def _second_parameter(args, problem, branch, first_loss, k: int) -> tuple[dict | None, list[str]]:
    """The fold / Hopf curve of the first loss of stability in (--free, --second), both ways."""
    import numpy as np

    from cdpr_stability.continuation import ContinuationSettings, continue_fold_curve, continue_hopf_curve
    from cdpr_stability.domain.problems import RAY_PARAM_NAMES

    kind = None if first_loss is None else first_loss["kind"]
    if kind not in CURVE_KINDS:
        why = "no loss of stability on the branch" if kind is None else "a branch point (BP) has no such curve here"
        return None, [f"  --second {args.second}: not traced ({why})"]
    sp = min((s for s in branch.special_points if s.kind.value == kind),
             key=lambda s: abs(float(s.p[k]) - first_loss["value"]))
    k2 = RAY_PARAM_NAMES.index(args.second)
    second_start = float(sp.p[k2])
    lo2, hi2 = _bounds(args.second, second_start, None)
    bounds = {args.free: _bounds(args.free, float(problem.p0[k]), args.range), args.second: (lo2, hi2)}
    settings = ContinuationSettings(max_points=args.max_points, bounds=bounds, init_step=0.01, max_step=0.05,
                                    fun_tol=1e-10, var_tol=1e-10)
    free = (args.free, args.second)
    if kind == "H":
        curve = continue_hopf_curve(problem, (sp.x, sp.p), free=free, settings=settings, omega=sp.data.get("omega"),
                                    both_directions=True)
    else:
        curve = continue_fold_curve(problem, (sp.x, sp.p), free=free, settings=settings, both_directions=True)
    ranges = {name: [float(np.min(curve.param(name))), float(np.max(curve.param(name)))] for name in free}
    codim2 = [{"kind": c.kind.value, "values": {args.free: float(c.p[k]), args.second: float(c.p[k2])},
               "position": [float(c.x[0]), float(c.x[1])],
               "data": {key: v for key, v in c.data.items() if np.ndim(v) == 0 and not isinstance(v, complex)}}
              for c in curve.special_points if c.kind.value not in ("EP",)]
    out = {"kind": CURVE_KINDS[kind], "free": list(free), "n_points": len(curve.points), "closed": bool(curve.closed),
           "termination": curve.termination.value if curve.termination else None, "range": ranges, "codim2": codim2,
           "values": {name: curve.param(name).tolist() for name in free}}
    units = {name: DESIGN_PARAMETERS[name][0] for name in free}
    text = [f"  {CURVE_KINDS[kind]} curve in ({args.free}, {args.second}) from the {kind} point: {out['n_points']} "
            f"points, {args.free} in [{ranges[args.free][0]:.6g}, {ranges[args.free][1]:.6g}] {units[args.free]}, "
            f"{args.second} in [{ranges[args.second][0]:.6g}, {ranges[args.second][1]:.6g}] {units[args.second]}"
            f"{', closed' if out['closed'] else ''} ({out['termination']})"]
    for c in codim2:
        text.append(f"    {c['kind']:<3} {args.free} = {c['values'][args.free]:.8g}, "
                    f"{args.second} = {c['values'][args.second]:.8g}")
    return out, text
