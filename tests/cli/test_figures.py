"""The analysis figures without looking at pixels: what each panel is (labels with units), where it looks
(limits around the domain, the branches clipped at the winder triangle), and that no two drawn texts
overlap (rendered bounding boxes).  Plus --export through the engine's Branch exporter."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cdpr_stability.cli import plots
from cdpr_stability.cli.analysis import _hopf_arcs, _ray_result
from cdpr_stability.model import CDPRParams, ClosedLoop, simulate
from cdpr_stability.model.geometry import edge_distances
from cdpr_stability.rosenv import child_environment

REPO = Path(__file__).resolve().parents[2]
PARAMS = CDPRParams()
WINDERS = PARAMS.winders_array


@pytest.fixture(scope="module")
def domains(tmp_path_factory):
    from cdpr_stability.domain import load_or_compute

    cache = tmp_path_factory.mktemp("cache")
    return {kind: load_or_compute(PARAMS, kind, w, cache_dir=cache) for kind, w in (("pid", 0.5), ("pd", 0.8))}


def _pid_arcs(dom):
    gh = [s["data"]["phi"] for s in dom.special_points if s["kind"] == "GH"]          # rad
    return _hopf_arcs(PARAMS, "pid", 0.5, gh)


def _labels(ax) -> str:
    return " | ".join([ax.get_xlabel(), ax.get_ylabel(), ax.get_title()])


def _legend_labels(fig) -> set[str]:
    out = set()
    for leg in fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]:
        out |= {t.get_text() for t in leg.get_texts()}
    return out


def test_the_overlap_check_sees_an_overlap():
    plt = plots._pyplot()
    fig, ax = plt.subplots()
    ax.text(0.5, 0.5, "first label")
    ax.text(0.5, 0.5, "second label")
    assert plots.text_overlaps(fig) == [("first label", "second label")]
    plt.close(fig)


@pytest.mark.parametrize("kind", ["pid", "pd"])
def test_domain_figure_is_zoomed_on_the_domain(domains, kind):
    dom = domains[kind]
    fig = plots.figure_domain(dom, WINDERS, "t", _pid_arcs(dom) if kind == "pid" else [])
    a, b, c = fig.axes[:3]
    for ax, P in ((a, np.asarray(dom.vertices)), (b, np.asarray(dom.stable_q_eq))):
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        lo, hi = P.min(axis=0), P.max(axis=0)
        ext = float(np.max(hi - lo))
        # the domain inside with a margin of at least 5 % of its extent, and filling most of the axes
        assert x0 < lo[0] - 0.05 * ext and x1 > hi[0] + 0.05 * ext and y0 < lo[1] - 0.05 * ext and y1 > hi[1] + 0.05 * ext
        assert ext / max(x1 - x0, y1 - y0) > 0.6
        assert "[m]" in ax.get_xlabel() and "[m]" in ax.get_ylabel()
    assert "reference" in a.get_xlabel() and "equilibrium" in b.get_xlabel()
    assert c.get_xlim()[1] > WINDERS[:, 0].max()             # the context panel shows the whole triangle
    legend = _legend_labels(fig)
    assert "stability boundary" in legend
    if kind == "pid":
        assert {"Hopf, supercritical (l1 < 0, soft)", "Hopf, subcritical (l1 > 0, hard)",
                "GH (generalised Hopf)"} <= legend
    else:
        assert "fold" in legend and "CP (cusp)" in legend
    assert plots.text_overlaps(fig) == []


def test_domain_hopf_arcs_are_drawn_with_their_criticality(domains):
    dom = domains["pid"]
    fig = plots.figure_domain(dom, WINDERS, "PID, ω0 = 0.5 rad/s", _pid_arcs(dom))
    a = fig.axes[0]
    dashed = [ln for ln in a.lines if ln.get_color() == "darkred"]
    solid = [ln for ln in a.lines if ln.get_color() == "tab:red"]
    assert len(dashed) == 3 and len(solid) >= 3                  # 3 subcritical arcs (one per symmetry sector)
    for ln in dashed:                                          # around 90°, 210°, 330° (the arcs' middle rays)
        x, y = ln.get_data()
        mid = math.degrees(math.atan2(np.mean(y), np.mean(x))) % 360
        assert min(abs(mid - m) for m in (90, 210, 330)) < 12


@pytest.mark.parametrize("kind, omega0", [("pid", 0.5), ("pd", 0.8)])
def test_ray_figure_is_clipped_at_the_triangle_and_labels_its_planes(kind, omega0):
    cl = ClosedLoop(PARAMS, kind, omega0)
    rays = [_ray_result(cl, deg, 0.6)[1] for deg in (0.0, 90.0)]
    fig = plots.figure_rays(rays, cl.winders, f"{kind} ω0 = {omega0} rad/s")
    a, b, c = fig.axes[:3]
    assert "equilibrium position" in a.get_xlabel() and "reference" in a.get_title()
    assert "reference distance r" in b.get_xlabel() and "|q*|" in b.get_ylabel()
    assert "[1/s]" in c.get_ylabel()
    styles = set()
    for ln in a.lines:
        if ln.get_linestyle() in ("-", "--") and len(ln.get_xdata()) > 2 and ln.get_color() != "k":
            P = np.column_stack(ln.get_data())
            assert np.all(edge_distances(P, cl.winders) > -1e-9)    # branches clipped at the triangle
            styles.add(ln.get_linestyle())
    assert styles == {"-", "--"}                                      # stable solid, unstable dashed
    colours = {ln.get_color() for ln in a.lines if ln.get_linestyle() == "-" and ln.get_color() != "k"}
    assert len(colours) >= 2                                         # one colour per ray
    assert plots.text_overlaps(fig) == []


def test_surface_figure_has_units_on_every_panel():
    from cdpr_stability.domain import sweep

    levels = sweep.sweep_omega0(PARAMS, "pid", [0.4, 0.5], max_workers=1)
    fig = plots.figure_surface(levels, WINDERS, [], "PID")
    a, b, c, d = fig.axes[:4]
    for ax in (a, b, d):
        assert "[" in ax.get_xlabel() and "[" in ax.get_ylabel(), _labels(ax)
    assert c.get_zlabel() == "ω0 [rad/s]" and "[m]" in c.get_xlabel() and "[m]" in c.get_ylabel()
    assert "r*" in d.get_ylabel() and "first instability" in d.get_ylabel()
    assert any(ax.get_ylabel() == "ω0 [rad/s]" for ax in fig.axes[4:])        # the colour bar
    for ax in (a, b):                                                          # isolines clipped to the triangle
        assert all(ln.get_clip_path() is not None for ln in ax.lines if len(ln.get_xdata()) > 10)
    assert plots.text_overlaps(fig) == []


def test_cycles_figure_one_colour_per_ray_across_panels():
    from cdpr_stability.domain.cycles import ray_cycles

    cl = ClosedLoop(PARAMS, "pid", 0.5)
    fams = [ray_cycles(cl, math.radians(d), max_points=8) for d in (0.0, 90.0)]
    fig = plots.figure_cycles(fams, "t")
    a, b = fig.axes[:2]
    for colour in plots.RAY_COLOURS[:2]:
        assert any(ln.get_color() == colour for ln in a.lines) and any(ln.get_color() == colour for ln in b.lines)
    assert a.get_legend() is not None and b.get_legend() is not None
    assert len(a.get_xticks()) <= 7 and len(b.get_xticks()) <= 7
    assert plots.text_overlaps(fig) == []


def test_simulation_figure_draws_the_pd_equilibrium_and_the_boundaries(domains):
    dom = domains["pd"]
    cl = ClosedLoop(PARAMS, "pd", 0.8)
    q = np.array([0.05, 0.0])
    x_eq = cl.solve_equilibrium(q)
    res = simulate(cl, np.zeros(cl.n_states), q, 30.0)
    fig = plots.figure_simulation(res, cl.winders, "PD, ω0 = 0.8 rad/s", equilibrium=x_eq[:2],
                                  boundary=(dom.vertices, dom.kinds), stable_image=dom.stable_q_eq)
    a, b, c = fig.axes[:3]
    legend = _legend_labels(fig)
    assert {"equilibrium x*, y*", "reference x_r, y_r", "usable boundary (reference plane)",
            "stability boundary (equilibrium plane)", "equilibrium x*", "reference q_r"} <= legend
    assert abs(x_eq[1]) > 5e-3                                   # the PD equilibrium is not at the reference
    for ax in (a, b, c):
        assert "[" in ax.get_xlabel() and "[" in ax.get_ylabel()
    assert plots.text_overlaps(fig) == []


def test_margin_figure_has_labels_and_the_controller(domains):
    dom = domains["pd"]
    fig = plots.figure_margin(dom, WINDERS, np.array([0.05, 0.02]), np.array([0.1, 0.05]), 0.07, "inside",
                              "PD, ω0 = 0.8 rad/s")
    ax = fig.axes[0]
    assert "[m]" in ax.get_xlabel() and "[m]" in ax.get_ylabel() and "PD, ω0 = 0.8 rad/s" in ax.get_title()
    assert plots.text_overlaps(fig) == []


def _cli(*argv):
    return subprocess.run([sys.executable, "-m", "cdpr_stability.cli.main", *map(str, argv)], cwd=REPO,
                          env=child_environment(0), capture_output=True, text=True, timeout=180)


def test_ray_and_cycles_export_the_engine_branches(tmp_path):
    from cdpr_stability.continuation.results import read_export

    proc = _cli("ray", "--controller", "pd", "--export", tmp_path / "rays.csv")
    assert proc.returncode == 0, proc.stderr
    for deg, r_lp in ((0, 0.12568575), (90, None)):
        br = read_export(tmp_path / f"rays_phi{deg}.csv")
        kinds = [sp.kind.value for sp in br.special_points]
        assert ("LP" in kinds) is (deg == 0) and ("BP" in kinds) is (deg == 90)
        if r_lp:
            lp = next(sp for sp in br.special_points if sp.kind.value == "LP")
            assert lp.p[0] == pytest.approx(r_lp, abs=1e-7)
    proc = _cli("cycles", "--angle", 0, "--points", 5, "--export", tmp_path / "cyc.npz")
    assert proc.returncode == 0, proc.stderr
    lc = read_export(tmp_path / "cyc.npz")
    assert lc.kind == "LC" and len(lc.points) == 5


def test_domain_and_surface_export_tables(tmp_path):
    proc = _cli("domain", "--controller", "pd", "--cache-dir", tmp_path, "--export", tmp_path / "d.csv")
    assert proc.returncode == 0, proc.stderr
    lines = (tmp_path / "d.csv").read_text().splitlines()
    assert lines[0].startswith("#") and lines[1] == "x_r,y_r,kind"
    assert {row.split(",")[2] for row in lines[2:]} <= {"fold", "branch_point", "tension", "workspace"}
    proc = _cli("surface", "--levels", 2, "--omega0-min", 0.4, "--omega0-max", 0.5, "--no-omega-continuation",
                "--export", tmp_path / "s.npz")
    assert proc.returncode == 0, proc.stderr
    with np.load(tmp_path / "s.npz") as z:
        assert {"w0p4_x_r", "w0p5_y"} <= set(z.files)
    proc = _cli("ray", "--export", tmp_path / "x.txt")
    assert proc.returncode == 2 and ".csv or .npz" in proc.stderr


def test_a_figure_can_be_svg(tmp_path):
    svg = tmp_path / "rays.svg"
    proc = _cli("ray", "--angle", 0, "--plot", svg)
    assert proc.returncode == 0, proc.stderr
    text = svg.read_text()
    assert text.startswith("<?xml") and "<svg" in text


def test_surface_isolines_and_their_cusps_are_clipped_to_the_triangle():
    from cdpr_stability.domain import sweep

    from cdpr_stability.domain import compute_stability_boundary
    from cdpr_stability.model import ClosedLoop

    levels = sweep.sweep_omega0(PARAMS, "pd", [0.55], max_workers=1)
    # at ω0 = 1 the PD cusps lie beyond the winder triangle (the sweep takes the rays path there since
    # issue 18: the traced curve, as a level of its own, is what the figure must clip)
    b = compute_stability_boundary(ClosedLoop(PARAMS, "pd", 1.0), detect_gh=False)
    levels.append({"omega0": 1.0, "q_ref": b.q_ref, "q_eq": b.q_eq, "codim2": [c.to_dict() for c in b.codim2]})
    assert any(np.any(edge_distances(np.asarray(c["q_ref"])[None], WINDERS) <= 0) for c in levels[1]["codim2"])
    fig = plots.figure_surface(levels, WINDERS, [], "PD")
    for ax in fig.axes[:2]:
        marks = [ln for ln in ax.lines if ln.get_marker() == plots.POINT_MARKERS["CP"]]
        assert marks
        for ln in marks:
            assert np.all(edge_distances(np.column_stack(ln.get_data()), WINDERS) > 0)
