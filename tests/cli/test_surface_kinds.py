"""Issue 18: ``surface`` gives every ω0 level a domain and lists its boundary kinds, marks the level where
they change, and along each direction reports r*(ω0) piece by piece with the switch of binding kind and
why each piece ends -- in the text, in --json (every key documented in --help) and in the figure."""

from __future__ import annotations

import pytest
from test_cli_text import re_word, undocumented_keys

from cli_helpers import run, run_json

#: PD across the +y switch (the line of pitchforks reaches the edge y = 1/2 at ω0 ≈ 0.97): a traced level
#: below, a level from rays above (the workspace binds near +y)
ARGV = ("surface", "--controller", "pd", "--omega0-min", 0.9, "--omega0-max", 1.0, "--levels", 2, "--angle", 90)


@pytest.fixture(scope="module")
def pd_switch():
    return run_json(*ARGV, timeout=600)


def test_every_level_has_a_domain_and_its_kinds_the_change_marked(pd_switch):
    low, high = pd_switch["levels"]
    assert "error" not in low and "error" not in high
    assert low["path"] == "traced" and high["path"] == "rays" and high["rays_because"]
    assert set(low["boundary_kinds"]) == {"fold", "branch_point"}
    assert set(high["boundary_kinds"]) == {"fold", "workspace"}
    assert low["kind_change"] is None
    assert high["kind_change"] == {"gained": ["workspace"], "lost": ["branch_point"]}
    kinds = {row[2] for row in high["usable_boundary"]}
    assert kinds == {"fold", "workspace"} and sum(high["kind_counts"].values()) == len(high["usable_boundary"])


def test_the_direction_goes_through_the_switch_and_says_why(pd_switch):
    (bd,) = pd_switch["omega_boundaries"]
    assert bd["phi_deg"] == pytest.approx(90.0) and bd["kinds"] == ["branch_point", "workspace"]
    bp, ws = bd["pieces"]
    assert bp["omega0_range"][0] == pytest.approx(0.9) and ws["omega0_range"][1] == pytest.approx(1.0)
    (sw,) = bd["switches"]
    assert sw["from"] == "branch_point" and sw["to"] == "workspace" and sw["reason"] == "workspace"
    # on the edge y = 1/2: exact where located on the curve, within the bracket where bisected
    assert 0.95 < sw["omega0"] < 0.99 and sw["r"] == pytest.approx(0.5, rel=1e-9 if sw["located"] == "curve" else 2e-3)
    high = bp["ends"]["high"]
    assert high["reason"] == "workspace" and high["detail"] == "reference_edge"
    assert high["omega0"] == pytest.approx(sw["omega0"]) and high["r"] == pytest.approx(sw["r"])
    reasons = {"omega0_bound", "workspace", "tension", "other_instability", "codim2", "step_too_small",
               "max_points", "engine"}
    for curve in pd_switch["omega_curves"]:
        assert {curve["ends"]["low"]["reason"], curve["ends"]["high"]["reason"]} <= reasons


def test_every_json_key_of_pieces_switches_and_levels_is_documented(pd_switch):
    doc = " ".join(run("surface", "--help", timeout=30).stdout.split())
    missing = undocumented_keys(pd_switch, doc)
    assert not missing, missing
    for word in ("switches", "pieces", "ends", "reason", "kind_change", "boundary_kinds", "reference_edge", "winder"):
        assert re_word(word, doc), word


def test_the_text_names_the_switch_and_the_levels_kinds(tmp_path):
    png = tmp_path / "surface.png"
    proc = run(*ARGV, "--plot", png, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "switch: branch point → workspace at ω0 = 0.9" in out
    assert "high workspace at ω0 = 0.9" in out and "the reference reaches the triangle's edge" in out
    assert "ω0=0.9000 rad/s: fold boundary" in out and "usable boundary: branch point, fold" in out
    assert "ω0=1.0000 rad/s: domain from rays" in out and "kinds change here: + workspace, − branch point" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_figure_colours_the_pieces_by_kind_and_marks_the_switch_and_the_level():
    import math

    from cdpr_stability.cli import plots
    from cdpr_stability.domain import sweep
    from cdpr_stability.domain.omega_boundary import omega_boundary
    from cdpr_stability.model import CDPRParams

    params = CDPRParams()
    levels = sweep.sweep_omega0(params, "pd", [0.9, 1.0], max_workers=1)
    bd = omega_boundary(params, "pd", math.pi / 2, omega0_range=(0.9, 1.0), levels=4).to_dict()
    fig = plots.figure_surface(levels, params.winders_array, [], "PD", boundaries=[bd])
    a, d = fig.axes[0], fig.axes[3]
    colours = {ln.get_color() for ln in d.lines if len(ln.get_xdata()) > 1}
    assert {plots.KIND_COLOURS[3], plots.KIND_COLOURS[5]} <= colours       # branch point, workspace
    switches = [ln for ln in d.lines if ln.get_marker() == "x"]
    assert len(switches) == 1 and switches[0].get_xdata()[0] == pytest.approx(bd["switches"][0]["omega0"])
    assert any(ln.get_linestyle() == ":" and ln.get_xdata()[0] == pytest.approx(1.0) for ln in d.lines)  # the level
    labels = [t.get_text() for t in a.get_legend().get_texts()]
    assert any("kinds change" in t for t in labels) and "workspace limit binds" in labels
