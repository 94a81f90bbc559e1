"""What a reader of the paper sees from the analysis commands: one-line errors, units in --help, where a
ray's stable branch really ends, the simulate verdict from the model, JSON keys and names (issue 15)."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest

from cli_helpers import run, run_json


def _one_line(proc, code: int) -> str:
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.mark.parametrize("argv, message", [
    (["ray", "--omega0", "x"], "argument --omega0: not a number: 'x'"),
    (["domain", "--controller", "lqr"], "invalid choice"),
    (["margin", "0.1"], "required: Y_R"),
    (["simulate", "0.1", "nan"], "must be finite"),
    (["surface", "--levels", "0"], "must be >= 1"),
    (["cycles", "--points", "2.5"], "not an integer"),
    (["ray", "--dpi", "5"], "[30, 1200]"),
    (["ray", "--mass", "-1"], "argument --mass: m: must be > 0"),
    (["simulate", "0", "0", "--damping-ratio", "0"], "argument --damping-ratio: xi: must be > 0"),
    (["surface", "--omega0-min", "0.5", "--omega0-max", "0.3"], "need --omega0-min < --omega0-max"),
    (["surface", "--omega0-min", "0.5", "--omega0-max", "0.5", "--levels", "1"], "--no-omega-continuation"),
])
def test_bad_input_is_one_line_with_the_help_hint_and_exit_2(argv, message):
    line = _one_line(run(*argv, timeout=60), 2)
    assert line.startswith(f"cdpr-stability {argv[0]}: error: ") and line.endswith("(see --help)")
    assert message in line


@pytest.mark.parametrize("argv, prog, message", [
    (["nosuch"], "cdpr-stability", "invalid choice: 'nosuch'"),
    (["up", "--duration", "x"], "cdpr-stability up", "argument --duration: not a number: 'x'"),
    (["up", "--duration", "-1"], "cdpr-stability up", "must be >= 0"),
    (["replay", "--rate", "0", "bag"], "cdpr-stability replay", "argument --rate: must be > 0"),
    (["demo", "--domain-id", "500"], "cdpr-stability demo", "--domain-id"),
])
def test_top_level_and_suite_errors_are_one_line_too(argv, prog, message):
    line = _one_line(run(*argv, timeout=60), 2)
    assert line.startswith(f"{prog}: error: ") and line.endswith("(see --help)")
    assert message in line


def test_replay_describes_itself():
    text = run("replay", "--help", timeout=60).stdout
    assert "Republish the messages of a bag" in text and "QoS" in text


def test_a_plot_into_a_missing_folder_is_refused_and_nothing_is_created(tmp_path):
    target = tmp_path / "missing" / "deeper" / "x.png"
    line = _one_line(run("ray", "--angle", 0, "--plot", target, timeout=60), 2)
    assert "does not exist" in line and str(target) in line
    assert not (tmp_path / "missing").exists()


def test_help_gives_units_and_the_table_i_values():
    from dataclasses import fields

    from cdpr_stability.model import CDPRParams

    ray = " ".join(run("ray", "--help", timeout=30).stdout.split())
    assert "largest r to continue to [m]" in ray and "[deg]" in ray and "[dots per inch]" in ray
    defaults = {f.name: f.default for f in fields(CDPRParams)}
    for option, name in (("mass", "m"), ("inertia", "inertia"), ("radius", "radius"), ("friction", "b"),
                         ("damping-ratio", "xi"), ("mean-torque", "c_moy")):
        text = ray.split(f"--{option} V")[-1].split("--", 1)[0]          # the entry, not the usage line
        shown = float(text.split("default: Table I, ", 1)[1].split(")", 1)[0])
        assert shown == pytest.approx(defaults[name], rel=1e-12), option
    sim = " ".join(run("simulate", "--help", timeout=30).stdout.split())
    assert "X_R reference x_r [m]" in sim and "Y_R reference y_r [m]" in sim and "start position at rest [m]" in sim
    assert "observed_min_tension [N]" in sim
    sur = " ".join(run("surface", "--help", timeout=30).stdout.split())
    assert "lowest ω0 [rad/s]" in sur and "highest ω0 [rad/s]" in sur and "r* is the radius" in sur


def test_a_heavy_platform_is_stable_until_its_equilibrium_leaves_the_triangle():
    out = run_json("ray", "--mass", "1e30")
    by = {r["angle_deg"]: r for r in out["rays"]}
    # the winder triangle (0.866, 0.5), (-0.866, 0.5), (0, -1): top edge y = 0.5, right edge at x = 1/√3 on y = 0
    assert by[90]["termination"] == "left_workspace" and by[90]["r_end"] == pytest.approx(0.5, abs=1e-3)
    assert by[0]["termination"] == "left_workspace" and by[0]["r_end"] == pytest.approx(1 / math.sqrt(3), abs=1e-3)
    assert by[90]["continuation"]["r_end"] == pytest.approx(0.6)          # the engine went on to --rmax
    text = run("ray", "--mass", "1e30").stdout
    assert "stable up to r = 0.500000 m" in text and "0.6000" not in text
    assert text.count("termination left_workspace") == 2


def test_each_ray_reports_its_termination_and_r_end():
    out = run_json("ray", "--controller", "pd")
    for ray in out["rays"]:
        first = ray["first_instability"]
        assert ray["termination"] == first["kind"] and ray["r_end"] == pytest.approx(first["r"], abs=1e-12)
        assert first["inside_workspace"] is True
    text = run("ray", "--controller", "pd").stdout
    assert "termination fold, r_end 0.125686 m" in text and "termination branch_point, r_end 0.311363 m" in text


def test_simulate_keeps_the_requested_minimum_tension_apart_from_the_observed_one():
    out = run_json("simulate", 0.05, 0, "--controller", "pd", "--duration", 5, "--min-tension", 0.5)
    assert out["min_tension"] == 0.5
    assert 0.5 < out["observed_min_tension"] < 1.5 and out["observed_min_tension"] != out["min_tension"]


@pytest.mark.parametrize("argv, outcome, stable", [
    # past the supercritical Hopf at r = 0.12606: the unstable equilibrium is never settled on
    (["0.128", "0", "--duration", "400"], "oscillating_sustained", False),
    # just inside (the slowest mode decays at 0.0028 1/s): not settled in 400 s, but decaying
    (["0.124", "0", "--duration", "400"], "oscillating_decaying", True),
    # 0.074 m inside the PD domain, 10 s: on its way to a stable equilibrium, not drifting away
    (["0.05", "0", "--controller", "pd", "--duration", "10"], "converging", True),
    # past the PD fold: no equilibrium; a monotone drift before the winder is reached, not an oscillation
    (["0.14", "0", "--controller", "pd", "--duration", "20"], "drifting_away", None),
])
def test_simulate_verdict_follows_the_model(argv, outcome, stable):
    out = run_json("simulate", *argv)
    assert out["outcome"] == outcome, out
    assert out["equilibrium_stable"] is stable
    assert (out["equilibrium_position"] is None) is (stable is None)


def test_simulate_chooses_its_duration_from_the_slowest_mode():
    out = run_json("simulate", 0.05, 0, "--controller", "pd")
    re, im = out["slowest_eigenvalue"]
    assert re < 0 and out["duration"] == pytest.approx(max(12 / abs(re), 20 * 2 * math.pi / abs(im)), rel=1e-9)
    assert out["outcome"] == "settled"


def test_simulate_lists_its_events():
    proc = run("simulate", 0.14, 0, "--controller", "pd", "--duration", 80)
    assert proc.returncode == 0
    assert "1 event:" in proc.stdout and "reached winder A1" in proc.stdout
    out = run_json("simulate", 0.14, 0, "--controller", "pd", "--duration", 80)
    assert [e["kind"] for e in out["events"]] == ["winder_reached"] and out["events"][0]["index"] == 0


def test_cycles_say_how_many_are_shown_and_why_a_pd_has_none():
    proc = run("cycles", "--angle", 0, "--points", 40)
    assert proc.returncode == 0
    assert "9 of 40 cycles shown (--json: all)" in proc.stdout
    assert len([line for line in proc.stdout.splitlines() if line.strip().startswith("#")]) == 9
    line = _one_line(run("cycles", "--controller", "pd", "--angle", 0), 1)
    assert "a PD stability boundary has no Hopf point" in line and "NoHopfOnRayError" not in line


def test_cycles_json_gives_the_floquet_multipliers_of_every_cycle():
    out = run_json("cycles", "--angle", 0, "--points", 6)
    cycles = out["rays"][0]["cycles"]
    assert len(cycles) == 6
    for c in cycles:
        mu = [complex(*m) for m in c["floquet_multipliers"]]
        assert len(mu) == 6                                   # PID: 6 states
        assert min(abs(m - 1) for m in mu) < 1e-3             # the trivial multiplier
        others = sorted(mu, key=lambda m: abs(m - 1))[1:]
        assert (max(abs(m) for m in others) < 1) is c["stable"]


def _walk(value, path=""):
    if isinstance(value, dict):
        for k, v in value.items():
            yield f"{path}.{k}", v
            yield from _walk(v, f"{path}.{k}")
    elif isinstance(value, list):
        for v in value:
            yield from _walk(v, path + "[]")


def test_json_kinds_are_names_and_angles_degrees(tmp_path):
    out = run_json("domain", "--controller", "pd", "--cache-dir", tmp_path)
    names = {"fold", "hopf", "branch_point", "tension", "workspace"}
    assert out["usable_boundary"] and all(row[2] in names for row in out["usable_boundary"])
    keys = [k for k, _ in _walk(out)]
    assert not any(k.endswith(".phi") for k in keys)


def test_surface_shows_the_codim2_points_domain_lists_and_no_worker_pids(tmp_path):
    dom = run_json("domain", "--cache-dir", tmp_path)
    gh_domain = sorted(sp["data"]["phi_deg"] for sp in dom["special_points"] if sp["kind"] == "GH")
    assert len(gh_domain) == 6
    proc = run("surface", "--levels", 2, "--omega0-min", 0.45, "--omega0-max", 0.5, "--no-omega-continuation")
    assert proc.returncode == 0, proc.stderr
    assert "ω0=0.5000 rad/s: hopf boundary" in proc.stdout and "codim-2: GH ×6" in proc.stdout
    assert "surface: GH points on the Hopf boundaries: 2/2 done" in proc.stderr
    out = run_json("surface", "--levels", 2, "--omega0-min", 0.45, "--omega0-max", 0.5, "--no-omega-continuation")
    gh_surface = sorted(c["data"]["phi_deg"] for c in out["levels"][1]["codim2"] if c["kind"] == "GH")
    assert gh_surface == pytest.approx(gh_domain, abs=1e-3)
    keys = [k for k, _ in _walk(out)]
    assert not any("worker" in k.rsplit(".", 1)[-1] and k.rsplit(".", 1)[-1] != "workers" for k in keys), keys


def test_surface_gives_progress_for_the_omega_continuation():
    proc = run("surface", "--levels", 2, "--omega0-min", 0.45, "--omega0-max", 0.5, "--angle", 0, "--angle", 90)
    assert proc.returncode == 0, proc.stderr
    assert "surface: (ω0, r) continuation: 2/2 done" in proc.stderr and "…" not in proc.stderr


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_dpi_sets_the_png_resolution(tmp_path):
    small, large = tmp_path / "a.png", tmp_path / "b.png"
    assert run("ray", "--angle", 0, "--plot", small, "--dpi", 50).returncode == 0
    assert run("ray", "--angle", 0, "--plot", large, "--dpi", 100).returncode == 0
    (w1, h1), (w2, h2) = _png_size(small), _png_size(large)
    assert w2 / w1 == pytest.approx(2, rel=0.05) and h2 / h1 == pytest.approx(2, rel=0.05)


def _help_text(command: str) -> str:
    return " ".join(run(command, "--help", timeout=30).stdout.split())


@pytest.mark.parametrize("argv", [
    ["ray", "--angle", "0"],
    ["cycles", "--angle", "0", "--points", "3"],
    ["margin", "0.05", "0"],
    ["simulate", "0.14", "0", "--controller", "pd", "--duration", "40"],
    ["surface", "--levels", "2", "--omega0-min", "0.45", "--omega0-max", "0.5", "--angle", "0"],
    ["domain"],
    ["continue", "0.1", "0", "--second", "m", "--range", "0.1", "2"],
])
def test_every_json_key_is_documented_in_the_help(argv, tmp_path):
    if argv[0] in ("margin", "domain"):
        argv = argv + ["--cache-dir", str(tmp_path)]
    out = run_json(*argv)
    missing = undocumented_keys(out, _help_text(argv[0]))
    assert not missing, missing


#: free-form dicts of the results, described as a whole: info timings, a special point's data, the
#: verdict's evidence, a level's codim-2 data
FREE_FORM = {"info", "data", "params", "certification", "verdict", "timing", "kind_counts", "low_end", "start"}


def undocumented_keys(out: dict, doc: str) -> set[str]:
    """The keys of the result and of its records that the help text ``doc`` does not name."""
    missing = set()
    for key, _value in _walk(out):
        parts = key.strip(".").replace("[]", "").split(".")
        if any(p in FREE_FORM for p in parts[:-1]):
            continue
        if not re_word(parts[-1], doc):
            missing.add(key)
    return missing


def re_word(key: str, text: str) -> bool:
    import re

    return re.search(rf"(?<![\w]){re.escape(key)}(?![\w])", text) is not None


def test_a_branch_that_runs_into_a_winder_ends_at_the_workspace_not_at_a_bifurcation():
    # PD ω0 = 1.2 at 0°: the stable equilibrium reaches the winder at (0.866, 0.5) m -- no eigenvalue
    # crosses 0 there (the model is singular at a winder), so no fold / branch point is reported (issue 18)
    ray = run_json("ray", "--controller", "pd", "--omega0", "1.2", "--angle", "0")["rays"][0]
    assert ray["termination"] == "left_workspace" and ray["first_instability"]["kind"] == "none"
    assert 0.4 < ray["r_end"] < 0.5 and ray["oracle"]["kind"] == "workspace"
