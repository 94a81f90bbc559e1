"""The committed sample bags, read with ``rosbags`` only: topics, types, counts, contents, size."""

from __future__ import annotations

import math

import pytest
import yaml

from sample_bag_helpers import BAGS, SAMPLES, read_sample

TYPES = {
    "/cdpr/configuration": "cdpr_stability_msgs/msg/PlantConfiguration",
    "/cdpr/domain": "cdpr_stability_msgs/msg/DomainDescription",
    "/cdpr/margin": "cdpr_stability_msgs/msg/StabilityMargin",
    "/cdpr/pose": "geometry_msgs/msg/PoseStamped",
    "/cdpr/reference": "geometry_msgs/msg/PointStamped",
    "/cdpr/reference_request": "geometry_msgs/msg/PointStamped",
    "/cdpr/state": "cdpr_stability_msgs/msg/PlantState",
    "/cdpr/verdict": "cdpr_stability_msgs/msg/ReferenceVerdict",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
# ReferenceVerdict.REASON_* and BoundaryKind values (msg_defs/msg)
ACCEPTED, OUTSIDE_STABLE_DOMAIN, NOT_FINITE, WRONG_FRAME, STALE_STAMP = 0, 1, 4, 5, 6
FOLD, HOPF = 1, 2
SCENARIO_REASONS = [ACCEPTED, ACCEPTED, OUTSIDE_STABLE_DOMAIN, NOT_FINITE, WRONG_FRAME, STALE_STAMP, ACCEPTED]


@pytest.fixture(scope="module", params=sorted(BAGS))
def sample(request):
    return request.param, read_sample(request.param)


def test_sample_bags_are_small_rosbag2_directories():
    for name in BAGS:
        files = list((SAMPLES / name).iterdir())
        assert {f.suffix for f in files} == {".yaml", ".mcap"}, files
        assert sum(f.stat().st_size for f in files) <= 2 * 1024 * 1024
        info = yaml.safe_load((SAMPLES / name / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
        assert (SAMPLES / "README.md").read_text().count(f"--bag-dir bags/samples/{name}") == 1


def test_topics_types_and_counts(sample):
    name, bag = sample
    assert {c.topic: c.msgtype for c in bag.connections} == TYPES
    counts = bag.counts()
    assert {c.topic: c.msgcount for c in bag.connections} == counts  # metadata agrees with the data
    assert bag.metadata_count == len(bag.messages)
    assert counts["/cdpr/reference_request"] == counts["/cdpr/verdict"] == len(SCENARIO_REASONS)
    assert counts["/cdpr/configuration"] == counts["/cdpr/domain"] == 1  # latched, recorded once
    assert counts["/cdpr/reference"] == 1 + SCENARIO_REASONS.count(ACCEPTED)  # initial + each accepted
    assert counts["/cdpr/state"] > 100 and abs(counts["/cdpr/state"] - counts["/cdpr/pose"]) <= 1  # 20 Hz, ~8 s
    assert counts["/cdpr/margin"] > 50 and counts["/diagnostics"] > 50
    times = [m.log_time_ns for m in bag.messages]
    assert times == sorted(times)


def test_contents_deserialize_to_the_recorded_run(sample):
    name, bag = sample
    controller, omega0 = BAGS[name]
    config = bag.on("/cdpr/configuration")[0].msg
    domain = bag.on("/cdpr/domain")[0].msg
    assert (config.controller, config.omega0, config.rate_hz) == (controller, omega0, 20.0)
    assert (domain.controller, domain.omega0) == (controller, omega0)
    assert len(domain.domain_id) == 64 and domain.interior_certified and domain.boundaries
    assert all(len(b.vertices) == len(b.kinds) > 100 for b in domain.boundaries)

    requests = [m.msg for m in bag.on("/cdpr/reference_request")]
    verdicts = [m.msg for m in bag.on("/cdpr/verdict")]
    assert [v.reason for v in verdicts] == SCENARIO_REASONS
    assert [v.request.header.frame_id for v in verdicts] == [r.header.frame_id for r in requests]
    assert [r.header.frame_id for r in requests].count("world") == 1
    assert math.isnan(requests[3].point.x)
    assert all(v.domain_id == domain.domain_id for v in verdicts)
    inside, near, outside = verdicts[:3]
    assert inside.accepted and inside.margin > 0.05
    assert near.accepted and 0.01 <= near.margin < 0.04  # near the boundary, above the safety margin
    assert not outside.accepted and outside.margin < 0.0
    assert outside.boundary_kind.value == (HOPF if controller == "pid" else FOLD)
    assert (outside.reference_in_force.x, outside.reference_in_force.y) == (0.10, 0.0)

    states = [m.msg for m in bag.on("/cdpr/state")]
    assert all(s.controller == controller and s.omega0 == omega0 and s.status == 0 for s in states)
    assert max(s.position.x for s in states) > 0.05  # the plant followed the accepted requests
    assert all(len(s.cable_tensions) == 3 for s in states)
    margins = [m.msg for m in bag.on("/cdpr/margin")]
    assert {m.domain_id for m in margins if m.domain_id} == {domain.domain_id}
    diagnostics = [m.msg for m in bag.on("/diagnostics")]
    assert all(d.status[0].name == "cdpr_stability: monitor" for d in diagnostics)
