"""Process supervision and command building of ``up`` (no ROS needed)."""

from __future__ import annotations

import sys
import time

from cdpr_stability.cli.launcher import Supervisor, UpOptions, find_config, node_command, ros_value, up_commands

IGNORE_SIGINT = "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); print('up', flush=True); time.sleep(60)"


def test_stop_escalates_to_sigterm_when_sigint_is_ignored(tmp_path):
    supervisor = Supervisor(3, tmp_path, stop_timeout_s=0.5)
    managed = supervisor.start("stubborn", [sys.executable, "-c", IGNORE_SIGINT], stream=True)
    deadline = time.monotonic() + 20
    while "up" not in managed.log_path.read_text() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert supervisor.stop(managed) == -15
    assert managed.escalation == "SIGTERM" and managed.stopped_by_us
    assert supervisor.unexpected_exits() == []
    assert supervisor.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and supervisor.env["ROS_DOMAIN_ID"] == "3"


def test_a_process_that_exits_on_its_own_is_unexpected_unless_expected(tmp_path):
    supervisor = Supervisor(3, tmp_path)
    crash = supervisor.start("crash", [sys.executable, "-c", "raise SystemExit(3)"])
    player = supervisor.start("player", [sys.executable, "-c", "pass"], expected_exit=True)
    crash.process.wait(timeout=20)
    player.process.wait(timeout=20)
    assert supervisor.unexpected_exits() == [crash]


def test_up_commands_pass_params_file_and_overrides(tmp_path):
    options = UpOptions(scenario=tmp_path / "s.yaml", controller="pd", omega0=0.8, time_scale=5.0,
                        bag_dir=tmp_path / "bags" / "demo_pd")
    commands = {name: argv for name, argv, _ in up_commands(options, tmp_path)}
    assert list(commands) == ["recorder", "plant", "monitor", "scenario_player"]
    plant = commands["plant"]
    assert plant[1:3] == ["-m", "cdpr_stability.nodes.plant"]
    assert plant[plant.index("--params-file") + 1] == str(find_config("params.yaml"))
    assert plant.index("--params-file") < plant.index("controller:=pd")  # -p wins over the file
    assert {"controller:=pd", "omega0:=0.8", "time_scale:=5.0"} <= set(plant)
    assert "__ns:=/cdpr" in plant
    recorder = commands["recorder"]
    assert f"output_dir:={tmp_path / 'bags'}" in recorder and "bag_name:=demo_pd" in recorder
    player = commands["scenario_player"]
    assert "wait_for_subscribers:=2" in player and "wait_for_state_subscribers:=3" in player
    assert "time_scale:=5.0" in player


def test_ros_values():
    assert ros_value(True) == "true" and ros_value(0.5) == "0.5" and ros_value(3) == "3"
    assert ros_value(["/a", "/b"]) == "[/a,/b]"
    assert ros_value("") == "''" and ros_value("a:b") == "'a:b'"
    assert node_command("m", parameters={"x": 1.0})[-2:] == ["-p", "x:=1.0"]
