"""Issue 18, plant/monitor agreement over DDS (real plant and monitor processes): seeded random plant
parameters set at run time (one atomic ``set_parameters_atomically`` per draw, as ``ros2 param set`` would
per parameter) always end with a domain ready for the plant's new configuration hash, served to requests,
or with the plant refusing the change with its reason (configuration and domain kept); never with a monitor
without a domain.

Draws over the plant's declared ranges where a domain is computable in the test's time: both controllers,
ω0 log-uniform in [0.05, 20] rad/s, m log-uniform in [0.1, 10] kg, b in [0, 2] N s/m, ξ in [0.3, 1.2],
C_moy log-uniform in [0.01, 10] N m; one change the plant refuses by its declared range (C_moy = 0: no
pretension) and one corner whose domain is a 0.7 µm disc (PID ω0 = 0.05, C_moy = 10 N m, m = 0.1 kg), which
the plant must refuse by its disc check (model/design_point.py, condition 5: the monitor would have no usable
domain).  A random draw the plant refuses by that check is confirmed by the domain itself: computed without
the check, its inradius about the centre is below the disc (within the check's 32-ray reach, +0.5 %).
8 draws (~2 min on 2 cores); ``CDPR_AGREEMENT_DRAWS=N`` for more, ``CDPR_AGREEMENT_SEED`` for another seed."""

from __future__ import annotations

import os

import numpy as np
import pytest
from cdpr_stability_msgs.msg import PlantConfiguration, ReferenceVerdict
from rcl_interfaces.msg import Parameter
from rcl_interfaces.srv import SetParametersAtomically

from cdpr_stability.nodes.topics import LATCHED
from ros_helpers import ROOT, node_command, parameter_value

N_DRAWS = int(os.environ.get("CDPR_AGREEMENT_DRAWS", "8"))
SEED = int(os.environ.get("CDPR_AGREEMENT_SEED", "1818"))
#: the draw that is replaced by a change the plant must refuse (mean_torque 0 is outside (0, 10] N m)
REFUSED_DRAW = 2
#: the draw that is replaced by the corner without a usable domain (the plant accepted it before the disc check)
CORNER_DRAW = 1
CORNER = {"controller": "pid", "omega0": 0.05, "mass": 0.1, "mean_torque": 10.0}
NEAR_CENTRE = "no usable domain near the centre"


def draws(n: int, seed: int = SEED) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({"controller": "pid" if rng.random() < 0.5 else "pd",
                    "omega0": round(float(np.exp(rng.uniform(np.log(0.05), np.log(20.0)))), 4),
                    "mass": round(float(np.exp(rng.uniform(np.log(0.1), np.log(10.0)))), 4),
                    "friction": round(float(rng.uniform(0.0, 2.0)), 4),
                    "damping_ratio": round(float(rng.uniform(0.3, 1.2)), 4),
                    "mean_torque": round(float(np.exp(rng.uniform(np.log(0.01), np.log(10.0)))), 4)})
    if n > CORNER_DRAW:
        out[CORNER_DRAW] = dict(out[CORNER_DRAW], **CORNER)
    if n > REFUSED_DRAW:
        out[REFUSED_DRAW] = dict(out[REFUSED_DRAW], mean_torque=0.0)
    return out


def confirm_no_disc(values: dict) -> None:
    """The domain of the configuration ``values`` (the plant's defaults otherwise), computed without the disc
    check, does not contain the disc the plant asked for (up to its 32 rays' reach r_min / cos(π/32))."""
    from cdpr_stability.domain.artifact import compute_domain, inradius
    from cdpr_stability.model import CDPRParams
    from cdpr_stability.model.design_point import DISC_RAYS, minimum_radius

    params = CDPRParams(m=values["mass"], b=values["friction"], xi=values["damping_ratio"],
                        c_moy=values["mean_torque"])
    domain = compute_domain(params, values["controller"], values["omega0"], min_radius=0.0)
    assert inradius(domain.vertices) < minimum_radius(params) / np.cos(np.pi / DISC_RAYS), values


def set_atomically(test_node, node_name: str, values: dict):
    client = test_node.node.create_client(SetParametersAtomically, f"{node_name}/set_parameters_atomically")
    request = SetParametersAtomically.Request(
        parameters=[Parameter(name=name, value=parameter_value(value)) for name, value in values.items()])
    response = test_node.call(client, request, 20.0)
    test_node.node.destroy_client(client)
    return response.result


@pytest.mark.timeout(60 + 40 * N_DRAWS)
def test_every_accepted_plant_change_ends_with_a_served_domain(ros_processes, test_node, tmp_path):
    import sys

    sys.path.insert(0, str(ROOT / "tests" / "faults"))
    from fault_helpers import PLANT_ARGS, Link
    from test_monitor_no_domain import ask, last_monitor_status

    ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}", "max_reference_age_s:=5.0"),
                                  "monitor", cwd=ROOT)
    link = Link(test_node)
    configurations: list[PlantConfiguration] = []
    test_node.node.create_subscription(PlantConfiguration, "/cdpr/configuration", configurations.append, LATCHED)
    assert link.spin_until(lambda: link.domains and configurations and link.requests.get_subscription_count(), 60.0)

    def domain_for(config_hash: str):
        return next((d for d in reversed(link.domains) if d.config_hash == config_hash), None)

    outcomes = []
    for k, values in enumerate(draws(N_DRAWS)):
        before = configurations[-1].config_hash
        served_before = domain_for(before)
        result = set_atomically(test_node, "/cdpr/plant", values)
        if not result.successful:
            # refused with its reason, nothing changed: the same configuration, still served by its domain
            if k == REFUSED_DRAW:
                assert "mean_torque" in result.reason, (values, result.reason)
                outcomes.append("refused")
            else:
                assert NEAR_CENTRE in result.reason and "\n" not in result.reason, (values, result.reason)
                outcomes.append("no usable domain")
            link.spin_until(lambda: False, 1.0)
            assert configurations[-1].config_hash == before and served_before is not None
            verdict = ask(link, 0.0, 0.0)
            assert verdict.domain_id == served_before.domain_id, verdict.reason_text
            continue
        assert k != REFUSED_DRAW, f"the plant accepted {values}"
        assert link.spin_until(lambda: configurations[-1].config_hash != before, 20.0), values
        new_hash = configurations[-1].config_hash
        assert (configurations[-1].controller, configurations[-1].omega0) == (values["controller"], values["omega0"])
        ready = link.spin_until(lambda: domain_for(new_hash) is not None, 90.0)
        status = last_monitor_status(link)
        assert ready, (f"draw {k} {values}: no domain for {new_hash[:12]}; monitor: "
                       f"{status.message if status else None}; log: {monitor.log_path.read_text()[-1500:]}")
        domain = domain_for(new_hash)
        assert domain.interior_certified and domain.area > 0 and domain.boundaries
        # served: a request is judged on this domain (not refused as not ready)
        assert link.spin_until(lambda: ask(link, 0.0, 0.0).domain_id == domain.domain_id, 20.0), values
        assert link.verdicts[-1].reason != ReferenceVerdict.REASON_DOMAIN_NOT_READY
        outcomes.append("served")
    assert monitor.poll() is None
    assert N_DRAWS <= REFUSED_DRAW or outcomes[REFUSED_DRAW] == "refused"
    assert N_DRAWS <= CORNER_DRAW or outcomes[CORNER_DRAW] == "no usable domain", outcomes
    # every other refusal by the disc check is one the monitor could not have served either
    for k, values in enumerate(draws(N_DRAWS)):
        if outcomes[k] == "no usable domain":
            confirm_no_disc(values)
    assert outcomes.count("served") >= 1, outcomes
