"""Issue 18, plant/monitor agreement over DDS (real plant and monitor processes): seeded random plant
parameters set at run time (one atomic ``set_parameters_atomically`` per draw, as ``ros2 param set`` would
per parameter) always end with a domain ready for the plant's new configuration hash, served to requests,
or with the plant refusing the change with its reason (configuration and domain kept); never with a monitor
without a domain.

Draws: both controllers, ω0 log-uniform in [0.05, 20] rad/s, m log-uniform in [0.1, 10] kg, b in [0, 2]
N s/m, ξ in [0.3, 1.2], C_moy log-uniform in [0.01, 1] N m (all inside the plant's declared ranges), and
one change the plant refuses (C_moy = 0: no pretension).  6 draws (< 2 min on 2 cores);
``CDPR_AGREEMENT_DRAWS=N`` for more."""

from __future__ import annotations

import os

import numpy as np
import pytest
from cdpr_stability_msgs.msg import PlantConfiguration, ReferenceVerdict
from rcl_interfaces.msg import Parameter
from rcl_interfaces.srv import SetParametersAtomically

from cdpr_stability.nodes.topics import LATCHED
from ros_helpers import ROOT, node_command, parameter_value

N_DRAWS = int(os.environ.get("CDPR_AGREEMENT_DRAWS", "6"))
#: the draw that is replaced by a change the plant must refuse (mean_torque 0 is outside (0, 10] N m)
REFUSED_DRAW = 2


def draws(n: int, seed: int = 1818) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({"controller": "pid" if rng.random() < 0.5 else "pd",
                    "omega0": round(float(np.exp(rng.uniform(np.log(0.05), np.log(20.0)))), 4),
                    "mass": round(float(np.exp(rng.uniform(np.log(0.1), np.log(10.0)))), 4),
                    "friction": round(float(rng.uniform(0.0, 2.0)), 4),
                    "damping_ratio": round(float(rng.uniform(0.3, 1.2)), 4),
                    "mean_torque": round(float(np.exp(rng.uniform(np.log(0.01), np.log(1.0)))), 4)})
    if n > REFUSED_DRAW:
        out[REFUSED_DRAW] = dict(out[REFUSED_DRAW], mean_torque=0.0)
    return out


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
            assert k == REFUSED_DRAW and "mean_torque" in result.reason, (values, result.reason)
            link.spin_until(lambda: False, 1.0)
            assert configurations[-1].config_hash == before and served_before is not None
            verdict = ask(link, 0.0, 0.0)
            assert verdict.domain_id == served_before.domain_id, verdict.reason_text
            outcomes.append("refused")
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
    assert outcomes.count("served") >= N_DRAWS - 1 and (N_DRAWS <= REFUSED_DRAW or "refused" in outcomes)
