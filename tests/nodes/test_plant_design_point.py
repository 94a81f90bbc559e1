"""Issue 18, the plant side: the plant runs only a configuration whose design point (the centre, q_r = 0) is
usable (model/design_point.py), so the monitor always gets a configuration it can serve. A refused change
leaves the plant's configuration and the monitor's domain in force; an accepted one brings a new domain."""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import pytest
from cdpr_stability_msgs.msg import PlantConfiguration

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "faults"))
from fault_helpers import PLANT_ARGS, Link  # noqa: E402
from ros_helpers import LATCHED, ROOT, node_command, set_parameter  # noqa: E402

from cdpr_stability.model import CDPRParams, ControllerKind  # noqa: E402
from cdpr_stability.model.design_point import NEAR_CENTRE, check_design_point  # noqa: E402
from cdpr_stability.nodes.plant import MODEL_PARAMETERS, RANGES  # noqa: E402


def test_every_corner_of_the_declared_ranges_passes_the_design_point_check():
    """The ranges exclude what can never be valid (C_moy <= 0) and nothing the check would accept: at the
    corners of the box, for both controllers, the centre is a usable design point (conditions 1-4); where
    the check refuses a corner it is by condition 5, the domain about it smaller than the 0.1 mm disc (a
    range is not narrowed for what only some combinations lack)."""
    names = ["omega0", *MODEL_PARAMETERS]
    refused = 0
    for kind in ControllerKind:
        for corner in itertools.product(*(RANGES[name] for name in names)):
            values = dict(zip(names, corner))
            params = CDPRParams(**{field: values[name] for name, field in MODEL_PARAMETERS.items()})
            assert check_design_point(params, kind, values["omega0"], min_radius=0.0).usable, (kind, values)
            check = check_design_point(params, kind, values["omega0"])
            assert check.usable or check.failed == NEAR_CENTRE, (kind, values, check.reason)
            refused += not check.usable
    assert 0 < refused < 2 ** (len(names) + 1)
    low = RANGES["mean_torque"][0]
    assert low > 0.0 and not check_design_point(CDPRParams(c_moy=0.0), "pid", 0.5).usable


@pytest.fixture
def plant_in_process():
    import rclpy

    from cdpr_stability.nodes.plant import PlantNode

    rclpy.init()
    node = PlantNode()
    yield node
    node.destroy_node()
    rclpy.shutdown()


def test_the_validation_callback_refuses_an_unusable_design_point_and_keeps_the_running_configuration(
        plant_in_process):
    """The callback itself, behind the ranges (rclpy refuses C_moy <= 0 before calling it): it is what would
    refuse a range-valid configuration whose design point is not usable."""
    from rclpy.parameter import Parameter

    node = plant_in_process
    before = (node.config_hash, node.integrator, node.params, node.controller, node.omega0)
    result = node._validate_parameters([Parameter("mean_torque", value=-0.05)])
    assert not result.successful
    assert result.reason == ("refused mean_torque -0.05: cables 1, 2, 3 tensions at the centre -1, -1, -1 N "
                             "(mean_torque -0.05 N m gives no positive pretension: the centre tensions have the "
                             "sign of mean_torque)"), result.reason
    assert "\n" not in result.reason
    # judged as a whole with the other values of the same request
    result = node._validate_parameters([Parameter("controller", value="pd"), Parameter("mean_torque", value=0.0)])
    assert not result.successful
    assert result.reason.startswith("refused controller 'pd', mean_torque 0.0: cables 1, 2, 3 tensions at the centre "
                                    "0, 0, 0 N"), result.reason
    assert (node.config_hash, node.integrator, node.params, node.controller, node.omega0) == before
    assert node.get_parameter("mean_torque").value == 0.05
    assert node._validate_parameters([Parameter("mean_torque", value=0.08), Parameter("controller", value="pd")]) \
        .successful


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


@pytest.mark.parametrize("source", ["command_line", "params_file"])
@pytest.mark.parametrize("value", [-0.05, 0.0])
def test_a_start_up_mean_torque_without_pretension_is_refused_in_one_line(ros_env, tmp_path, source, value):
    argv = node_command("plant", *PLANT_ARGS)
    if source == "command_line":
        argv += ["-p", f"mean_torque:={value}"]
    else:
        path = tmp_path / "params.yaml"
        path.write_text(f"/cdpr/plant:\n  ros__parameters:\n    mean_torque: {value}\n")
        argv += ["--params-file", str(path)]
    result = subprocess.run(argv, env=ros_env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    line = one_line(result.stderr)
    assert result.returncode == 2, result.stderr
    assert line.startswith("plant: invalid parameter 'mean_torque'") and f"value: {value}" in line, line
    assert ("the command line" if source == "command_line" else str(tmp_path / "params.yaml")) in line, line


def test_a_start_up_configuration_whose_design_point_fails_is_refused_in_one_line(ros_env):
    argv = [sys.executable, str(Path(__file__).parent / "plant_design_point_script.py"),
            "--ros-args", "-r", "__ns:=/cdpr", "-p", "controller:=pd"]
    result = subprocess.run(argv, env=ros_env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    line = one_line(result.stderr)
    assert result.returncode == 2, result.stderr
    assert line == ("plant: invalid parameter values: the design point (the centre) is unusable: cables 1, 2, 3 "
                    "tensions at the centre -1, -1, -1 N (mean_torque -0.05 N m gives no positive pretension: the "
                    "centre tensions have the sign of mean_torque) (from the command line)"), line
    assert "plant running" not in result.stdout + result.stderr


@pytest.mark.timeout(150)
def test_a_refused_change_keeps_the_configuration_and_the_domain_an_accepted_one_brings_a_new_domain(
        ros_processes, test_node, tmp_path):
    plant = ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}",
                                               "max_reference_age_s:=5.0"), "monitor", cwd=ROOT)
    link = Link(test_node)
    configurations: list[PlantConfiguration] = []
    test_node.node.create_subscription(PlantConfiguration, "/cdpr/configuration", configurations.append, LATCHED)
    assert link.spin_until(lambda: configurations and link.domains and link.states
                           and link.domains[-1].config_hash == configurations[-1].config_hash
                           and link.requests.get_subscription_count(), 90.0), monitor.log_path.read_text()[-2000:]
    config, domain = configurations[-1], link.domains[-1]
    first = link.request(link.message(0.02, 0.0))
    assert first.accepted and first.domain_id == domain.domain_id, first.reason_text

    # refused: C_moy <= 0 gives no pretension at the centre (the declared range says so)
    for value in (-0.05, 0.0):
        result = set_parameter(test_node, "/cdpr/plant", "mean_torque", value)
        assert not result.successful and "mean_torque" in result.reason, result.reason
    states_before = len(link.states)
    link.spin_until(lambda: False, 2.0)
    assert len(link.states) > states_before + 10 and plant.poll() is None
    assert [c.config_hash for c in configurations] == [config.config_hash]   # nothing new published
    assert {s.config_hash for s in link.states[states_before:]} == {config.config_hash}
    assert [d.domain_id for d in link.domains] == [domain.domain_id]         # the monitor kept its domain
    inside = link.request(link.message(0.03, 0.0))
    assert inside.accepted and inside.domain_id == domain.domain_id, inside.reason_text
    log = plant.log_path.read_text()
    assert "reconfigured" not in log
    # one log line per refused change, with the physical reason
    refusals = [line for line in log.splitlines() if "refused mean_torque" in line]
    assert len(refusals) == 2 and all("pretension" in line for line in refusals), log

    # accepted: a valid change of ω0 (PID domain ~0.5 s to compute) ends with a new domain ready
    result = set_parameter(test_node, "/cdpr/plant", "omega0", 0.6)
    assert result.successful, result.reason
    assert link.spin_until(lambda: configurations[-1].config_hash != config.config_hash, 10.0)
    new = configurations[-1]
    assert new.omega0 == 0.6 and new.mean_torque == 0.05
    assert link.spin_until(lambda: link.domains[-1].config_hash == new.config_hash, 60.0), \
        monitor.log_path.read_text()[-2000:]
    new_domain = link.domains[-1]
    assert new_domain.domain_id != domain.domain_id and new_domain.omega0 == 0.6

    def accepted_in_new_domain():
        verdict = link.request(link.message(0.02, 0.0))
        return verdict.accepted and verdict.domain_id == new_domain.domain_id

    # the monitor serves the new domain once the plant's state confirms the configuration
    assert link.spin_until(accepted_in_new_domain, 20.0), link.verdicts[-1].reason_text
    assert link.states[-1].config_hash == new.config_hash
