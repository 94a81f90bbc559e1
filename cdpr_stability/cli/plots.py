"""Figures of the analysis commands (matplotlib, Agg backend; PNG or SVG by the file's extension).

Each ``figure_*`` builds a :class:`matplotlib.figure.Figure` (the tests inspect it: labels, limits,
text overlaps); each ``plot_*`` builds and saves it.

ray:      (a) the equilibrium branches in the equilibrium-position plane, the reference rays dotted,
          clipped at the winder triangle, stable solid / unstable dashed, one colour per ray (Figs. 4a/5a);
          (b) the bifurcation diagram, distance of the equilibrium from the centre against r
domain:   (a) usable boundary in the reference plane by vertex kind, a Hopf boundary split into its
          supercritical / subcritical arcs, the stability boundary under it; (b) the stability boundary's
          image in the equilibrium plane; (c) both in the whole winder triangle (context)
surface:  ω0 isolines (reference and equilibrium planes, clipped to the triangle; the limit parts of the
          usable boundaries in their kind's colour, a level whose kinds change dashed), the 3-D surface
          ω0(x_r, y_r) with floor contours at the same levels, r*(ω0) along directions by binding kind
          with the switches marked
simulate: position and tensions against time, the trajectory over the usable boundary with the
          reference, the equilibrium and the start
cycles:   the periodic orbits born at a Hopf point in the (x, y) plane and their position amplitude
          against r − r_H, one colour per ray
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from cdpr_stability.domain.kinds import KIND_NAMES, BoundaryKind

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from cdpr_stability.domain import StabilityDomain
    from cdpr_stability.model.simulate import SimulationResult

KIND_COLOURS = {0: "0.5", 1: "tab:blue", 2: "tab:red", 3: "tab:purple", 4: "tab:orange", 5: "tab:green"}
POINT_MARKERS = {"LP": "s", "H": "o", "BP": "D", "CP": "^", "BT": "v", "ZH": "P", "HH": "X", "GH": "*", "EP": "."}
POINT_NAMES = {"LP": "LP (fold)", "H": "H (Hopf)", "BP": "BP (branch point)", "CP": "CP (cusp)",
               "BT": "BT (Bogdanov-Takens)", "ZH": "ZH (zero-Hopf)", "HH": "HH (double Hopf)",
               "GH": "GH (generalised Hopf)"}
#: a Hopf arc by criticality: (colour, line style, legend)
CRITICALITY_STYLE = {"supercritical": ("tab:red", "-", "Hopf, supercritical (l1 < 0, soft)"),
                     "subcritical": ("darkred", (0, (4, 2)), "Hopf, subcritical (l1 > 0, hard)"),
                     "undetermined": ("tab:red", ":", "Hopf, criticality undetermined")}
RAY_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
#: context margin around a zoomed domain, as a fraction of its extent
ZOOM_MARGIN = 0.12


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi: int = 150) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    _pyplot().close(fig)
    return path


def _triangle(ax, winders, labels: bool = True) -> None:
    w = np.vstack([winders, winders[:1]])
    ax.plot(w[:, 0], w[:, 1], "k-", lw=0.8, alpha=0.6)
    ax.plot(winders[:, 0], winders[:, 1], "ko", ms=4)
    if labels:
        c = np.mean(winders, axis=0)
        for k, (x, y) in enumerate(winders):
            d = np.array([x, y]) - c
            d = d / (np.hypot(*d) or 1.0)
            ax.annotate(f"A{k + 1}", (x, y), textcoords="offset points", xytext=(9 * d[0], 9 * d[1]),
                        ha="center", va="center", fontsize=8)


def _zoom(ax, *point_sets, margin: float = ZOOM_MARGIN) -> None:
    """Limits around the points with ``margin`` of their extent on each side (equal aspect)."""
    P = np.vstack([np.asarray(p, dtype=float).reshape(-1, 2) for p in point_sets if len(p)])
    lo, hi = P.min(axis=0), P.max(axis=0)
    half = 0.5 * max(float(np.max(hi - lo)), 1e-6) * (1 + 2 * margin)
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal", adjustable="box")


def _runs(mask: np.ndarray):
    """(start, stop) index ranges of equal values of ``mask``, each extended by one point so that
    consecutive runs join."""
    n = len(mask)
    k = 0
    while k < n - 1:
        j = k
        while j + 1 < n - 1 and mask[j + 1] == mask[k]:
            j += 1
        yield k, j + 2, mask[k]
        k = j + 1


def _vertex_style(kinds: np.ndarray, angles_deg: np.ndarray, arcs) -> list[tuple]:
    """Per vertex: (colour, line style, legend label); Hopf vertices styled by the criticality of the arc
    holding their polar angle."""
    out = []
    for k, a in zip(kinds, angles_deg):
        k = int(k)
        if k == 2 and arcs:
            crit = "undetermined"
            for arc in arcs:
                if (a - arc["from_deg"]) % 360.0 <= (arc["to_deg"] - arc["from_deg"]) + 1e-9:
                    crit = arc["criticality"]
                    break
            out.append(CRITICALITY_STYLE[crit])
        else:
            out.append((KIND_COLOURS.get(k, "k"), "-", KIND_NAMES.get(k, str(k))))
    return out


def _styled_polyline(ax, V, styles, closed: bool = True, lw: float = 1.8, seen: set | None = None) -> None:
    V = np.asarray(V)
    n = len(V)
    seen = set() if seen is None else seen
    m = n if closed else n - 1
    k = 0
    while k < m:
        j = k
        while j + 1 < m and styles[(j + 1) % n] == styles[k]:
            j += 1
        idx = [(i % n) for i in range(k, j + 2)]
        colour, ls, label = styles[k]
        ax.plot(V[idx, 0], V[idx, 1], color=colour, ls=ls, lw=lw, label=None if label in seen else label,
                zorder=3, solid_capstyle="butt")
        seen.add(label)
        k = j + 1


def _coloured_polyline(ax, V, kinds, closed=True, lw=1.6) -> None:
    kinds = np.asarray(kinds, dtype=int)
    _styled_polyline(ax, V, [(KIND_COLOURS.get(int(k), "k"), "-", KIND_NAMES.get(int(k), str(k))) for k in kinds],
                     closed, lw)


def _mark_points(ax, points: list[tuple[str, float, float]], seen: set) -> None:
    """Special points as markers named in the legend (no text on the axes: points meet in pairs,
    e.g. the GH points either side of a symmetry axis, and their labels would overlap)."""
    for kind, x, y in points:
        label = POINT_NAMES.get(kind, kind)
        ax.plot(x, y, POINT_MARKERS.get(kind, "o"), color="k", mfc="white", ms=8 if kind == "GH" else 6, mew=1.1,
                zorder=5, label=None if label in seen else label)
        seen.add(label)


def _drawn_ticklabels(ax) -> list:
    """The tick labels matplotlib draws: visible, at a tick inside the view (the locator also places
    ticks beyond it, whose labels are not drawn)."""
    out = []
    axes = [(ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())]
    if hasattr(ax, "get_zlim"):
        axes.append((ax.zaxis, ax.get_zlim()))
    for axis, (lo, hi) in axes:
        lo, hi = min(lo, hi), max(lo, hi)
        eps = 1e-9 * max(abs(hi - lo), 1e-300)
        for tick in axis.get_major_ticks():
            if lo - eps <= tick.get_loc() <= hi + eps:
                out += [lab for lab in (tick.label1, tick.label2) if lab.get_visible()]
    return out


def text_overlaps(fig) -> list[tuple[str, str]]:
    """Pairs of drawn, non-empty texts of ``fig`` whose rendered boxes intersect: titles, axis labels, tick
    labels, annotations, legend entries, within each axes, within the figure's own texts and between the
    two (an annotation whose point is outside the view is not drawn, so not counted)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()

    def drawn(t) -> bool:
        if not (t.get_visible() and t.get_text().strip()):
            return False
        check = getattr(t, "_check_xy", None)
        return check(renderer) if check else True

    groups = []
    for ax in fig.axes:
        texts = list(ax.texts) + [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        if hasattr(ax, "zaxis"):
            texts.append(ax.zaxis.label)
        texts += _drawn_ticklabels(ax)
        leg = ax.get_legend()
        if leg is not None:
            texts += leg.get_texts()
        groups.append([t for t in texts if drawn(t)])
    figure_texts = {id(t): t for t in fig.texts}
    if getattr(fig, "_suptitle", None) is not None:
        figure_texts[id(fig._suptitle)] = fig._suptitle
    for leg in fig.legends:
        figure_texts.update({id(t): t for t in leg.get_texts()})
    figure_texts = [t for t in figure_texts.values() if drawn(t)]
    pairs = []

    def check(a_list, b_list, same):
        for i, a in enumerate(a_list):
            ba = a.get_window_extent(renderer)
            for b in (a_list[i + 1:] if same else b_list):
                bb = b.get_window_extent(renderer)
                if ba.width and bb.width and ba.overlaps(bb):
                    pairs.append((a.get_text(), b.get_text()))

    for g in groups:
        check(g, g, True)
    check(figure_texts, figure_texts, True)
    for g in groups:
        check(figure_texts, g, False)
    return pairs


# ------------------------------------------------------------------------------------ ray
def figure_rays(rays: list[dict], winders: np.ndarray, title: str = "") -> "Figure":
    """``rays``: dicts with ``angle_deg``, ``r``, ``branch_xy`` (N, 2), ``stable`` (N,), ``inside`` (N,)
    (the equilibrium inside the winder triangle), ``max_real`` (N,) (largest Re λ), ``special_points``
    (kind, r, position)."""
    plt = _pyplot()
    winders = np.asarray(winders)
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(16, 5.6))
    _triangle(ax, winders)
    seen: set = set()
    reach = max(float(np.max(np.abs(winders))), 1e-3)
    shown = [np.zeros((1, 2))]
    exits = False
    for n, ray in enumerate(rays):
        colour = RAY_COLOURS[n % len(RAY_COLOURS)]
        xy, st = np.asarray(ray["branch_xy"]), np.asarray(ray["stable"], dtype=bool)
        inside = np.asarray(ray.get("inside", np.ones(len(xy), bool)), dtype=bool)
        keep = int(np.count_nonzero(np.cumprod(inside)))          # the branch up to its exit from the triangle
        xy, st, r = xy[:keep], st[:keep], np.asarray(ray["r"])[:keep]
        mr = np.asarray(ray.get("max_real", np.full(len(inside), np.nan)))[:keep]
        shown.append(xy)
        e = np.array([math.cos(math.radians(ray["angle_deg"])), math.sin(math.radians(ray["angle_deg"]))])
        ax.plot([0, reach * 2 * e[0]], [0, reach * 2 * e[1]], ":", color=colour, lw=0.9, zorder=1)
        dist = np.hypot(xy[:, 0], xy[:, 1])
        for a, b, stable in _runs(st):
            ls = "-" if stable else "--"
            ax.plot(xy[a:b, 0], xy[a:b, 1], ls=ls, color=colour, lw=1.8, zorder=3)
            bx.plot(r[a:b], dist[a:b], ls=ls, color=colour, lw=1.8, zorder=3)
            cx.plot(r[a:b], mr[a:b], ls=ls, color=colour, lw=1.8, zorder=3)
        ax.plot([], [], "-", color=colour, lw=1.8, label=f"φ = {ray['angle_deg']:g}°")
        if 0 < keep < len(inside):
            exits = True
            for axis, point in ((ax, xy[-1]), (bx, (r[-1], dist[-1]))):
                axis.plot(*point, "|", color=colour, ms=12, mew=2.2, zorder=4)
        pts = [sp for sp in ray["special_points"] if sp["kind"] != "EP"
               and np.all(_edge_distances(np.asarray(sp["position"])[None], winders) > 0)]
        _mark_points(ax, [(sp["kind"], *sp["position"]) for sp in pts], seen)
        for sp in pts:
            marker = dict(color="k", mfc="white", ms=7, mew=1.1, zorder=5)
            bx.plot(sp["r"], math.hypot(*sp["position"]), POINT_MARKERS.get(sp["kind"], "o"), **marker)
            cx.plot(sp["r"], 0.0, POINT_MARKERS.get(sp["kind"], "o"), **marker)
    ax.plot([], [], "k-", label="stable equilibrium")
    ax.plot([], [], "k--", label="unstable equilibrium")
    ax.plot([], [], "k:", lw=0.9, label="reference ray q_r = r (cos φ, sin φ)")
    if exits:
        ax.plot([], [], "k|", ms=10, mew=2, ls="none", label="equilibrium leaves the winder triangle")
    _zoom(ax, *shown, margin=0.15)
    ax.set_xlabel("equilibrium position x [m]")
    ax.set_ylabel("equilibrium position y [m]")
    ax.set_title("(a) equilibrium positions along each reference ray\n(equilibrium plane; the rays are in the "
                 "reference plane)", fontsize=10)
    bx.set_xlabel("reference distance r = |q_r| [m]")
    bx.set_ylabel("equilibrium distance from the centre |q*| [m]")
    bx.set_title("(b) bifurcation diagram", fontsize=10)
    cx.axhline(0.0, color="k", lw=0.8)
    cx.set_xlabel("reference distance r = |q_r| [m]")
    cx.set_ylabel("largest real part of the eigenvalues [1/s]")
    cx.set_title("(c) stability along the rays", fontsize=10)
    for axis in (bx, cx):
        axis.grid(alpha=0.3)
    return _figure_legend_below(fig, (ax,), title)


def _figure_legend_below(fig, axes, title: str):
    """One legend for the panels ``axes`` (each label once, in order of appearance), below them, and the
    title; the figure, laid out."""
    handles, labels = [], []
    for axis in axes:
        for handle, label in zip(*axis.get_legend_handles_labels()):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, -0.02))
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def plot_rays(path: str | Path, rays: list[dict], winders, title: str = "", *, dpi: int = 150) -> Path:
    return _save(figure_rays(rays, winders, title), path, dpi)


# --------------------------------------------------------------------------------- domain
def figure_domain(dom: "StabilityDomain", winders: np.ndarray, title: str = "",
                  hopf_arcs: Sequence[dict] = ()) -> "Figure":
    plt = _pyplot()
    winders = np.asarray(winders)
    fig = plt.figure(figsize=(13.5, 5.8))
    gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 0.62])
    a, b, c = fig.add_subplot(gs[0]), fig.add_subplot(gs[1]), fig.add_subplot(gs[2])
    arcs = list(hopf_arcs or [])
    Vs = np.asarray(dom.stable_q_ref)
    Es = np.asarray(dom.stable_q_eq)
    ang_s = np.degrees(np.arctan2(Vs[:, 1], Vs[:, 0]))
    s_styles = _vertex_style(np.asarray(dom.stable_vertex_kinds), ang_s, arcs)
    V = np.asarray(dom.vertices)
    u_styles = _vertex_style(np.asarray(dom.kinds), np.degrees(np.arctan2(V[:, 1], V[:, 0])), arcs)
    seen: set = set()
    # the stability boundary first, wide and light: visible where the usable boundary leaves it
    a.plot(*np.vstack([Vs, Vs[:1]]).T, "-", color="0.75", lw=5.0, zorder=2, solid_capstyle="round",
           label="stability boundary")
    seen.add("stability boundary")
    _styled_polyline(a, V, u_styles, seen=seen)
    a.fill(V[:, 0], V[:, 1], color="0.9", zorder=0, label="usable domain")
    _mark_points(a, [(sp["kind"], *sp["q_ref"]) for sp in dom.special_points], seen)
    a.plot(0, 0, "k+", ms=8, zorder=4)
    _zoom(a, V, Vs)
    a.set_xlabel("reference x_r [m]")
    a.set_ylabel("reference y_r [m]")
    a.set_title("(a) usable domain, reference plane", fontsize=10)
    _styled_polyline(b, Es, s_styles, seen=seen)
    _mark_points(b, [(sp["kind"], *sp["state"][:2]) for sp in dom.special_points], seen)
    b.plot(0, 0, "k+", ms=8, zorder=4)
    _zoom(b, Es)
    b.set_xlabel("equilibrium position x [m]")
    b.set_ylabel("equilibrium position y [m]")
    b.set_title("(b) stability boundary, equilibrium plane", fontsize=10)
    for ax in (a, b):
        ax.grid(alpha=0.25)
    _triangle(c, winders)
    c.fill(V[:, 0], V[:, 1], color="tab:red", alpha=0.35, lw=0)
    c.plot(*np.vstack([V, V[:1]]).T, "-", color="k", lw=0.6)
    lim = 1.12 * float(np.max(np.abs(winders)))
    c.set_xlim(-lim, lim)
    c.set_ylim(-lim, lim)
    c.set_aspect("equal", adjustable="box")
    c.set_xlabel("x_r [m]")
    c.set_ylabel("y_r [m]")
    c.set_title("(c) in the winder triangle", fontsize=10)
    return _figure_legend_below(fig, (a, b), title)


def plot_domain(path: str | Path, dom, winders, title: str = "", *, hopf_arcs=(), dpi: int = 150) -> Path:
    return _save(figure_domain(dom, winders, title, hopf_arcs), path, dpi)


# -------------------------------------------------------------------------------- surface
#: line style of each direction's r*(ω0) in the surface figure's panel (d) (the colour is the piece's kind)
DIRECTION_STYLES = ("-", "--", ":", "-.")


def figure_surface(levels: list[dict], winders: np.ndarray, curves: list[dict] | None = None,
                   title: str = "", boundaries: list[dict] | None = None) -> "Figure":
    """``levels``: sweep results (omega0, q_ref, q_eq; usable_q_ref, usable_kinds, kind_change); ``curves``:
    OmegaCurve.to_dict() results; ``boundaries``: OmegaBoundary.to_dict() results (panel (d): r*(ω0) by
    piece, coloured by kind, the switches marked; without them the curves alone).  In (a) the limit parts
    of each level's usable boundary (tension, workspace) are drawn in their kind's colour over the
    isolines, and a level whose boundary kinds change is drawn dashed, its change in the legend."""
    from matplotlib import cm
    from matplotlib.patches import Polygon

    from cdpr_stability.domain import polyline_radial

    plt = _pyplot()
    winders = np.asarray(winders)
    good = [lv for lv in levels if "error" not in lv]
    fig = plt.figure(figsize=(13, 10.5))
    a = fig.add_subplot(2, 2, 1)
    b = fig.add_subplot(2, 2, 2)
    c = fig.add_subplot(2, 2, 3, projection="3d")
    d = fig.add_subplot(2, 2, 4)
    ws = np.array([lv["omega0"] for lv in good]) if good else np.zeros(0)
    lo, hi = (float(ws.min()), float(ws.max())) if ws.size else (0.0, 1.0)
    norm = plt.Normalize(lo, hi if hi > lo else lo + 1e-9)
    cmap = cm.viridis
    seen_points: set = set()           # a point kind named once, in (a)'s legend
    seen_limits: set = set()           # a limit kind named once, in (a)'s legend
    for ax, key in ((a, "q_ref"), (b, "q_eq")):
        clip = Polygon(winders, closed=True, transform=ax.transData, facecolor="none", edgecolor="none")
        ax.add_patch(clip)
        pts = []
        for lv in good:
            V = np.asarray(lv[key])
            pts.append(V)
            change = lv.get("kind_change")
            line, = ax.plot(*np.vstack([V, V[:1]]).T, "--" if change else "-", color=cmap(norm(lv["omega0"])),
                            lw=1.6 if change else 1.1,
                            label=(f"ω0 = {lv['omega0']:.3g}: kinds change ({_change_words(change)})"
                                   if change and key == "q_ref" else None))
            line.set_clip_path(clip)              # an isoline beyond the workspace is not drawn
            if key == "q_ref" and "usable_q_ref" in lv:
                _limit_parts(ax, np.asarray(lv["usable_q_ref"]), np.asarray(lv["usable_kinds"]), seen_limits)
        marks = [(cp["kind"], *(cp["q_ref"] if key == "q_ref" else cp["state"])[:2])
                 for lv in good for cp in lv.get("codim2", [])]
        # clipped like the isolines: a cusp of an isoline beyond the triangle is not drawn either
        _mark_points(ax, [m for m in marks if np.all(_edge_distances(np.array([m[1:]]), winders) > 0)],
                     seen_points)
        _triangle(ax, winders)
        inside = [P[np.all(_edge_distances(P, winders) > 0, axis=1)] for P in pts]
        inside = [P for P in inside if len(P)]
        _zoom(ax, *(inside or [winders]), margin=0.08)
        ax.grid(alpha=0.25)
    a.set_xlabel("reference x_r [m]")
    a.set_ylabel("reference y_r [m]")
    a.set_title("(a) ω0 isolines of the stability boundary, reference plane", fontsize=10)
    b.set_xlabel("equilibrium position x [m]")
    b.set_ylabel("equilibrium position y [m]")
    b.set_title("(b) the same isolines, equilibrium plane", fontsize=10)
    # one colour bar for the isolines, the surface and its floor contours, in its own axes at the right
    fig.subplots_adjust(left=0.07, right=0.88, wspace=0.38, hspace=0.3)
    cax = fig.add_axes([0.91, 0.3, 0.015, 0.4])
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax, label="ω0 [rad/s]")
    if len(good) >= 2:
        th = np.linspace(-math.pi, math.pi, 181)
        R = np.array([polyline_radial(np.asarray(lv["q_ref"]), th) for lv in good])
        W = np.repeat(ws[:, None], th.size, axis=1)
        Xs, Ys = R * np.cos(th), R * np.sin(th)
        c.plot_surface(Xs, Ys, W, cmap=cmap, norm=norm, linewidth=0, alpha=0.85, shade=False)
        # floor contours at exactly the sweep's ω0 values, coloured like the surface and the colour bar
        for lv, x_, y_ in zip(good, Xs, Ys):
            c.plot(x_, y_, np.full_like(x_, lo), color=cmap(norm(lv["omega0"])), lw=0.9)
    c.set_xlabel("x_r [m]", labelpad=12)
    c.set_ylabel("y_r [m]", labelpad=14)
    c.set_zlabel("ω0 [rad/s]", labelpad=10)
    c.set_title("(c) stability boundary surface ω0(x_r, y_r)", fontsize=10)
    c.tick_params(labelsize=7)
    from matplotlib.ticker import MaxNLocator

    for axis in (c.xaxis, c.yaxis, c.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    if boundaries:
        _omega_boundaries(d, boundaries, good)
    else:
        for n, cur in enumerate(curves or []):
            colour = RAY_COLOURS[n % len(RAY_COLOURS)]
            d.plot(cur["omega0"], cur["r"], "-", color=colour,
                   label=f"φ = {cur['phi_deg']:.0f}° ({cur['curve_kind']})")
    seen: set = set()
    _mark_points(d, [(cp["kind"], cp["omega0"], cp["r"]) for cur in curves or [] for cp in cur["codim2"]], seen)
    d.set_xlabel("ω0 [rad/s]")
    d.set_ylabel("r* [m]: radius of the first instability or limit along φ")
    d.set_title("(d) boundary r*(ω0) along φ, by binding kind", fontsize=10)
    if any(lv.get("codim2") for lv in good) or seen_limits or any(lv.get("kind_change") for lv in good):
        a.legend(fontsize=7, loc="upper right")
    d.grid(alpha=0.3)
    if curves or boundaries:
        d.legend(fontsize=7)
    else:
        d.text(0.5, 0.5, "(ω0, r) continuation not run", ha="center", va="center", transform=d.transAxes,
               color="0.4")
    if title:
        fig.suptitle(title)
    return fig


def _change_words(change: dict) -> str:
    return ", ".join([f"+{k.replace('_', ' ')}" for k in change["gained"]]
                     + [f"−{k.replace('_', ' ')}" for k in change["lost"]])


def _limit_parts(ax, V: np.ndarray, kinds: np.ndarray, seen: set) -> None:
    """The runs of a usable boundary where a limit binds (tension, workspace), in the kind's colour."""
    for k in (BoundaryKind.TENSION, BoundaryKind.WORKSPACE):
        on = kinds == k
        if not on.any():
            continue
        # split the closed boundary into its runs of this kind (a run through index 0 joined)
        start = int(np.flatnonzero(~on)[0]) if (~on).any() else 0
        idx = np.roll(np.arange(len(V)), -start)
        runs, cur = [], []
        for i in idx:
            if on[i]:
                cur.append(i)
            elif cur:
                runs.append(cur)
                cur = []
        if cur:
            runs.append(cur)
        for run in runs:
            P = V[run] if len(run) < len(V) else np.vstack([V, V[:1]])
            ax.plot(P[:, 0], P[:, 1], "-", color=KIND_COLOURS[k], lw=2.2, alpha=0.55, zorder=1,
                    label=None if k in seen else f"{KIND_NAMES[k]} limit binds")
            seen.add(k)


def _omega_boundaries(ax, boundaries: list[dict], levels: list[dict]) -> None:
    """Panel (d): each direction's r*(ω0) piece by piece, coloured by the piece's kind (line style per
    direction), the switches marked and named, the levels where the sweep's kinds change as vertical lines."""
    named: set = set()
    for n, bd in enumerate(boundaries):
        style = DIRECTION_STYLES[n % len(DIRECTION_STYLES)]
        ax.plot([], [], style, color="0.3", label=f"φ = {bd['phi_deg']:.0f}°")
        for piece in bd["pieces"]:
            k = BoundaryKind[piece["kind"].upper()]   # the piece's kind by its name (BoundaryKind's, lower case)
            ax.plot(piece["omega0"], piece["r"], style, color=KIND_COLOURS[k], lw=1.5,
                    label=None if k in named else KIND_NAMES[k])
            named.add(k)
        for sw in bd["switches"]:
            ax.plot([sw["omega0"]], [sw["r"]], "kx", ms=7, mew=1.5, zorder=5,
                    label=None if "switch" in named else "switch of binding kind")
            named.add("switch")
            # the name beside the mark, on the side of the axes with more room
            lo, hi = bd["omega0_range"]
            right = sw["omega0"] > 0.5 * (lo + hi)
            ax.annotate(f"{sw['from'].replace('_', ' ')}→{sw['to'].replace('_', ' ')}", (sw["omega0"], sw["r"]),
                        textcoords="offset points", xytext=(-6 if right else 6, -10 - 9 * (n % 3)),
                        ha="right" if right else "left", fontsize=6, color="0.25")
    for lv in levels:
        if lv.get("kind_change"):
            ax.axvline(lv["omega0"], color="0.5", ls=":", lw=0.9,
                       label=None if "level" in named else "sweep level where the kinds change")
            named.add("level")


def _edge_distances(P, winders):
    from cdpr_stability.model.geometry import edge_distances

    return edge_distances(np.asarray(P), winders)


def plot_surface(path: str | Path, levels: list[dict], winders, curves: list[dict] | None = None, title: str = "", *,
                 dpi: int = 150, boundaries: list[dict] | None = None) -> Path:
    return _save(figure_surface(levels, winders, curves, title, boundaries), path, dpi)


# ------------------------------------------------------------------------------- simulate
def _legend_below(ax, ncol: int = 3) -> None:
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=ncol, frameon=False)


def figure_simulation(res: "SimulationResult", winders: np.ndarray, title: str = "", *,
                      equilibrium: Any = None, min_tension: float = 0.0, boundary: Any = None,
                      stable_image: Any = None) -> "Figure":
    """``boundary``: (vertices, kinds) of the usable domain (reference plane); ``stable_image``: the
    stability boundary's image in the equilibrium-position plane, where the trajectory is (for the PD
    the two differ: the equilibrium is not at the reference)."""
    plt = _pyplot()
    winders = np.asarray(winders)
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(16, 5.6), gridspec_kw={"width_ratios": [1.3, 1.3, 1]})
    t, X = res.t, res.states
    a.plot(t, X[:, 0], color="C0", label="x")
    a.plot(t, X[:, 1], color="C1", label="y")
    a.axhline(res.q_ref[0], color="C0", ls=":", lw=1.0, label="reference x_r, y_r")
    a.axhline(res.q_ref[1], color="C1", ls=":", lw=1.0)
    if equilibrium is not None:
        a.axhline(equilibrium[0], color="C0", ls="--", lw=0.9, label="equilibrium x*, y*")
        a.axhline(equilibrium[1], color="C1", ls="--", lw=0.9)
    a.set_xlabel("time t [s]")
    a.set_ylabel("platform position [m]")
    a.set_title("position", fontsize=10)
    _legend_below(a, 4)
    a.grid(alpha=0.3)
    for k in range(res.tensions.shape[1]):
        b.plot(t, res.tensions[:, k], label=f"cable {k + 1}")
    b.axhline(min_tension, color="k", lw=0.8, ls="--", label=f"minimum tension {min_tension:g} N")
    b.set_xlabel("time t [s]")
    b.set_ylabel("cable tension [N]")
    b.set_title("cable tensions", fontsize=10)
    _legend_below(b, 4)
    b.grid(alpha=0.3)
    pts = [X[:, 0:2], np.asarray(res.q_ref)[None]]
    if boundary is not None:
        V, K = boundary
        c.plot(*np.vstack([V, V[:1]]).T, "-", color="tab:red", lw=1.4, label="usable boundary (reference plane)")
        pts.append(np.asarray(V))
    if stable_image is not None:
        E = np.asarray(stable_image)
        c.plot(*np.vstack([E, E[:1]]).T, "--", color="0.45", lw=1.2,
               label="stability boundary (equilibrium plane)")
        pts.append(E)
    c.plot(X[:, 0], X[:, 1], "-", color="0.15", lw=0.7, label="trajectory")
    c.plot(*X[0, 0:2], "o", color="0.2", mfc="white", ms=6, label="start", zorder=5)
    c.plot(*res.q_ref, "+", color="tab:red", ms=12, mew=2, label="reference q_r", zorder=5)
    if equilibrium is not None:
        c.plot(*equilibrium, "x", color="tab:blue", ms=9, mew=2, label="equilibrium x*", zorder=5)
        pts.append(np.asarray(equilibrium)[None])
    _triangle(c, winders)
    reach = 2.0 * float(np.max(np.abs(winders)))
    _zoom(c, *[P for P in pts if np.all(np.abs(P) < reach)], margin=0.1)
    c.set_xlabel("x [m]")
    c.set_ylabel("y [m]")
    c.set_title("trajectory in the position plane", fontsize=10)
    _legend_below(c, 2)
    c.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_simulation(path: str | Path, res, winders, title: str = "", *, equilibrium=None, min_tension: float = 0.0,
                    boundary=None, stable_image=None, dpi: int = 150) -> Path:
    return _save(figure_simulation(res, winders, title, equilibrium=equilibrium, min_tension=min_tension,
                                   boundary=boundary, stable_image=stable_image), path, dpi)


# --------------------------------------------------------------------------------- cycles
def figure_cycles(families: list, title: str = "") -> "Figure":
    """``families``: :class:`~cdpr_stability.domain.cycles.RayCycles`; left a few orbits of each family
    (zoomed on them: they are centimetres wide), right the position amplitude against r − r_H."""
    from matplotlib.ticker import MaxNLocator

    plt = _pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.4))
    for n, fam in enumerate(families):
        colour = RAY_COLOURS[n % len(RAY_COLOURS)]
        deg = math.degrees(fam.phi)
        # relative to the Hopf point's equilibrium (the first, smallest cycle's centre): the families of
        # different rays are centimetres wide but decimetres apart, so on one absolute scale they vanish
        centre = np.asarray(fam.branch.points[0].data["profile"])[:, 0:2].mean(axis=0)
        for pt in fam.branch.points[:: max(1, len(fam.branch) // 8)]:
            U = np.asarray(pt.data["profile"])
            ax.plot(U[:, 0] - centre[0], U[:, 1] - centre[1], "-" if pt.n_unstable == 0 else "--", lw=0.9,
                    color=colour)
        dr = np.array([c.r - fam.r_hopf for c in fam.cycles])
        amp = np.array([c.position_amplitude for c in fam.cycles])
        ax2.plot(dr, amp, "-" if fam.criticality == "supercritical" else "--", color=colour)
        ax2.plot(dr, amp, "o", ms=3, color=colour, label=f"φ = {deg:g}°, {fam.criticality}")
        ax.plot([], [], "-", color=colour, label=f"φ = {deg:g}°")
    ax.plot([], [], "k-", label="stable cycle")
    ax.plot([], [], "k--", label="unstable cycle")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x − x_H [m]")
    ax.set_ylabel("y − y_H [m]")
    ax.set_title("orbits in the position plane, around the Hopf point's equilibrium (x_H, y_H)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax2.axvline(0.0, color="0.5", lw=0.8)
    ax2.set_xlabel("r − r_H [m] (reference distance past the Hopf point)")
    ax2.set_ylabel("position amplitude max |q − mean q| [m]")
    ax2.set_title("amplitude of the cycles", fontsize=10)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    for axis in (ax.xaxis, ax.yaxis, ax2.xaxis, ax2.yaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax2.ticklabel_format(axis="x", style="sci", scilimits=(-2, 2))
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_cycles(path: str | Path, families: list, title: str = "", *, dpi: int = 150) -> Path:
    return _save(figure_cycles(families, title), path, dpi)


# --------------------------------------------------------------------------------- margin
def figure_margin(dom: "StabilityDomain", winders: np.ndarray, q: np.ndarray, near: np.ndarray, margin: float,
                  reason: str, title: str = "") -> "Figure":
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    _coloured_polyline(ax, dom.vertices, dom.kinds)
    _triangle(ax, np.asarray(winders))
    ax.plot(*q, "k+", ms=12, mew=2, label="reference q_r")
    ax.plot([q[0], near[0]], [q[1], near[1]], "k:", label="to the nearest boundary point")
    reach = 2.0 * float(np.max(np.abs(winders)))
    # a reference far outside (margin 1e308 0) is not zoomed on: the domain would vanish
    _zoom(ax, dom.vertices, *([np.asarray(q)[None]] if np.all(np.abs(q) < reach) else []), margin=0.1)
    ax.set_xlabel("reference x_r [m]")
    ax.set_ylabel("reference y_r [m]")
    ax.grid(alpha=0.3)
    _legend_below(ax, 2)
    ax.set_title(f"{title}\nmargin {margin:+.4f} m ({reason})" if title else f"margin {margin:+.4f} m ({reason})",
                 fontsize=10)
    fig.tight_layout()
    return fig


def plot_margin(path: str | Path, dom, winders, q, near, margin: float, reason: str, title: str = "", *, dpi: int = 150) -> Path:
    return _save(figure_margin(dom, winders, q, near, margin, reason, title), path, dpi)
