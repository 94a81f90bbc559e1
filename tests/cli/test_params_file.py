"""``--params FILE`` on the analysis commands: the plant's section of the suite's ROS params file gives the
model (options override it, the resolved model is printed); a broken file is one line and exit 2."""

from __future__ import annotations

import pytest

from cli_helpers import REPO, run, run_json

PLANT = """/cdpr/plant:
  ros__parameters:
    controller: pd
    omega0: 0.7
    mass: 2.0
    friction: 0.5
    rate_hz: 20.0
    winders: [0.9, 0.5, -0.8, 0.6, 0.1, -1.0]
/cdpr/monitor:
  ros__parameters:
    safety_margin: 0.01
"""


def test_the_plant_section_is_the_model_and_options_override_it(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text(PLANT)
    from_file = run_json("ray", "--angle", "30", "--params", path)
    assert (from_file["controller"], from_file["omega0"]) == ("pd", 0.7)
    assert from_file["params"]["m"] == 2.0 and from_file["params"]["b"] == 0.5
    assert from_file["params"]["winders"] == [[0.9, 0.5], [-0.8, 0.6], [0.1, -1.0]]
    same = run_json("ray", "--angle", "30", "--controller", "pd", "--omega0", "0.7", "--mass", "2", "--friction",
                    "0.5", "--params", path)
    assert same["rays"] == from_file["rays"]
    overridden = run_json("ray", "--angle", "30", "--params", path, "--mass", "3", "--controller", "pid")
    assert (overridden["controller"], overridden["params"]["m"], overridden["omega0"]) == ("pid", 3.0, 0.7)
    assert overridden["rays"] != from_file["rays"]
    text = run("ray", "--angle", "30", "--params", path).stdout.splitlines()[0]
    assert text.startswith(f"model ({path}, options override): PD ω0 = 0.7 rad/s, m = 2 kg")
    assert "winders (0.9, 0.5), (-0.8, 0.6), (0.1, -1) m" in text


def test_the_shipped_params_file_describes_the_paper_robot():
    shipped = run_json("ray", "--angle", "0", "--params", REPO / "config" / "params.yaml")
    default = run_json("ray", "--angle", "0")
    assert shipped["rays"] == default["rays"] and shipped["params"] == default["params"]


@pytest.mark.parametrize("content, message", [
    ("/cdpr/plant:\n  ros__parameters:\n    mass: heavy\n", "plant parameter mass: expected a finite number"),
    ("/cdpr/plant:\n  ros__parameters:\n    mass: true\n", "plant parameter mass: expected a finite number"),
    ("/cdpr/plant:\n  ros__parameters:\n    controller: lqr\n", "expected pd or pid"),
    ("/cdpr/plant:\n  ros__parameters:\n    winders: [0.0, 1.0, 1.0, 0.0]\n", "winders: expected a flat list"),
    ("/cdpr/plant:\n  ros__parameters:\n    winders: [0.0, 1.0, 1.0, 0.0, 2.0, 2.0]\n", "strictly inside"),
    ("/cdpr/monitor:\n  ros__parameters:\n    clamp: false\n", "no plant section"),
    ("a: [1,\n", ":2:1: invalid YAML"),
    ("\x00\x01binary", "ROS params file"),
])
def test_a_broken_file_is_one_line_and_exit_2(tmp_path, content, message):
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    proc = run("ray", "--angle", "0", "--params", path, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cdpr-stability ray: error: argument --params") and message in lines[0]
