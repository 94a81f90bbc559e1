"""Fuzzed requests and parameters on a live plant + monitor: nothing crashes, everything bad is refused."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import ReferenceVerdict

from fault_helpers import PLANT_ARGS, ROOT, Link, node_command, set_parameter

BAD_REQUESTS = [  # (x, y, frame, stamp or None = now)
    (math.nan, 0.0, "cdpr_base", None),
    (0.0, math.nan, "cdpr_base", None),
    (math.inf, 0.0, "cdpr_base", None),
    (0.0, -math.inf, "cdpr_base", None),
    (1e308, 1e308, "cdpr_base", None),
    (-1e308, 0.0, "cdpr_base", None),
    (5e-324, 1e308, "cdpr_base", None),
    (0.01, 0.0, "", None),
    (0.01, 0.0, " cdpr_base", None),
    (0.01, 0.0, "cdpr_base", Time(sec=-5, nanosec=0)),
    (0.01, 0.0, "cdpr_base", Time(sec=-2**31, nanosec=999_999_999)),
    (0.01, 0.0, "cdpr_base", Time(sec=2**31 - 1, nanosec=999_999_999)),
    (0.01, 0.0, "cdpr_base", Time(sec=0, nanosec=0)),
]
BAD_PARAMETERS = {
    "/cdpr/monitor": [("safety_margin", "wide"), ("safety_margin", [0.1, 0.2]), ("safety_margin", math.nan),
                      ("safety_margin", math.inf), ("safety_margin", -1e308), ("clamp", 1.0), ("clamp", "yes"),
                      ("max_reference_age_s", -math.inf), ("min_tension", 1e308), ("min_tension", True),
                      ("stale_timeout_s", [1.0]), ("cache_dir", "/tmp/elsewhere"), ("frame_id", 3.0)],
    "/cdpr/plant": [("omega0", "fast"), ("omega0", math.nan), ("omega0", -math.inf), ("omega0", 1e308),
                    ("mass", 0.0), ("mass", [1.0, 2.0]), ("unilateral_cables", 1.0), ("controller", "pidd"),
                    ("controller", 1.0), ("damping_ratio", math.inf), ("winders", [0.0] * 6), ("rate_hz", 5.0),
                    ("mean_torque", math.nan)],
}


@pytest.mark.timeout(90)
def test_fuzzed_requests_and_parameters_are_refused_and_nothing_crashes(ros_processes, test_node, tmp_path):
    plant = ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path}", "max_reference_age_s:=2.0"),
                                  "monitor", cwd=ROOT)
    link = Link(test_node)
    assert link.spin_until(lambda: link.domains and link.states and link.requests.get_subscription_count(), 60.0)
    assert link.request(link.message(0.02, 0.01)).accepted

    for x, y, frame, stamp in BAD_REQUESTS:
        verdict = link.request(link.message(x, y, frame, stamp=stamp))
        case = (x, y, frame, stamp)
        assert not verdict.accepted and verdict.reason != ReferenceVerdict.REASON_ACCEPTED, case
        assert verdict.reason_text, case
        assert (verdict.reference_in_force.x, verdict.reference_in_force.y) == (0.02, 0.01), case
        assert monitor.poll() is None, (case, monitor.log_path.read_text()[-2000:])
        if max(abs(x), abs(y)) >= 1e308 and math.isfinite(x) and math.isfinite(y):
            assert verdict.reason == ReferenceVerdict.REASON_OUTSIDE_WORKSPACE, case
        if stamp is not None and stamp.sec < 0:
            assert verdict.reason == ReferenceVerdict.REASON_STALE_STAMP, case

    for node_name, cases in BAD_PARAMETERS.items():
        for name, value in cases:
            result = set_parameter(test_node, node_name, name, value)
            assert not result.successful, (node_name, name, value)
            assert result.reason, (node_name, name, value)

    # both still alive, still publishing, and still working as before
    assert plant.poll() is None and monitor.poll() is None
    states, diagnostics = len(link.states), len(link.diagnostics)
    assert link.spin_until(lambda: len(link.states) > states + 5 and len(link.diagnostics) > diagnostics, 5.0)
    state = link.states[-1]
    assert (state.controller, state.omega0, state.status) == ("pid", 0.5, 0)
    assert all(math.isfinite(v) for v in (state.position.x, state.position.y))
    assert link.request(link.message(0.03, 0.0)).accepted
    verdict = link.request(link.message(0.3, 0.0))
    assert verdict.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN
