"""The "ours" side of bench/compare_auto.py: one small adapter per model around
cdpr_stability.continuation (our engine).

Each adapter returns ``{quantity_id: (value, seconds, n_points)}`` using the same quantity ids as
the AUTO side (see compare_auto.py), where seconds / n_points are those of the run that produced
the value.  Raise EngineUnavailable (with the reason) when the engine cannot do it yet; the table
then says "ours: engine not available". An adapter that can do only part returns what it has plus
``"_unavailable": reason``.

Calls the engine's API directly: ContinuationProblem, ContinuationSettings,
continue_equilibrium(pb, free=, settings=), continue_fold_curve / continue_hopf_curve(pb, point,
free=(a, b), settings=) -> Branch (SpecialPoint / PointKind).
Lorenz: "ours" starts directly on the nontrivial branch at r = 2 (AUTO switches at the BP, ISW = -1).
"""

from __future__ import annotations

import math
import time

import numpy as np

import models


class EngineUnavailable(RuntimeError):
    pass


def _engine():
    try:
        import cdpr_stability.continuation as cont
    except Exception as exc:
        raise EngineUnavailable(f"import cdpr_stability.continuation failed: {exc!r}") from exc
    return cont


def _problem(cont, m: models.Model, free):
    kw = {} if getattr(m, "fjac", None) is None else {"f_and_jacobians": m.fjac}
    for key, attr in (("f_many", "f_many"), ("f_and_jacobians_many", "fjac_many")):    # vectorised forms
        if getattr(m, attr, None) is not None:
            kw[key] = getattr(m, attr)
    return cont.ContinuationProblem(m.f, m.x0, m.p0, param_names=m.param_names, free=free,
                                    jac_x=m.jac_x, jac_p=m.jac_p, name=m.name, **kw)


def _kind(sp) -> str:
    k = getattr(sp, "kind", "")
    return getattr(k, "value", str(k))


def _eq(m: models.Model, free: str, bounds: tuple[float, float], stop_kinds=(), **settings):
    """One-parameter equilibrium run: (branch, seconds); ``stop_kinds``: end at the first of these
    special points, as the AUTO run's STOP does (the same work on both sides)."""
    cont = _engine()
    s = cont.ContinuationSettings(bounds={free: bounds}, locate_tol=1e-12, fun_tol=1e-10, var_tol=1e-10,
                                  stop_at=frozenset(stop_kinds), **settings)
    prob = _problem(cont, m, free)
    t0 = time.perf_counter()
    branch = cont.continue_equilibrium(prob, free=free, settings=s)
    return branch, time.perf_counter() - t0


def _first(branch, kind: str):
    for sp in branch.special_points:
        if _kind(sp) == kind:
            return sp
    raise EngineUnavailable(f"engine found no {kind} on the branch ({[_kind(s) for s in branch.special_points]})")


def _codim2(m: models.Model, start_branch, start_point, kind: str, free=("x_r", "y_r"), **settings):
    """Fold (kind 'LP') or Hopf ('H') curve in two parameters from a located point: (branch, seconds)."""
    cont = _engine()
    run = {"LP": cont.continue_fold_curve, "H": cont.continue_hopf_curve}[kind]
    s = cont.ContinuationSettings(locate_tol=1e-12, fun_tol=1e-10, var_tol=1e-10, **settings)
    prob = _problem(cont, m, list(free))
    t0 = time.perf_counter()
    branch = run(prob, start_point, free=tuple(free), settings=s, both_directions=True)
    return branch, time.perf_counter() - t0


def _ray_lines(thetas_deg, ix: int, iy: int) -> dict:
    """User functions (AUTO's UZR on PAR(12) = angle): the signed distance of (x_r, y_r) to the line
    of each ray, ``-sin(theta) x_r + cos(theta) y_r``; one per line (theta and theta + 180 share it)."""
    lines = {}
    for th in thetas_deg:
        key = f"line{math.remainder(th, 180.0) % 180.0:g}"
        c, s = math.cos(math.radians(th)), math.sin(math.radians(th))
        lines.setdefault(key, lambda x, p, c=c, s=s: -s * p[ix] + c * p[iy])
    return lines


def _ray_radius(branch, theta_deg: float, ix: int, iy: int) -> float | None:
    """|q_r| where the two-parameter curve crosses the ray at theta: its UZ point on that ray's line
    (located by the engine, see _ray_lines) on the ray's side of the origin."""
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    for sp in branch.special_points:
        if _kind(sp) == "UZ" and c * sp.p[ix] + s * sp.p[iy] > 0 and abs(-s * sp.p[ix] + c * sp.p[iy]) < 1e-9:
            return float(math.hypot(sp.p[ix], sp.p[iy]))
    return None


# ----------------------------------------------------------------------------- adapters
def ours_brusselator(ids):
    m = models.brusselator()
    br, t = _eq(m, "b", (0.0, 3.0), max_step=0.05, init_step=0.01)
    hb = _first(br, "H")
    out = {"HB b": (float(hb.p[0]), t, len(br))}
    # periodic orbits from the Hopf point (c.bru.2: NTST = 40, NCOL = 4), UZ points at the tabled b
    targets = {q: ids[q]["b"] for q in ids if q.startswith("T at b=")}
    if targets:
        cont = _engine()
        st = cont.ContinuationSettings(max_points=300, max_step=0.3, init_step=0.01, fun_tol=1e-10, var_tol=1e-10,
                                       bounds={"b": (0.0, 3.05)},
                                       user_functions={q: (lambda x, p, b=b: p[0] - b) for q, b in targets.items()})
        t0 = time.perf_counter()
        lc = cont.continue_limit_cycles(_problem(cont, m, "b"), hb, free="b", settings=st, ntst=40, ncol=4)
        tl = time.perf_counter() - t0
        for sp in lc.special("UZ"):
            out[sp.data["function"]] = (float(lc.points[sp.index].data["period"]), tl, len(lc))
    return out


def ours_lorenz(ids):
    m = models.lorenz()
    br, t = _eq(m, "r", (-1.0, 5.0), ("BP",), max_step=0.5, init_step=0.05)      # c.lor: STOP BP1
    bp = _first(br, "BP")
    out = {"BP r": (float(bp.p[0]), t, len(br))}
    # nontrivial branch: start on it (x = y = sqrt(beta (r-1)), z = r - 1) at r = 2
    r0, beta = 2.0, 8.0 / 3.0
    c = math.sqrt(beta * (r0 - 1.0))
    m2 = models.Model("lorenz_nontrivial", m.f, m.jac_x, m.jac_p, [c, c, r0 - 1.0], [r0, 10.0, beta], m.param_names,
                      fjac=m.fjac)
    br2, t2 = _eq(m2, "r", (-1.0, 30.0), max_step=0.5, init_step=0.05, max_points=400)
    out["HB r"] = (float(_first(br2, "H").p[0]), t2, len(br2))
    return out


def _ours_cdpr(kind: str, ids):
    m = models.cdpr(kind)
    ix, iy = m.param_names.index("x_r"), m.param_names.index("y_r")
    first = "H" if kind == "pid" else "LP"
    out = {}
    br, t = _eq(m, "x_r", (-0.1, 0.3), (first,), max_step=0.01, init_step=0.002)     # STOP HB1 / LP1
    sp = _first(br, first)
    out[f"{'HB' if first == 'H' else 'LP'} x_r (+x ray)"] = (float(sp.p[ix]), t, len(br))
    yk = "H" if kind == "pid" else "BP"
    bry, ty = _eq(m, "y_r", (-0.1, 0.5), (yk,), max_step=0.01, init_step=0.002)     # c.cdpr_*.4: STOP HB1 / BP1
    out[f"{'HB' if yk == 'H' else 'BP'} y_r (+y ray)"] = (float(_first(bry, yk).p[iy]), ty, len(bry))
    thetas = [float(q.split()[2].rstrip("deg")) for q in ids if q.startswith("|q_r| at ")]
    try:
        curve, tc = _codim2(m, br, sp, first, max_step=0.005, init_step=0.002, max_points=4000,
                            user_functions=_ray_lines(thetas, ix, iy))
    except EngineUnavailable as exc:   # keep the one-parameter rows
        out["_unavailable"] = f"two-parameter curve: engine not available: {exc}"
        return out
    for qid in ids:
        if qid.startswith("|q_r| at "):
            theta = float(qid.split()[2].rstrip("deg"))
            r = _ray_radius(curve, theta, ix, iy)
            if r is not None:
                out[qid] = (r, tc, len(curve))
    for qid in ids:   # codimension-2 points on the curve (CP for the fold curve, GH for the Hopf curve)
        for k in ("CP", "GH"):
            if qid.startswith(k + " "):
                pts = [s for s in curve.special_points if _kind(s) == k]
                want = ids[qid]["angle"]
                best = min(pts, key=lambda s: abs(math.remainder(math.degrees(math.atan2(s.p[iy], s.p[ix])) - want,
                                                                    360.0)), default=None)
                if best is not None:
                    out[qid] = (float(best.p[ix] if qid.endswith("x_r") else best.p[iy]), tc, len(curve))
    return out


def ours_cdpr_pid(ids):
    return _ours_cdpr("pid", ids)


def ours_cdpr_pd(ids):
    return _ours_cdpr("pd", ids)


ADAPTERS = {"brusselator": ours_brusselator, "lorenz": ours_lorenz, "cdpr_pid": ours_cdpr_pid,
            "cdpr_pd": ours_cdpr_pd}
