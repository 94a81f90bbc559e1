"""Analysis commands: ``ray``, ``domain``, ``cycles``, ``surface`` (its own module, :mod:`.surface`), ``margin``,
``simulate``.

Common options: ``--controller {pd,pid}``, ``--omega0`` (default: the paper's, PID 0.5, PD 0.8), physical
parameter overrides, ``--min-tension``, ``--json`` (machine-readable result on stdout), ``--plot FILE``
(.png or .svg), ``--dpi``.  Exit status: 0 ok, 2 bad input (one line: an argument, a parameter the model
refuses, a plot file whose folder does not exist), 1 model / continuation error (its message on stderr).
Heavy imports happen inside the handlers (``--help`` stays fast).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from cdpr_stability.cli.arguments import EXIT_BAD_INPUT, finite, nonnegative, positive

if TYPE_CHECKING:
    from cdpr_stability.model import CDPRParams

STUDY_OMEGA0 = {"pid": 0.5, "pd": 0.8}
PAPER_OMEGA0_RANGE = {"pid": (0.2, 0.65), "pd": (0.1, 1.0)}
#: (option, CDPRParams field, help text with unit, Table I value as printed in --help)
PHYSICAL = (("mass", "m", "platform mass m [kg]", "1"),
            ("inertia", "inertia", "winder inertia I [kg m²]", "5e-05"),
            ("radius", "radius", "winder radius R [m]", "0.05"),
            ("friction", "b", "viscous friction b [N/(m/s)]", "0.7"),
            ("damping_ratio", "xi", "design damping ratio ξ [-]", "0.7"),
            ("mean_torque", "c_moy", "mean winding torque C_moy [N m]", "0.05"))
FIELD_OPTION = {name: "--" + flag.replace("_", "-") for flag, name, _t, _v in PHYSICAL}
FIELD_OPTION["omega0"] = "--omega0"
FIELD_OPTION["winders"] = "--params (winders)"
COMMON_JSON_KEYS = ("controller (pd|pid), omega0 [rad/s], params {m [kg], inertia [kg m²], radius [m], b [N s/m], "
                    "xi [-], c_moy [N m], winders [[x, y] m]}, min_tension [N] (the requested minimum)")


def _output_file(kind: str, suffixes: tuple[str, ...]):
    """An argparse type for a file the command writes: one of ``suffixes``, in a folder that exists."""
    def check(text: str) -> str:
        if not text.lower().endswith(suffixes):
            raise argparse.ArgumentTypeError(f"{kind} file must end in {' or '.join(suffixes)}, got {text!r}")
        # a file is written where asked, never into folders created on the way
        if not Path(text).expanduser().parent.is_dir():
            raise argparse.ArgumentTypeError(f"the folder of {text!r} does not exist")
        return text
    return check


_plot_file = _output_file("plot", (".png", ".svg"))
_export_file = _output_file("export", (".csv", ".npz"))


def count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v


def _dpi(text: str) -> int:
    v = count(text)
    if not 30 <= v <= 1200:
        raise argparse.ArgumentTypeError(f"must be in [30, 1200], got {text!r}")
    return v


def model_options() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("model")
    g.add_argument("--params", metavar="FILE",
                   help="ROS params file (as `up --params`): controller, ω0, Table I values and winders from its "
                        "plant section; the options below override it")
    g.add_argument("--controller", choices=("pd", "pid"), help="controller (default: --params, else pid)")
    g.add_argument("--omega0", type=positive, metavar="RAD_S",
                   help="natural frequency ω0 [rad/s] (default: PID 0.5, PD 0.8)")
    for flag, _name, text, value in PHYSICAL:
        g.add_argument("--" + flag.replace("_", "-"), dest=flag, type=finite, metavar="V",
                       help=f"{text} (default: Table I, {value})")
    g.add_argument("--min-tension", type=nonnegative, default=0.0, metavar="N",
                   help="minimum cable tension for the usable domain [N] (default 0)")
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print the result as JSON on stdout (keys below)")
    o.add_argument("--plot", type=_plot_file, metavar="FILE", help="write a figure (.png or .svg; its folder must exist)")
    o.add_argument("--dpi", type=_dpi, default=150, help="resolution of a PNG figure [dots per inch] (default 150)")
    return p


def json_epilog(keys: str) -> str:
    return f"JSON keys (--json): {COMMON_JSON_KEYS}; {keys}"


def _angle_option(parser: argparse.ArgumentParser, default: str = "0 and 90") -> None:
    parser.add_argument("--angle", type=finite, action="append", metavar="DEG",
                        help=f"direction φ of the ray q_r = r (cos φ, sin φ) [deg] (repeatable; default {default})")


def reference_arguments(parser: argparse.ArgumentParser) -> None:
    """The positionals X_R Y_R: the reference q_r [m]."""
    parser.add_argument("x_r", type=finite, metavar="X_R", help="reference x_r [m]")
    parser.add_argument("y_r", type=finite, metavar="Y_R", help="reference y_r [m]")


def export_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--export", type=_export_file, metavar="FILE",
                        help=f"write {what} as .csv (one table) or .npz (arrays by name)")


def add_command(subparsers, name: str, **kwargs) -> argparse.ArgumentParser:
    import textwrap

    # the raw formatter keeps the text as given: wrapped here for a terminal, words and "codim-2" unbroken
    for key in ("description", "epilog"):
        if key in kwargs:
            kwargs[key] = textwrap.fill(kwargs[key], width=100, break_on_hyphens=False, break_long_words=False)
    return subparsers.add_parser(name, **kwargs)


SPECIAL_KEYS = ("{kind (LP|H|BP|EP), r [m], q_ref [m], position [m], n_unstable_after, omega [rad/s], l1, a}")


def register(subparsers: argparse._SubParsersAction) -> None:
    common = model_options()
    fmt = argparse.RawDescriptionHelpFormatter

    ray = add_command(
        subparsers, "ray", parents=[common], formatter_class=fmt,
        help="continuation from the centre along rays: first loss of stability and special points",
        description="One-parameter continuation (engine) of the centre equilibrium in r, q_r = r(cos φ, sin φ), "
                    "for each --angle; the first loss of stability and every special point (LP, H, BP) on the way, "
                    "cross-checked by the independent ray oracle, and where the stable branch ends: at the first "
                    "loss of stability, where the equilibrium leaves the winder triangle, or at --rmax. --plot: the "
                    "branches in the equilibrium-position plane (paper Figs. 4a/5a) and the bifurcation diagram "
                    "(r against the distance of the equilibrium from the centre).",
        epilog=json_epilog("rays: [{angle_deg [deg], first_instability: {kind (fold|hopf|branch_point|none), r [m], "
                       "q_ref [m], position [m], omega [rad/s], l1, inside_workspace}, oracle: {kind, r [m]}, "
                       f"special_points: [{SPECIAL_KEYS}], r_workspace [m] (where the equilibrium leaves the winder "
                       "triangle; null: not on the branch), termination (fold|hopf|branch_point|left_workspace|rmax|"
                       "<engine reason>), r_end [m] (where the stable part in the workspace ends), continuation "
                       "{termination, r_end [m]} (the engine's run)}]"))
    _angle_option(ray)
    ray.add_argument("--rmax", type=positive, default=0.6, metavar="M", help="largest r to continue to [m] (default 0.6)")
    export_option(ray, "each ray's branch (Branch.to_csv / to_npz: r, state, eigenvalues, stability, special "
                        "points; one file per ray, FILE_phi<deg>.csv, when there are several)")
    ray.set_defaults(handler=guarded(run_ray))

    dom = add_command(
        subparsers, "domain", parents=[common], formatter_class=fmt,
        help="usable-domain boundary, stable boundary, special points, areas, certification, Hopf criticality",
        description="The usable domain U = stable ∩ tension-feasible ∩ workspace (load_or_compute, cached). "
                    "A Hopf stability boundary is cut at its GH points into arcs, each classified by the sign "
                    "of l1 on its middle ray: supercritical (soft: a small stable oscillation past it) or "
                    "subcritical (hard: an unstable cycle inside the domain shrinks the basin). "
                    "--plot: the boundary in the reference plane coloured by vertex kind (zoomed on the domain, "
                    "the winder triangle as an inset) and the stability boundary's image in the "
                    "equilibrium-position plane.",
        epilog=json_epilog("domain_id, area [m²], stable_area [m²], boundary_curve (fold|hopf), kind_counts {kind: "
                       "vertices}, special_points [{kind, q_ref [m], position [m], data {omega [rad/s], l1, "
                       "phi_deg [deg], r [m], ...}}], certification {samples, min_decay_rate [1/s], certified, "
                       "pockets}, radial_extent {r_min [m], r_max [m]}, info (timings [s]), usable_boundary [[x_r "
                       "[m], y_r [m], kind (fold|hopf|branch_point|tension|workspace)]...], hopf_arcs [{from_deg, "
                       "to_deg, mid_deg [deg], r_mid [m], l1, criticality (supercritical|subcritical|undetermined)}] "
                       "(a Hopf boundary cut at its GH points; [] for a fold boundary)"))
    dom.add_argument("--cache-dir", metavar="DIR", help="domain cache directory (default ~/.cache/cdpr_stability)")
    export_option(dom, "the usable and stable boundaries (x_r, y_r, kind; equilibrium x, y)")
    dom.set_defaults(handler=guarded(run_domain))

    cyc = add_command(
        subparsers, "cycles", parents=[common], formatter_class=fmt,
        help="the oscillations born where a ray crosses a Hopf boundary (limit cycles in r)",
        description="For each --angle, the first Hopf point on the ray and the family of limit cycles born "
                    "there (engine: orthogonal collocation, Floquet multipliers), continued in r: "
                    "supercritical (l1 < 0): stable cycles past the boundary, the sustained oscillation a "
                    "reference there gives; subcritical (l1 > 0): unstable cycles inside the stable domain, "
                    "each bounding the basin of attraction of the equilibrium at its r. The text shows about "
                    "9 cycles per ray (--json lists all). A PD boundary has no Hopf point (folds and branch "
                    "points only): no cycles are born on it. --plot: the orbits in the (x, y) plane and their "
                    "position amplitude against r − r_H.",
        epilog=json_epilog("rays: [{angle_deg [deg], r_hopf [m], omega [rad/s], period_at_onset [s], l1, criticality "
                       "(supercritical|subcritical|undetermined), cycles: [{r [m], period [s], position_amplitude [m], "
                       "stable, state0 (state on the orbit at t = 0), floquet_multipliers [[re, im]...] (the "
                       "trivial one, closest to 1, included)}]}]"))
    _angle_option(cyc)
    cyc.add_argument("--points", type=count, default=40, metavar="N", help="cycles per ray (default 40)")
    export_option(cyc, "each family's limit-cycle branch (Branch.to_csv / to_npz: r, period, Floquet "
                        "multipliers, stability; one file per ray, FILE_phi<deg>.csv, when there are several)")
    cyc.set_defaults(handler=guarded(run_cycles))

    from .surface import register as register_surface

    register_surface(subparsers, common)

    mar = add_command(
        subparsers, "margin", parents=[common], formatter_class=fmt,
        help="signed margin of a reference to the usable-domain boundary",
        description="Signed distance of q_r = (X_R, Y_R) to the usable-domain boundary (+ inside), the "
                    "classification reason and the nearest boundary point and kind.",
        epilog=json_epilog("q_ref [m], margin [m] (+ inside), inside, reason, nearest_kind, nearest_point [m], domain_id"))
    reference_arguments(mar)
    mar.add_argument("--cache-dir", metavar="DIR", help="domain cache directory (default ~/.cache/cdpr_stability)")
    mar.set_defaults(handler=guarded(run_margin))

    from .response import WORDS

    sim = add_command(
        subparsers, "simulate", parents=[common], formatter_class=fmt,
        help="time response to a reference step (confirms a boundary from inside / outside)",
        description="Integrates the closed loop (model.simulate, DOP853) from rest at --from (default the "
                    "centre) with the reference (X_R, Y_R). The verdict comes from the model first: the "
                    "equilibrium connected to the centre and its eigenvalues (stable: where the response goes; "
                    "unstable: never settled on; none: past a fold), then the envelope of the deviation from it, "
                    "window by window. Without --duration, the duration follows the slowest mode (e^12 of decay "
                    "or growth and 20 of its periods, 20 s to 3000 s). Events (winder reached, workspace left, a "
                    "cable's tension crossing --min-tension) are listed.",
        epilog=json_epilog(f"q_ref [m], start [m], duration [s], outcome ({'|'.join(WORDS)}), termination, final_time "
                       "[s], final_position [m], equilibrium_position [m] (null: none connected to the centre), "
                       "equilibrium_stable, slowest_eigenvalue [re, im] [1/s], observed_min_tension [N], "
                       "amplitude_early, amplitude_late [m] (envelope of the deviation from the equilibrium: first "
                       "and last window of the second half), growth_rate [1/s] (of that envelope), window [s], "
                       "settle_time_estimate [s] (to 1e-6 m; stable equilibrium only), events [{kind "
                       "(winder_reached|left_workspace|cable_slack|cable_taut), time [s], index (winder / edge / "
                       "cable, 0-based)}]"))
    reference_arguments(sim)
    sim.add_argument("--duration", type=positive, metavar="S",
                     help="simulated time [s] (default: from the slowest mode of the equilibrium, 20 s to 3000 s)")
    sim.add_argument("--from", dest="start", type=finite, nargs=2, metavar=("X", "Y"), default=(0.0, 0.0),
                     help="start position at rest [m] (default 0 0)")
    sim.set_defaults(handler=guarded(run_simulate))


# ------------------------------------------------------------------------------ plumbing
def guarded(handler):
    """A parameter the model refuses → one line, exit 2 (bad input, like an argument); typed model /
    continuation errors → their message on stderr, exit 1."""

    def run(args: argparse.Namespace) -> int:
        from cdpr_stability.continuation import ContinuationError
        from cdpr_stability.model import ModelError, ModelParameterError
        from cdpr_stability.rosenv import InputError

        try:
            return handler(args)
        except InputError as error:            # --params FILE: a file from outside, one line
            print(f"cdpr-stability {args.command}: error: argument --params: {error} (see --help)", file=sys.stderr)
            return EXIT_BAD_INPUT
        except ModelParameterError as error:
            option = FIELD_OPTION.get(error.field)
            where = f"argument {option}: " if option else ""
            print(f"cdpr-stability {args.command}: error: {where}{error} (see --help)", file=sys.stderr)
            return EXIT_BAD_INPUT
        except (ModelError, ContinuationError, ValueError, RuntimeError, ArithmeticError) as error:
            print(f"{args.command}: error: {type(error).__name__}: {error}", file=sys.stderr)
            return 1

    return run


@dataclass(frozen=True)
class ResolvedModel:
    """The model a command runs: the parameters, controller and ω0 its options, ``--params FILE`` and Table I
    resolve to (:func:`model_from_args`); ``description``: that resolution in one line when a file was read
    (printed before the result), else ''."""

    params: "CDPRParams"
    controller: str
    omega0: float
    description: str = ""


def model_from_args(args: argparse.Namespace) -> ResolvedModel:
    """The command's model: each value from its option, else from ``--params FILE``'s plant section, else
    Table I (controller: pid; ω0: the study's, PID 0.5, PD 0.8).  ``args`` is left as parsed."""
    from cdpr_stability.cli.params_file import plant_values
    from cdpr_stability.model import CDPRParams, validate_omega0

    from_file = plant_values(args.params) if args.params else {}
    controller = args.controller or from_file.get("controller", "pid")
    overrides = {name: getattr(args, flag) if getattr(args, flag) is not None else from_file.get(flag)
                 for flag, name, _t, _v in PHYSICAL}
    overrides = {name: value for name, value in overrides.items() if value is not None}
    if "winders" in from_file:
        overrides["winders"] = from_file["winders"]
    params = CDPRParams().replace(**overrides) if overrides else CDPRParams()
    omega0 = validate_omega0(args.omega0 if args.omega0 is not None
                             else from_file.get("omega0", STUDY_OMEGA0[controller]))
    description = ""
    if args.params:   # what the file and the options resolved to, printed before the result (emit)
        winders = ", ".join(f"({x:g}, {y:g})" for x, y in params.winders)
        description = (f"model ({args.params}, options override): {controller.upper()} ω0 = {omega0:g} "
                       f"rad/s, m = {params.m:g} kg, I = {params.inertia:g} kg m², R = {params.radius:g} m, "
                       f"b = {params.b:g} N s/m, ξ = {params.xi:g}, C_moy = {params.c_moy:g} N m, winders "
                       f"{winders} m")
    return ResolvedModel(params, controller, omega0, description)


def json_header(args: argparse.Namespace, model: ResolvedModel) -> dict:
    return {"controller": model.controller, "omega0": model.omega0, "params": model.params.to_dict(),
            "min_tension": args.min_tension}


def emit(args: argparse.Namespace, result: dict, lines: list[str], model: ResolvedModel | None = None) -> None:
    """The result as JSON (``--json``) or its lines, after the model's description when it has one."""
    if model is not None and model.description:
        lines = [model.description, *lines]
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
    if isinstance(v, (complex, np.complexfloating)):
        return [_jsonable(float(v.real)), _jsonable(float(v.imag))]
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    return v


def _degrees(data: dict) -> dict:
    """A special point's data with its direction in degrees only (``phi`` [rad] → ``phi_deg``)."""
    out = {k: v for k, v in data.items() if k != "phi"}
    if "phi" in data:
        out["phi_deg"] = math.degrees(float(data["phi"]))
    return out


def _fmt_m(value: float, sign: str = "") -> str:
    """A length [m] for a line of text: 6 decimals in the workspace's range, else 4 significant digits
    (1e308 as 1e+308, not as a 309-digit number)."""
    return f"{value:{sign}.6f}" if abs(value) < 1e4 else f"{value:{sign}.4g}"


def _fmt_xy(v) -> str:
    return f"({_fmt_m(v[0])}, {_fmt_m(v[1])})"


def _title(model: ResolvedModel) -> str:
    return f"{model.controller.upper()}, ω0 = {model.omega0:g} rad/s"


def _saved(args, lines: list[str]) -> None:
    lines.append(f"plot: {args.plot}")


# ----------------------------------------------------------------------------------- ray
KIND_NAMES_SP = {"LP": "fold", "H": "hopf", "BP": "branch_point"}


def _workspace_exit(r, xy, winders):
    """(r where the branch's equilibrium first leaves the winder triangle, the index of its first point
    outside); (None, len) if it stays inside.  Linear in the edge distance between the two points."""
    import numpy as np

    from cdpr_stability.model.geometry import edge_distances

    ed = np.min(edge_distances(np.asarray(xy), winders), axis=1)
    out = np.flatnonzero(ed <= 0.0)
    if not out.size:
        return None, len(r)
    k = int(out[0])
    if k == 0:
        return float(r[0]), 0
    f = ed[k - 1] / (ed[k - 1] - ed[k])
    return float(r[k - 1] + f * (r[k] - r[k - 1])), k


def _ray_result(cl, deg: float, rmax: float) -> tuple[dict, dict]:
    import numpy as np

    from cdpr_stability.continuation import ContinuationSettings
    from cdpr_stability.domain import continue_ray, ray_oracle
    from cdpr_stability.domain.kinds import BoundaryKind, ray_direction

    phi = math.radians(deg)
    st = ContinuationSettings(init_step=0.005, max_step=0.02, max_points=800, bounds={"r": (-1e-9, rmax)})
    rb = continue_ray(cl, phi, r_max=rmax, settings=st)
    br = rb.branch
    nun = br.n_unstable
    r_all = br.param("r")
    sps = []
    for sp in rb.special_points:
        d = {"kind": sp.kind.value, "r": float(sp.p[0]), "q_ref": (float(sp.p[0]) * ray_direction(phi)).tolist(),
             "position": [float(sp.x[0]), float(sp.x[1])],
             "n_unstable_after": int(nun[min(sp.index + 1, len(nun) - 1)])}
        for key in ("omega", "l1", "a"):
            if key in sp.data:
                d[key] = float(sp.data[key])
        sps.append(d)
    r_ws, k_ws = _workspace_exit(r_all, br.x[:, 0:2], cl.winders)
    first = {"kind": "none", "r": None, "q_ref": None, "position": None, "omega": None, "l1": None,
             "inside_workspace": None}
    if rb.first_loss is not None:
        sp = rb.first_loss
        first = {"kind": KIND_NAMES_SP[sp.kind.value], "r": rb.first_loss_r,
                 "q_ref": (rb.first_loss_r * ray_direction(phi)).tolist(),
                 "position": [float(sp.x[0]), float(sp.x[1])],
                 "omega": float(sp.data.get("omega", 0.0)) if sp.kind.value == "H" else 0.0,
                 "l1": float(sp.data["l1"]) if "l1" in sp.data else None,
                 "inside_workspace": bool(sp.index < k_ws)}
    engine_term = br.termination.value if br.termination else None
    at_winder = rb.first_loss_kind == BoundaryKind.WORKSPACE   # the branch runs into a winder (singular model)
    if at_winder:
        first = {key: None for key in first} | {"kind": "none"}
    if at_winder and (r_ws is None or rb.first_loss_r <= r_ws):
        termination, r_end = "left_workspace", float(rb.first_loss_r)
    elif rb.first_loss is not None and rb.first_loss.index < k_ws:
        termination, r_end = first["kind"], float(rb.first_loss_r)
    elif r_ws is not None:
        termination, r_end = "left_workspace", r_ws
    elif r_all[-1] >= rmax * (1 - 1e-9):
        termination, r_end = "rmax", float(rmax)
    else:
        termination, r_end = engine_term, float(r_all[-1])
    orc = ray_oracle(cl, phi, r_max=rmax, tol=1e-12)
    ray = {"angle_deg": deg, "first_instability": first,
           "oracle": {"kind": orc.kind.name.lower(), "r": orc.r if orc.kind.name != "NONE" else None},
           "special_points": sps, "r_workspace": r_ws, "termination": termination, "r_end": r_end,
           "continuation": {"termination": engine_term, "r_end": float(r_all[-1])}}
    plot = {"angle_deg": deg, "r": r_all, "state": br.x, "branch_xy": br.x[:, :2], "stable": nun == 0,
            "special_points": sps, "inside": np.arange(len(r_all)) < k_ws, "r_workspace": r_ws,
            "n_unstable": nun, "branch": br, "max_real": np.max(np.real(br.eigenvalues), axis=1)}
    return ray, plot


TERMINATION_WORDS = {"left_workspace": "the equilibrium leaves the winder triangle",
                     "rmax": "--rmax reached", "fold": "fold", "hopf": "Hopf", "branch_point": "branch point"}


def run_ray(args: argparse.Namespace) -> int:
    from cdpr_stability.model import ClosedLoop

    model = model_from_args(args)
    params, controller, omega0 = model.params, model.controller, model.omega0
    cl = ClosedLoop(params, controller, omega0)
    out = json_header(args, model)
    out["rays"] = []
    lines = [f"ray: {_title(model)}, r ≤ {args.rmax:g} m"]
    plot_rays = []
    for deg in args.angle or [0.0, 90.0]:
        ray, plot = _ray_result(cl, deg, args.rmax)
        out["rays"].append(ray)
        plot_rays.append(plot)
        first = ray["first_instability"]
        how = TERMINATION_WORDS.get(ray["termination"], f"continuation stopped: {ray['termination']}")
        if first["kind"] == "none" or not first["inside_workspace"]:
            lines.append(f"  φ={deg:g}°: stable up to r = {ray['r_end']:.6f} m ({how}); "
                         f"termination {ray['termination']}, r_end {ray['r_end']:.6f} m")
            if first["kind"] != "none":
                lines.append(f"     then {first['kind']} at r={first['r']:.8f} m, outside the winder triangle")
        else:
            extra = f", ω={first['omega']:.6f} rad/s, l1={first['l1']:.4g}" if first["kind"] == "hopf" else ""
            lines.append(f"  φ={deg:g}°: first loss of stability: {first['kind']} at r={first['r']:.8f} m, "
                         f"q_r={_fmt_xy(first['q_ref'])}, equilibrium {_fmt_xy(first['position'])}{extra} "
                         f"[oracle: {ray['oracle']['kind']} r={ray['oracle']['r'] or float('nan'):.8f}]; "
                         f"termination {ray['termination']}, r_end {ray['r_end']:.6f} m")
        for d in ray["special_points"]:
            if d["kind"] == "EP":
                continue
            extra = "".join(f" {k}={d[k]:.4g}" for k in ("omega", "l1", "a") if k in d)
            lines.append(f"     {d['kind']:>2} r={d['r']:.6f} m, equilibrium {_fmt_xy(d['position'])}{extra}")
    if args.export:
        from .export import export_rays

        written = export_rays(args.export, plot_rays)
        lines.append("export: " + ", ".join(map(str, written)))
    if args.plot:
        from .plots import plot_rays as _plot

        _plot(args.plot, plot_rays, cl.winders, f"{_title(model)}: equilibrium branches along rays",
              dpi=args.dpi)
        _saved(args, lines)
    emit(args, out, lines, model)
    return 0


# -------------------------------------------------------------------------------- domain
def _domain(args, model: ResolvedModel):
    from cdpr_stability.domain import load_or_compute

    return load_or_compute(model.params, model.controller, model.omega0, min_tension=args.min_tension,
                           cache_dir=getattr(args, "cache_dir", None))


def _hopf_arcs(params, controller: str, omega0: float, gh_phis: list[float]) -> list[dict]:
    from cdpr_stability.domain.criticality import hopf_arcs
    from cdpr_stability.model import ClosedLoop

    return [a.to_dict() for a in hopf_arcs(ClosedLoop(params, controller, omega0), gh_phis)]


def _kind_name(k: int) -> str:
    from cdpr_stability.domain import BoundaryKind

    return BoundaryKind(int(k)).name.lower()


def run_domain(args: argparse.Namespace) -> int:
    import numpy as np

    model = model_from_args(args)
    params, controller, omega0 = model.params, model.controller, model.omega0
    dom = _domain(args, model)
    counts = {_kind_name(k): int(n) for k, n in zip(*np.unique(dom.kinds, return_counts=True))}
    cert = dom.certification.to_dict()
    sps = [{"kind": s["kind"], "q_ref": s["q_ref"], "position": s["state"][:2], "data": _degrees(s.get("data", {}))}
           for s in dom.special_points]
    out = dict(json_header(args, model), domain_id=dom.domain_id, area=dom.area, stable_area=dom.stable_area,
               boundary_curve=dom.info.get("boundary_curve"), kind_counts=counts, special_points=sps,
               certification=cert, radial_extent={"r_min": float(dom.r.min()), "r_max": float(dom.r.max())},
               info=dom.info,
               usable_boundary=[[float(x), float(y), _kind_name(k)] for (x, y), k in zip(dom.vertices, dom.kinds)])
    lines = [f"domain: {_title(model)}, min tension {args.min_tension:g} N (id {dom.domain_id[:12]})",
             f"  usable area {dom.area:.6f} m², stable area {dom.stable_area:.6f} m², boundary curve "
             f"{out['boundary_curve']}, r ∈ [{dom.r.min():.5f}, {dom.r.max():.5f}] m",
             "  boundary vertices by kind: " + ", ".join(f"{k} {n}" for k, n in counts.items()),
             f"  certification: {cert['samples']} samples, min decay rate {cert['min_decay_rate']:.4g} 1/s, "
             f"{'certified' if cert['certified'] else 'NOT certified: %d pockets' % len(cert['pockets'])}"]
    for s in sps:
        where = f" (φ = {s['data']['phi_deg']:.2f}°)" if "phi_deg" in s["data"] else ""
        lines.append(f"  {s['kind']:>2} at q_r={_fmt_xy(s['q_ref'])} m{where}, equilibrium {_fmt_xy(s['position'])} m"
                     + ("  (branch point on its ray)" if s["data"].get("branch_point") else ""))
    gh = [math.radians(s["data"]["phi_deg"]) for s in sps if s["kind"] == "GH"]
    out["hopf_arcs"] = _hopf_arcs(params, controller, omega0, gh) if out["boundary_curve"] == "hopf" else []
    for a in out["hopf_arcs"]:
        lines.append(f"  Hopf arc {a['from_deg']:7.2f}° .. {a['to_deg']:7.2f}°: {a['criticality']:<13} "
                     f"(l1 = {a['l1']:+.4g} at {a['mid_deg']:.1f}°, r = {a['r_mid']:.5f} m)")
    if args.export:
        from .export import export_domain

        export_domain(args.export, dom)
        lines.append(f"export: {args.export}")
    if args.plot:
        from .plots import plot_domain

        plot_domain(args.plot, dom, params.winders_array, _title(model), hopf_arcs=out["hopf_arcs"],
                    dpi=args.dpi)
        _saved(args, lines)
    emit(args, out, lines, model)
    return 0


# -------------------------------------------------------------------------------- cycles
#: about this many cycles of each family in the text (the JSON has all)
CYCLES_SHOWN = 9


def _shown(n: int) -> list[int]:
    step = max(1, math.ceil((n - 1) / (CYCLES_SHOWN - 1)))
    idx = list(range(0, n, step))
    if idx[-1] != n - 1:
        idx.append(n - 1)
    return idx


def run_cycles(args: argparse.Namespace) -> int:
    from cdpr_stability.domain.cycles import NoHopfOnRayError, ray_cycles
    from cdpr_stability.model import ClosedLoop

    model = model_from_args(args)
    params, controller, omega0 = model.params, model.controller, model.omega0
    cl = ClosedLoop(params, controller, omega0)
    out = dict(json_header(args, model), rays=[])
    lines = [f"cycles: {_title(model)}"]
    families = []
    for deg in args.angle or [0.0, 90.0]:
        try:
            fam = ray_cycles(cl, math.radians(deg), max_points=args.points)
        except NoHopfOnRayError as error:
            why = ("a PD stability boundary has no Hopf point (folds and branch points only), so no limit "
                   "cycles are born on it; " if controller == "pd" else "")
            print(f"cycles: error: {why}no cycles on the ray φ={deg:g}°: {error}", file=sys.stderr)
            return 1
        families.append(fam)
        cycles = []
        for c, pt in zip(fam.cycles, fam.branch.points):
            cycles.append(dict(c.to_dict(), floquet_multipliers=[[float(m.real), float(m.imag)]
                                                                 for m in pt.eigenvalues]))
        out["rays"].append({"angle_deg": deg, "r_hopf": fam.r_hopf, "omega": fam.omega,
                            "period_at_onset": 2 * math.pi / fam.omega, "l1": fam.l1, "criticality": fam.criticality,
                            "cycles": cycles})
        side = "past the boundary (r > r_H)" if fam.criticality == "supercritical" else \
            "inside the stable domain (r < r_H), each bounding the basin of attraction at its r"
        shown = _shown(len(fam.cycles)) if fam.cycles else []
        lines.append(f"  φ={deg:g}°: Hopf at r={fam.r_hopf:.8f} m, ω={fam.omega:.6f} rad/s "
                     f"(T={2 * math.pi / fam.omega:.4f} s), l1={fam.l1:+.4g}: {fam.criticality}; cycles {side}; "
                     f"{len(shown)} of {len(fam.cycles)} cycles shown (--json: all)")
        for k in shown:
            c = fam.cycles[k]
            lines.append(f"     #{k + 1:<3} r={c.r:.8f} m (r − r_H = {c.r - fam.r_hopf:+.3e} m)  T={c.period:.4f} s  "
                         f"position amplitude {c.position_amplitude:.4g} m  {'stable' if c.stable else 'unstable'}")
    if args.export:
        from .export import export_cycles

        written = export_cycles(args.export, families)
        lines.append("export: " + ", ".join(map(str, written)))
    if args.plot:
        from .plots import plot_cycles

        plot_cycles(args.plot, families, f"{_title(model)}: limit cycles born at the Hopf points",
                    dpi=args.dpi)
        _saved(args, lines)
    emit(args, out, lines, model)
    return 0


# ------------------------------------------------------------------------------- surface: .surface


# -------------------------------------------------------------------------------- margin
def run_margin(args: argparse.Namespace) -> int:
    import numpy as np

    model = model_from_args(args)
    params = model.params
    dom = _domain(args, model)
    q = np.array([args.x_r, args.y_r])
    d, kinds, near = dom.margin(q[None])
    inside, reason = dom.classify(q)
    out = dict(json_header(args, model), q_ref=q.tolist(), margin=float(d[0]), inside=bool(inside),
               reason=reason, nearest_kind=_kind_name(kinds[0]), nearest_point=near[0].tolist(),
               domain_id=dom.domain_id)
    lines = [f"margin: q_r={_fmt_xy(q)} m {_title(model)}: margin {_fmt_m(d[0], '+')} m, "
             f"{'inside' if inside else 'outside'} ({reason}); nearest boundary {out['nearest_kind']} at "
             f"{_fmt_xy(near[0])} m"]
    if args.plot:
        from .plots import plot_margin

        plot_margin(args.plot, dom, params.winders_array, q, near[0], float(d[0]), reason,
                    _title(model), dpi=args.dpi)
        _saved(args, lines)
    emit(args, out, lines, model)
    return 0


# ------------------------------------------------------------------------------ simulate
EVENT_WORDS = {"winder_reached": "reached winder A{n}", "left_workspace": "crossed the workspace edge opposite A{n}",
               "cable_slack": "cable {n} below the minimum tension", "cable_taut": "cable {n} back above the minimum tension"}


def run_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from cdpr_stability.model import ClosedLoop, simulate

    from .response import auto_duration, classify, connected_equilibrium, model_reason

    model = model_from_args(args)
    params, controller, omega0 = model.params, model.controller, model.omega0
    cl = ClosedLoop(params, controller, omega0)
    q = np.array([args.x_r, args.y_r])
    eq = connected_equilibrium(cl, q)
    duration = args.duration if args.duration is not None else auto_duration(eq)
    x0 = np.zeros(cl.n_states)
    x0[0:2] = args.start
    t_eval = np.linspace(0.0, duration, int(min(max(400, 20 * duration), 100_000)) + 1)
    res = simulate(cl, x0, q, duration, t_eval=t_eval, gamma_min=args.min_tension * params.radius)
    X, t = res.states, res.t
    v = classify(res, eq)
    min_t = float(np.min(res.tensions)) if res.tensions.size else float("nan")
    events = [{"kind": e.kind.value, "time": e.time, "index": e.index} for e in res.events]
    eq_pos = eq.state[0:2].tolist() if eq.state is not None else None
    out = dict(json_header(args, model), q_ref=q.tolist(), start=list(args.start), duration=duration,
               outcome=v.outcome, termination=res.termination.value, final_time=float(t[-1]),
               final_position=X[-1, 0:2].tolist(), equilibrium_position=eq_pos, equilibrium_stable=eq.stable,
               slowest_eigenvalue=eq.slowest, observed_min_tension=min_t, amplitude_early=v.amplitude_early,
               amplitude_late=v.amplitude_late, growth_rate=v.growth_rate, window=v.window,
               settle_time_estimate=v.settle_time, events=events)
    chosen = "" if args.duration is not None else " (from the slowest mode)"
    lines = [f"simulate: {_title(model)}, q_r={_fmt_xy(q)} m from {_fmt_xy(args.start)} m, "
             f"{duration:.4g} s{chosen}: {v.words} at t={t[-1]:.2f} s",
             f"  model: {model_reason(eq)}"
             + (f", at {_fmt_xy(eq_pos)} m" if eq_pos else ""),
             f"  final position {_fmt_xy(X[-1, 0:2])} m; deviation envelope {v.amplitude_early:.3g} m → "
             f"{v.amplitude_late:.3g} m over the second half (windows of {v.window:.3g} s, growth rate "
             f"{v.growth_rate:+.3g} 1/s); min tension {min_t:.4g} N"]
    if v.settle_time is not None:
        lines.append(f"  settles to 1e-6 m at about t = {v.settle_time:.0f} s (slowest mode)")
    if events:
        lines.append(f"  {len(events)} event{'s' if len(events) > 1 else ''}:")
        for e in events:
            lines.append(f"     t={e['time']:.3f} s  {EVENT_WORDS[e['kind']].format(n=e['index'] + 1)}")
    else:
        lines.append("  no events")
    if args.plot:
        from .plots import plot_simulation

        dom = _domain(args, model)
        plot_simulation(args.plot, res, cl.winders, f"{_title(model)}, q_r = {_fmt_xy(q)} m: {v.words}",
                        equilibrium=eq_pos, min_tension=args.min_tension, boundary=(dom.vertices, dom.kinds),
                        stable_image=dom.stable_q_eq,
                        dpi=args.dpi)
        _saved(args, lines)
    emit(args, out, lines, model)
    return 0
