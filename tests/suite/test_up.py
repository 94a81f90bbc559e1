"""``cdpr-stability up`` end to end: separate node processes over loopback DDS, real scenario player."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cdpr_stability.domain

ROOT = Path(__file__).resolve().parents[2]
MONITOR_AVAILABLE = hasattr(cdpr_stability.domain, "load_or_compute")
needs_monitor = pytest.mark.skipif(
    not MONITOR_AVAILABLE,
    reason="the monitor needs cdpr_stability.domain.load_or_compute, which has not landed yet")

TINY = """
name: tiny
rate_hz: 2
segments:
  - step: {to: [0.03, 0.0], label: inside}
  - hold: {duration: 1}
  - step: {to: [0.25, 0.0], label: outside}
  - step: {to: [.nan, 0.0], label: nan}
  - step: {to: [0.02, 0.0], frame: world, label: wrong frame}
  - step: {to: [0.02, 0.0], stale: true, label: stale}
  - hold: {duration: 1}
"""


def up(ros_env, tmp_path, *args, timeout=120):
    argv = [sys.executable, "-m", "cdpr_stability.cli.main", "up", "--domain-id", ros_env["ROS_DOMAIN_ID"],
            "--log-dir", str(tmp_path / "logs"), *args]
    started = time.monotonic()
    out = subprocess.run(argv, env=ros_env, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    out.wall_s = time.monotonic() - started
    return out


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return path


def test_up_plays_a_scenario_with_plant_and_recorder_and_exits_0(ros_env, tmp_path, tiny):
    summary = tmp_path / "summary.json"
    bag = tmp_path / "bag"
    out = up(ros_env, tmp_path, "--scenario", str(tiny), "--no-monitor", "--bag-dir", str(bag),
             "--time-scale", "4", "--summary", str(summary), "--controller", "pd", "--omega0", "0.8")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "[scenario] done: 5 requests" in out.stdout
    result = json.loads(summary.read_text())
    assert result["requests_published"] == 5 and result["scenario"] == "tiny"
    assert result["verdicts"] == 0 and result["domain_ready"] is False
    assert result["final_position"] is not None  # the player heard the plant
    # the recorder got every request and the plant's latched configuration (the pd/0.8 override applied)
    from rclpy.serialization import deserialize_message
    from cdpr_stability_msgs.msg import PlantConfiguration

    from cdpr_stability.bag import BagReader

    with BagReader(bag) as reader:
        assert reader.topics["/cdpr/reference_request"].message_count == 5
        assert reader.topics["/cdpr/state"].message_count > 10
        config = [m for m in reader.messages(["/cdpr/configuration"])]
    assert len(config) == 1
    config = deserialize_message(config[0].data, PlantConfiguration)
    assert (config.controller, config.omega0) == ("pd", 0.8)
    for name in ("plant", "recorder", "scenario_player"):
        assert f"{name} 0" in out.stdout
    # the demo's figure is drawn from such a bag
    from cdpr_stability.cli.suite import load_run_data
    from cdpr_stability.suite.plot import format_table, plot_run

    data = load_run_data(bag, title="test")
    assert len(data.position) == len(data.tensions) == len(data.sim_time) > 10
    assert data.sim_time[-1] > data.sim_time[0] and data.winders.shape == (3, 2)
    png = plot_run(data, tmp_path / "run.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = format_table([{"controller": "PD ω0=0.8", "accepted": 1, "rejected_by_reason": {"NOT_FINITE": 1},
                           "min_margin": 0.02, "final_position": [0.0, 0.0], "returncode": 0,
                           "bag": str(bag), "png": str(png)}])
    assert "NOT_FINITE 1" in table and "+0.0200" in table


def test_up_without_scenario_stops_after_duration(ros_env, tmp_path):
    out = up(ros_env, tmp_path, "--no-monitor", "--no-record", "--duration", "3")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "plant 0" in out.stdout
    assert (tmp_path / "logs" / "plant.log").is_file()


def test_up_viz_starts_the_visualizer_too(ros_env, tmp_path):
    out = up(ros_env, tmp_path, "--viz", "--no-record", "--duration", "6")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "visualizer 0" in out.stdout and "monitor 0" in out.stdout
    assert "[cdpr.visualizer]" in (tmp_path / "logs" / "visualizer.log").read_text()


def test_up_reports_a_crashed_node_with_exit_1(ros_env, tmp_path):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("occupied")  # the recorder cannot create its bag there: it exits 1 at start
    out = up(ros_env, tmp_path, "--bag-dir", str(blocker / "bag"), "--no-monitor", "--duration", "30")
    assert out.returncode == 1, out.stdout + out.stderr
    assert "FAILED: recorder exited with code 1" in out.stdout
    assert out.wall_s < 25  # noticed at once, not after the duration


def test_up_refuses_a_parameter_out_of_range_before_starting_any_node(ros_env, tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("/cdpr/plant:\n  ros__parameters:\n    omega0: -3.0\n")  # outside the declared range
    out = up(ros_env, tmp_path, "--params", str(params), "--no-monitor", "--no-record", "--duration", "30")
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.startswith("up: plant: invalid parameter 'omega0': -3.0 refused") and "Traceback" not in out.stderr
    assert not (tmp_path / "logs").exists()


def test_up_refuses_a_malformed_scenario(ros_env, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("segments:\n  - jump: {to: [0, 0]}\n")
    out = up(ros_env, tmp_path, "--scenario", str(bad))
    assert out.returncode == 2
    assert "unknown segment type 'jump'" in out.stderr


@needs_monitor
def test_up_with_monitor_accepts_inside_and_rejects_each_bad_request(ros_env, tmp_path, tiny):
    summary = tmp_path / "summary.json"
    out = up(ros_env, tmp_path, "--scenario", str(tiny), "--no-record", "--time-scale", "4",
             "--summary", str(summary), timeout=400)
    assert out.returncode == 0, out.stdout + out.stderr
    result = json.loads(summary.read_text())
    assert result["domain_ready"] is True
    assert result["by_reason"] == {"ACCEPTED": 1, "OUTSIDE_STABLE_DOMAIN": 1, "NOT_FINITE": 1,
                                   "WRONG_FRAME": 1, "STALE_STAMP": 1}, out.stdout
    assert result["accepted"] == 1 and result["rejected"] == 4
    assert result["last_margin"]["reference"] == pytest.approx([0.03, 0.0])
    assert result["last_margin"]["margin"] > 0.0
    assert "REJECTED (+0.250, +0.000) [cdpr_base] OUTSIDE_STABLE_DOMAIN" in out.stdout
