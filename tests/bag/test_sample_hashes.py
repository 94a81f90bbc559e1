"""The two configuration hashes keep their values: the committed sample bags carry them.

A plant's ``PlantConfiguration.config_hash`` is :func:`configuration_hash` of what it runs, and the monitor's
``DomainDescription.domain_id`` is :func:`domain_hash` of the domain's inputs (also the name of its cache file);
both are recomputed here from the recorded configuration and compared with the recorded values."""

from __future__ import annotations

from pathlib import Path

import pytest
from cdpr_stability_msgs.msg import DomainDescription, PlantConfiguration
from rclpy.serialization import deserialize_message

import cdpr_stability
from cdpr_stability.bag import BagReader
from cdpr_stability.domain import DEFAULT_SETTINGS, canonical_inputs, domain_hash
from cdpr_stability.nodes.conversions import configuration_hash, params_from_configuration

SAMPLES = Path(__file__).resolve().parents[2] / "bags" / "samples"


def first(bag: BagReader, topic: str, msg_type):
    for message in bag.messages([topic]):
        return deserialize_message(message.data, msg_type)
    raise AssertionError(f"no {topic} in {bag}")


@pytest.mark.parametrize("name", ["pid_demo", "pd_demo"])
def test_the_recorded_hashes_are_recomputed_unchanged(name):
    with BagReader(SAMPLES / name) as bag:
        configuration = first(bag, "/cdpr/configuration", PlantConfiguration)
        domain = first(bag, "/cdpr/domain", DomainDescription)
    params, controller, omega0 = params_from_configuration(configuration)
    assert configuration_hash(params, controller.value, omega0) == configuration.config_hash
    assert domain.config_hash == configuration.config_hash
    assert domain.code_version == cdpr_stability.__version__   # part of the inputs hashed below
    min_tension = dict(zip(domain.parameter_names, domain.parameter_values, strict=True))["min_tension"]
    inputs = canonical_inputs(params, controller, omega0, min_tension, DEFAULT_SETTINGS)
    assert domain_hash(inputs) == domain.domain_id
