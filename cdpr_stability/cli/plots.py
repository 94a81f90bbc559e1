"""Figures of the analysis commands (matplotlib, Agg backend; PNG or SVG by the file's extension).

ray:      branches projected on (x, y), stable solid / unstable dashed, labelled special points (Figs. 4a/5a)
domain:   usable boundary in the reference plane coloured by vertex kind + its image in the equilibrium
          plane, with the winder triangle
surface:  ω0 isolines (reference and equilibrium planes), the 3-D surface ω0(x_r, y_r), the (ω0, r) curves
simulate: time series (position, tensions) and the trajectory in the plane
cycles:   the periodic orbits born at a Hopf point, in the (x, y) plane (stable solid / unstable dashed),
          and their position amplitude against r
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

KIND_COLOURS = {0: "0.5", 1: "tab:blue", 2: "tab:red", 3: "tab:purple", 4: "tab:orange", 5: "tab:green"}
KIND_NAMES = {0: "none", 1: "fold", 2: "Hopf", 3: "branch point", 4: "tension", 5: "workspace"}
POINT_MARKERS = {"LP": "s", "H": "o", "BP": "D", "CP": "^", "BT": "v", "ZH": "P", "HH": "X", "GH": "*", "EP": "."}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    _pyplot().close(fig)
    return path


def _triangle(ax, winders) -> None:
    w = np.vstack([winders, winders[:1]])
    ax.plot(w[:, 0], w[:, 1], "k-", lw=0.8, alpha=0.6)
    ax.plot(winders[:, 0], winders[:, 1], "ko", ms=4)
    for k, (x, y) in enumerate(winders):
        ax.annotate(f"A{k + 1}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)


def _coloured_polyline(ax, V, kinds, closed=True, lw=1.6) -> None:
    V = np.asarray(V)
    kinds = np.asarray(kinds, dtype=int)
    n = len(V)
    seen = set()
    m = n if closed else n - 1
    k = 0
    while k < m:
        j = k
        while j + 1 < m and kinds[(j + 1) % n] == kinds[k]:
            j += 1
        idx = [(i % n) for i in range(k, j + 2)]
        kd = int(kinds[k])
        ax.plot(V[idx, 0], V[idx, 1], "-", color=KIND_COLOURS.get(kd, "k"), lw=lw,
                label=None if kd in seen else KIND_NAMES.get(kd, str(kd)))
        seen.add(kd)
        k = j + 1


def plot_rays(path, rays: list[dict], winders, title: str = "") -> Path:
    """``rays``: dicts with ``angle_deg``, ``branch_xy`` (N, 2), ``stable`` (N,), ``special_points``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    _triangle(ax, np.asarray(winders))
    for ray in rays:
        xy, st = np.asarray(ray["branch_xy"]), np.asarray(ray["stable"], dtype=bool)
        colour = None
        k = 0
        while k < len(xy) - 1:          # runs of equal stability, drawn as one line each
            j = k
            while j + 1 < len(xy) - 1 and st[j + 1] == st[k]:
                j += 1
            line, = ax.plot(xy[k:j + 2, 0], xy[k:j + 2, 1], "-" if st[k] else "--", color=colour, lw=1.5)
            colour = line.get_color()
            k = j + 1
        for sp in ray["special_points"]:
            if sp["kind"] == "EP":
                continue
            x, y = sp["position"]
            ax.plot(x, y, POINT_MARKERS.get(sp["kind"], "o"), color="k", ms=6, mfc="none")
            ax.annotate(sp["kind"], (x, y), textcoords="offset points", xytext=(5, -10), fontsize=8)
        ax.plot([], [], "-", color=colour, label=f"φ = {ray['angle_deg']:g}°")
    ax.plot([], [], "k-", label="stable")
    ax.plot([], [], "k--", label="unstable")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or "equilibrium branches along rays")
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, path)


def plot_domain(path, dom, winders, title: str = "") -> Path:
    plt = _pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5.6))
    _coloured_polyline(a, dom.vertices, dom.kinds)
    a.plot(*np.vstack([dom.stable_q_ref, dom.stable_q_ref[:1]]).T, "k:", lw=0.8, label="stable boundary")
    for sp in dom.special_points:
        x, y = sp["q_ref"]
        a.plot(x, y, POINT_MARKERS.get(sp["kind"], "o"), color="k", mfc="none", ms=7)
        a.annotate(sp["kind"], (x, y), textcoords="offset points", xytext=(5, 4), fontsize=8)
    _triangle(a, np.asarray(winders))
    a.set_title("usable domain, reference plane (x_r, y_r)")
    a.set_xlabel("x_r [m]")
    a.set_ylabel("y_r [m]")
    a.legend(fontsize=8, loc="lower right")
    a.set_aspect("equal")
    _coloured_polyline(b, dom.stable_q_eq, dom.stable_vertex_kinds)
    for sp in dom.special_points:
        x, y = sp["state"][:2]
        b.plot(x, y, POINT_MARKERS.get(sp["kind"], "o"), color="k", mfc="none", ms=7)
    _triangle(b, np.asarray(winders))
    b.set_title("stability boundary, equilibrium plane (x, y)")
    b.set_xlabel("x [m]")
    b.set_ylabel("y [m]")
    b.legend(fontsize=8, loc="lower right")
    b.set_aspect("equal")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_surface(path, levels: list[dict], winders, curves: list[dict] | None = None, title: str = "") -> Path:
    """``levels``: sweep results (omega0, q_ref, q_eq); ``curves``: OmegaCurve.to_dict() results."""
    from matplotlib import cm

    from cdpr_stability.domain import polyline_radial

    plt = _pyplot()
    good = [lv for lv in levels if "error" not in lv]
    fig = plt.figure(figsize=(13, 10))
    a = fig.add_subplot(2, 2, 1)
    b = fig.add_subplot(2, 2, 2)
    c = fig.add_subplot(2, 2, 3, projection="3d")
    d = fig.add_subplot(2, 2, 4)
    ws = np.array([lv["omega0"] for lv in good]) if good else np.zeros(0)
    norm = plt.Normalize(ws.min() if ws.size else 0, ws.max() if ws.size else 1)
    for lv in good:
        col = cm.viridis(norm(lv["omega0"]))
        for ax, key in ((a, "q_ref"), (b, "q_eq")):
            V = np.asarray(lv[key])
            ax.plot(*np.vstack([V, V[:1]]).T, "-", color=col, lw=1.0)
    for ax, name in ((a, "reference plane (x_r, y_r)"), (b, "equilibrium plane (x, y)")):
        _triangle(ax, np.asarray(winders))
        ax.set_aspect("equal")
        ax.set_title(f"ω0 isolines, {name}")
    sm = cm.ScalarMappable(norm=norm, cmap="viridis")
    fig.colorbar(sm, ax=[a, b], label="ω0 [rad/s]", shrink=0.8)
    if len(good) >= 2:
        th = np.linspace(-math.pi, math.pi, 181)
        R = np.array([polyline_radial(np.asarray(lv["q_ref"]), th) for lv in good])
        W = np.repeat(ws[:, None], th.size, axis=1)
        c.plot_surface(R * np.cos(th), R * np.sin(th), W, cmap="viridis", linewidth=0, alpha=0.85)
        c.contour(R * np.cos(th), R * np.sin(th), W, zdir="z", offset=ws.min(), cmap="viridis", levels=len(good))
    c.set_xlabel("x_r")
    c.set_ylabel("y_r")
    c.set_zlabel("ω0")
    c.set_title("stability boundary surface")
    for cur in curves or []:
        d.plot(cur["omega0"], cur["r"], "-", label=f"φ={cur['phi_deg']:.0f}° ({cur['curve_kind']})")
        for cp in cur["codim2"]:
            d.plot(cp["omega0"], cp["r"], POINT_MARKERS.get(cp["kind"], "o"), color="k", mfc="none")
            d.annotate(cp["kind"], (cp["omega0"], cp["r"]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    d.set_xlabel("ω0 [rad/s]")
    d.set_ylabel("r* [m]")
    d.set_title("first instability in (ω0, r) (continuation)")
    if curves:
        d.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_simulation(path, res, winders, title: str = "") -> Path:
    plt = _pyplot()
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.5))
    t, X = res.t, res.states
    a.plot(t, X[:, 0], label="x")
    a.plot(t, X[:, 1], label="y")
    a.axhline(res.q_ref[0], color="C0", ls=":", lw=0.8)
    a.axhline(res.q_ref[1], color="C1", ls=":", lw=0.8)
    a.set_xlabel("t [s]")
    a.set_ylabel("position [m]")
    a.legend()
    for k in range(res.tensions.shape[1]):
        b.plot(t, res.tensions[:, k], label=f"cable {k + 1}")
    b.axhline(0, color="k", lw=0.6)
    b.set_xlabel("t [s]")
    b.set_ylabel("tension [N]")
    b.legend()
    c.plot(X[:, 0], X[:, 1], "-", lw=0.8)
    c.plot(*res.q_ref, "r+", ms=10, label="reference")
    _triangle(c, np.asarray(winders))
    c.set_aspect("equal")
    c.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_cycles(path, families: list, title: str = "") -> Path:
    """``families``: :class:`~cdpr_stability.domain.cycles.RayCycles`; left the orbits' positions (a
    few of each family, zoomed on them: they are centimetres wide), right the position amplitude
    against r - r_H."""
    plt = _pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 5))
    for fam in families:
        deg = math.degrees(fam.phi)
        for k, pt in enumerate(fam.branch.points[:: max(1, len(fam.branch) // 8)]):
            U = np.asarray(pt.data["profile"])
            ax.plot(U[:, 0], U[:, 1], "-" if pt.n_unstable == 0 else "--", lw=0.9,
                    color="tab:green" if pt.n_unstable == 0 else "tab:red")
        dr = np.array([c.r - fam.r_hopf for c in fam.cycles])
        amp = np.array([c.position_amplitude for c in fam.cycles])
        ax2.plot(dr, amp, "o-", ms=3, label=f"φ={deg:g}°, {fam.criticality}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("orbits (stable solid, unstable dashed)")
    ax.grid(alpha=0.3)
    ax2.axvline(0.0, color="0.5", lw=0.8)
    ax2.set_xlabel("r − r_H [m]")
    ax2.set_ylabel("position amplitude [m]")
    ax2.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)
