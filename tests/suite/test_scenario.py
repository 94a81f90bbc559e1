"""Scenario parsing and sampling (pure, no ROS)."""

from __future__ import annotations

import math

import pytest

from cdpr_stability.cli.launcher import find_config
from cdpr_stability.suite.scenario import ScenarioError, load_scenario, loads_scenario, parse_scenario


def points(scenario):
    return [(round(s.t, 9), round(s.x, 9), round(s.y, 9)) for s in scenario.samples]


def test_step_is_sampled_at_rate_during_its_hold():
    scenario = parse_scenario({"rate_hz": 2, "segments": [{"step": {"to": [0.05, -0.01], "hold": 2}}]})
    assert points(scenario) == [(0.0, 0.05, -0.01), (0.5, 0.05, -0.01), (1.0, 0.05, -0.01), (1.5, 0.05, -0.01)]
    assert scenario.duration == 2.0
    assert all(s.frame == "cdpr_base" and not s.stale for s in scenario.samples)


def test_step_without_hold_is_one_request_and_hold_publishes_nothing():
    scenario = parse_scenario({"segments": [{"hold": {"duration": 3}}, {"step": {"to": [0.1, 0]}},
                                            {"hold": {"duration": 2}}]})
    assert points(scenario) == [(3.0, 0.1, 0.0)]
    assert scenario.duration == 5.0
    assert [s.kind for s in scenario.segments] == ["hold", "step", "hold"]


def test_ramp_interpolates_and_ends_on_its_target():
    scenario = parse_scenario({"rate_hz": 1, "segments": [
        {"step": {"to": [0.0, 0.0]}},
        {"ramp": {"from": [0.0, 0.0], "to": [0.1, 0.2], "duration": 4}}]})
    assert points(scenario)[1:] == [(0.0, 0.0, 0.0), (1.0, 0.025, 0.05), (2.0, 0.05, 0.1), (3.0, 0.075, 0.15),
                                    (4.0, 0.1, 0.2)]


def test_ramp_starts_from_the_last_good_point_by_default():
    scenario = parse_scenario({"rate_hz": 1, "segments": [
        {"step": {"to": [0.05, 0.0]}}, {"step": {"to": [0.3, 0.0], "frame": "world"}},
        {"ramp": {"to": [0.05, 0.1], "duration": 2}}]})
    assert points(scenario)[2:] == [(0.0, 0.05, 0.0), (1.0, 0.05, 0.05), (2.0, 0.05, 0.1)]


def test_circle_samples_lie_on_the_circle_at_the_right_phase():
    scenario = parse_scenario({"rate_hz": 4, "segments": [
        {"circle": {"center": [0.01, -0.02], "radius": 0.06, "period": 2, "duration": 2, "phase_deg": 90}}]})
    assert len(scenario.samples) == 8
    for sample in scenario.samples:
        angle = math.pi / 2 + 2 * math.pi * sample.t / 2
        assert sample.x == pytest.approx(0.01 + 0.06 * math.cos(angle))
        assert sample.y == pytest.approx(-0.02 + 0.06 * math.sin(angle))
        assert math.hypot(sample.x - 0.01, sample.y + 0.02) == pytest.approx(0.06)
    assert (scenario.samples[0].x, scenario.samples[0].y) == pytest.approx((0.01, 0.04))


def test_bad_requests_nan_wrong_frame_and_stale():
    scenario = loads_scenario("""
segments:
  - step: {to: [.nan, 0.0]}
  - step: {to: ["inf", 0.0]}
  - step: {to: [0.05, 0.0], frame: world}
  - step: {to: [0.05, 0.0], stale: true, label: old}
""")
    nan, inf, world, stale = scenario.samples
    assert math.isnan(nan.x) and math.isinf(inf.x)
    assert world.frame == "world" and not world.stale
    assert stale.stale and stale.frame == "cdpr_base" and stale.label == "old"
    assert [s.t for s in scenario.samples] == [0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("text, message", [
    ("segments: []", "non-empty list"),
    ("- step: {to: [0, 0]}", "expected a mapping"),
    ("segments:\n  - jump: {to: [0, 0]}", "segment 1: unknown segment type 'jump'"),
    ("segments:\n  - hold: {duration: 1}\n  - step: {}", "segment 2 (step): missing ['to']"),
    ("segments:\n  - step: {to: [0, 0], speed: 3}", "unknown keys ['speed']"),
    ("segments:\n  - step: {to: [0, 0, 0]}", "expected a point [x, y]"),
    ("segments:\n  - step: {to: [a, 0]}", "to[0]: expected a number"),
    ("segments:\n  - ramp: {to: [.nan, 0], duration: 1}", "must be finite"),
    ("segments:\n  - hold: {duration: -1}", "finite number >= 0"),
    ("segments:\n  - circle: {radius: 0, period: 1, duration: 1}", "radius: must be a finite number > 0"),
    ("rate_hz: 0\nsegments:\n  - hold: {duration: 1}", "rate_hz: must be a finite number > 0"),
    ("segments:\n  - step: {to: [0, 0], stale: maybe}", "stale must be true or false"),
    ("segmentz: []", "unknown top-level keys ['segmentz']"),
    ("segments: [step: {to: [0, 0]}", "invalid YAML"),
    ("segments:\n  - {step: {to: [0, 0]}, hold: {duration: 1}}", "single-key mapping"),
])
def test_malformed_scenarios_raise_a_clear_error(text, message):
    with pytest.raises(ScenarioError) as error:
        loads_scenario(text, source="bad.yaml")
    assert message in str(error.value)
    assert str(error.value).startswith("bad.yaml")


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario"):
        load_scenario(tmp_path / "missing.yaml")


def test_shipped_demo_scenario_has_inside_outside_and_bad_requests():
    scenario = load_scenario(find_config("demo_scenario.yaml"))
    radii = [math.hypot(s.x, s.y) for s in scenario.samples if s.frame == "cdpr_base" and not s.stale
             and math.isfinite(s.x)]
    assert min(r for r in radii if r > 0) <= 0.06 and max(radii) >= 0.2
    assert any(math.isnan(s.x) for s in scenario.samples)
    assert any(s.frame == "world" for s in scenario.samples)
    assert any(s.stale for s in scenario.samples)
    assert any(s.kind == "circle" for s in scenario.samples)
    assert 60 <= scenario.duration <= 200
