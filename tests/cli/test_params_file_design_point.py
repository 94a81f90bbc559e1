"""``--params FILE`` refuses a plant section the plant would refuse at start-up (issue 18): no model, or a
design point that is not usable (the plant's own check_design_point), in one line with exit 2 — whatever the
options override, the file describes a robot that cannot run.

The expected centre tensions are analytic: on the paper's equilateral triangle Γ_c = C_moy·Π·1 = C_moy·1,
so T_k = C_moy / R = C_moy / 0.05 m."""

from __future__ import annotations

import pytest

from cli_helpers import run, run_json

SECTION = "/cdpr/plant:\n  ros__parameters:\n"


@pytest.mark.parametrize("body, message", [
    ("    mean_torque: -0.05\n", "cables 1, 2, 3 tensions at the centre -1, -1, -1 N (mean_torque -0.05 N m gives "
                                 "no positive pretension"),
    ("    mean_torque: 0.0\n", "cables 1, 2, 3 tensions at the centre 0, 0, 0 N (mean_torque 0 N m"),
    ("    mean_torque: -0.1\n    radius: 0.1\n", "tensions at the centre -1, -1, -1 N (mean_torque -0.1 N m"),
    # the paper's triangle scaled to 1e-16 m: the design's cancellation is lost in round-off
    ("    winders: [0.8660254037844386e-16, 0.5e-16, -0.8660254037844386e-16, 0.5e-16, 0.0, -1.0e-16]\n",
     "the centre equilibrium is not asymptotically stable"),
    ("    omega0: 0.0\n", "plant parameter omega0: must be > 0, got 0.0"),
    ("    mass: -1.0\n", "plant parameter mass: must be > 0, got -1.0"),
    ("    damping_ratio: 0.0\n    controller: pd\n", "plant parameter damping_ratio: must be > 0"),
])
def test_a_file_the_plant_would_refuse_is_one_line_and_exit_2(tmp_path, body, message):
    path = tmp_path / "robot.yaml"
    path.write_text(SECTION + body)
    # an option overriding the refused value does not make the file one the plant would run
    proc = run("ray", "--angle", "0", "--params", path, "--mean-torque", "0.05", timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"cdpr-stability ray: error: argument --params: {path}: ")
    assert message in lines[0] and lines[0].endswith("(see --help)")
    assert "Traceback" not in proc.stderr and not proc.stdout


def test_a_positive_mean_torque_runs_and_is_the_model(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text(SECTION + "    mean_torque: 0.2\n    controller: pd\n    omega0: 0.8\n")
    result = run_json("ray", "--angle", "0", "--params", path)
    assert result["params"]["c_moy"] == 0.2 and (result["controller"], result["omega0"]) == ("pd", 0.8)
