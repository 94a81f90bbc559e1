"""QoS profile serialisation (rosbag2 metadata v9 names) and the playback choice."""

from __future__ import annotations

import pytest
from rosbags.rosbag2.metadata import parse_qos

from cdpr_stability.bag.qos import dump_qos_profiles, parse_qos_profiles, playback_qos_profile, qos_profile


def test_profile_uses_rosbag2_v9_names_and_accepts_rmw_integers():
    a = qos_profile(history=1, depth=5, reliability=2, durability=1, liveliness=3, deadline_ns=1_500_000_000)
    assert a["history"] == "keep_last" and a["reliability"] == "best_effort"
    assert a["durability"] == "transient_local" and a["liveliness"] == "manual_by_topic"
    assert a["deadline"] == {"sec": 1, "nsec": 500_000_000}
    assert a == qos_profile(history="KEEP_LAST", depth=5, reliability="best_effort", durability="transient_local",
                            liveliness="manual_by_topic", deadline_ns=1_500_000_000)


def test_yaml_string_round_trip_and_rosbags_agrees():
    profiles = [qos_profile(), qos_profile(durability="transient_local", depth=1)]
    text = dump_qos_profiles(profiles)
    assert parse_qos_profiles(text) == profiles
    parsed = parse_qos(text)  # the independent parser
    assert [p.durability.name for p in parsed] == ["VOLATILE", "TRANSIENT_LOCAL"]
    assert [p.depth for p in parsed] == [10, 1]
    assert dump_qos_profiles([]) == "" and parse_qos_profiles("") == []
    with pytest.raises(ValueError):
        parse_qos_profiles([{"history": "keep_last"}])


def test_playback_profile_follows_rosbag2():
    latched = qos_profile(history="unknown", depth=0, durability="transient_local")
    out = playback_qos_profile([latched, latched])
    assert out["durability"] == "transient_local" and out["history"] == "keep_last" and out["depth"] == 10
    mixed = playback_qos_profile([latched, qos_profile()])
    assert mixed == qos_profile()
    assert playback_qos_profile(None) == qos_profile()
