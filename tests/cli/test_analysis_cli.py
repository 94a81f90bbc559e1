"""The analysis commands as subprocesses: --json keys and values against the library, --plot, bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cdpr_stability.rosenv import child_environment
from cli_helpers import REPO, run, run_json

COMMON = {"controller", "omega0", "params", "min_tension"}


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("domain_cache")


def _is_png(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("command", ["ray", "domain", "cycles", "surface", "margin", "simulate"])
def test_help_documents_json_keys(command):
    proc = run(command, "--help", timeout=30)
    assert proc.returncode == 0
    assert "JSON keys" in proc.stdout and "--controller" in proc.stdout and "--plot" in proc.stdout


def test_ray_pid_first_instability_is_hopf_at_the_oracle_radius():
    from cdpr_stability.domain import ray_oracle
    from cdpr_stability.model import CDPRParams, ClosedLoop

    out = run_json("ray", "--angle", 0, "--controller", "pid")
    assert COMMON <= out.keys() and out["omega0"] == 0.5
    ray = out["rays"][0]
    assert {"angle_deg", "first_instability", "oracle", "special_points", "termination", "r_end"} <= ray.keys()
    first = ray["first_instability"]
    assert {"kind", "r", "q_ref", "position", "omega", "l1"} <= first.keys()
    assert first["kind"] == "hopf" and first["omega"] > 0 and first["l1"] < 0      # supercritical
    oracle = ray_oracle(ClosedLoop(CDPRParams(), "pid", 0.5), 0.0, tol=1e-12)
    assert abs(first["r"] - oracle.r) < 1e-6
    assert first["position"] == pytest.approx(first["q_ref"], abs=1e-9)          # PID: no static error
    assert [sp["kind"] for sp in ray["special_points"]][0] == "H"


def test_ray_pd_fold_branch_point_and_plot(tmp_path):
    png = tmp_path / "rays.png"
    out = run_json("ray", "--controller", "pd", "--angle", 0, "--angle", 90, "--plot", png)
    by = {r["angle_deg"]: r for r in out["rays"]}
    assert by[0]["first_instability"]["kind"] == "fold"
    assert by[90]["first_instability"]["kind"] == "branch_point"
    for r in by.values():
        assert abs(r["first_instability"]["r"] - r["oracle"]["r"]) < 1e-6
    x, y = by[0]["first_instability"]["position"]
    assert y > 0.05                                 # the PD equilibrium bends toward the nearer winder
    assert _is_png(png)


def test_domain_json_and_plot(tmp_path, cache_dir):
    from cdpr_stability.domain import load_or_compute
    from cdpr_stability.model import CDPRParams

    png = tmp_path / "domain.png"
    out = run_json("domain", "--controller", "pd", "--cache-dir", cache_dir, "--plot", png)
    assert {"domain_id", "area", "stable_area", "boundary_curve", "kind_counts", "special_points", "certification",
            "radial_extent", "info", "usable_boundary"} <= out.keys()
    dom = load_or_compute(CDPRParams(), "pd", 0.8, cache_dir=cache_dir)      # the cached artefact
    assert out["domain_id"] == dom.domain_id and out["area"] == pytest.approx(dom.area, rel=1e-12)
    assert out["boundary_curve"] == "fold" and out["certification"]["certified"]
    assert sorted(sp["kind"] for sp in out["special_points"]).count("CP") == 3
    assert out["hopf_arcs"] == []                    # a fold boundary
    assert _is_png(png)


def test_domain_pid_reports_the_criticality_of_its_hopf_arcs(cache_dir):
    out = run_json("domain", "--controller", "pid", "--cache-dir", cache_dir, timeout=300)
    arcs = out["hopf_arcs"]
    assert out["boundary_curve"] == "hopf" and len(arcs) == 6
    assert all({"from_deg", "to_deg", "mid_deg", "r_mid", "l1", "criticality"} <= a.keys() for a in arcs)
    gh = sorted(sp["data"]["phi_deg"] for sp in out["special_points"] if sp["kind"] == "GH")
    assert all("phi" not in sp["data"] for sp in out["special_points"])         # degrees only
    assert sorted(a["from_deg"] for a in arcs) == pytest.approx(gh, abs=1e-9)
    assert [a["criticality"] for a in arcs].count("subcritical") == 3
    assert all((a["l1"] > 0) == (a["criticality"] == "subcritical") for a in arcs)


def test_cycles_json_and_plot(tmp_path):
    png = tmp_path / "cycles.png"
    out = run_json("cycles", "--controller", "pid", "--angle", 0, "--angle", 90, "--points", 12, "--plot", png)
    by = {r["angle_deg"]: r for r in out["rays"]}
    for deg, crit, stable, side in ((0, "supercritical", True, 1), (90, "subcritical", False, -1)):
        ray = by[deg]
        assert {"r_hopf", "omega", "period_at_onset", "l1", "criticality", "cycles"} <= ray.keys()
        assert ray["criticality"] == crit and len(ray["cycles"]) == 12
        for c in ray["cycles"][1:]:
            assert {"r", "period", "position_amplitude", "stable", "state0"} <= c.keys()
            assert c["stable"] is stable and side * (c["r"] - ray["r_hopf"]) > 0
    assert _is_png(png)
    proc = run("cycles", "--controller", "pd", "--angle", 0)
    assert proc.returncode == 1 and "not a Hopf point" in proc.stderr


def test_margin_of_an_absurd_reference_is_one_clean_line(cache_dir):
    proc = subprocess.run([sys.executable, "-W", "error::RuntimeWarning", "-m", "cdpr_stability.cli.main", "margin",
                           "1e308", "0", "--cache-dir", str(cache_dir)], cwd=REPO, env=child_environment(0),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "Warning" not in proc.stderr, proc.stderr
    line = proc.stdout.strip()
    assert "q_r=(1e+308, 0.000000)" in line and "margin -1e+308 m, outside (outside_workspace)" in line
    assert len(line) < 200


def test_margin_json_matches_library(cache_dir):
    from cdpr_stability.domain import load_or_compute
    from cdpr_stability.model import CDPRParams

    dom = load_or_compute(CDPRParams(), "pd", 0.8, cache_dir=cache_dir)
    for q, inside in (((0.05, 0.02), True), ((0.3, 0.0), False)):
        out = run_json("margin", *q, "--controller", "pd", "--cache-dir", cache_dir)
        assert {"q_ref", "margin", "inside", "reason", "nearest_kind", "nearest_point", "domain_id"} <= out.keys()
        d, _, near = dom.margin([q])
        assert out["inside"] is inside and (out["margin"] > 0) is inside
        assert out["margin"] == pytest.approx(float(d[0]), abs=1e-12)
        assert out["nearest_point"] == pytest.approx(near[0].tolist(), abs=1e-12)
        assert out["reason"] == ("inside" if inside else "outside_stable:fold")


def test_simulate_inside_and_outside_the_pd_fold(tmp_path):
    png = tmp_path / "sim.png"
    inside = run_json("simulate", 0.05, 0, "--controller", "pd", "--duration", 40, "--plot", png)
    assert {"q_ref", "start", "duration", "outcome", "termination", "final_time", "final_position",
            "equilibrium_position", "min_tension", "growth_rate", "events"} <= inside.keys()
    assert inside["outcome"] in ("settled", "converging", "oscillating_decaying")
    assert inside["final_position"] == pytest.approx(inside["equilibrium_position"], abs=1e-3)
    assert _is_png(png)
    outside = run_json("simulate", 0.14, 0, "--controller", "pd", "--duration", 80)
    assert outside["outcome"] in ("drifting_away", "oscillating_growing", "winder_reached")


def test_surface_small_sweep(tmp_path):
    png = tmp_path / "surface.png"
    out = run_json("surface", "--levels", 2, "--omega0-min", 0.3, "--omega0-max", 0.4, "--no-omega-continuation",
                   "--plot", png)
    assert {"omega0_range", "levels", "timing"} <= out.keys()
    assert [lv["omega0"] for lv in out["levels"]] == pytest.approx([0.3, 0.4])
    assert out["levels"][0]["area"] < out["levels"][1]["area"]
    assert out["timing"]["workers"] == 2 and out["timing"]["levels"] == 2
    assert _is_png(png)


@pytest.mark.parametrize("argv, code, message", [
    (["ray", "--omega0", "-1"], 2, "must be > 0"),
    (["ray", "--controller", "lqr"], 2, "invalid choice"),
    (["ray", "--plot", "out.pdf"], 2, ".png or .svg"),
    (["margin", "0.1"], 2, "required"),
    (["simulate", "0.1", "nan"], 2, "finite"),
    (["surface", "--levels", "0"], 2, ">= 1"),
    (["ray", "--mass", "-1"], 2, "argument --mass: m: must be > 0"),
    (["surface", "--omega0-min", "0.5", "--omega0-max", "0.3"], 2, "omega0-min"),
])
def test_bad_input(argv, code, message):
    proc = run(*argv, timeout=30)
    assert proc.returncode == code
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
