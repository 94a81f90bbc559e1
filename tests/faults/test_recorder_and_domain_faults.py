"""Recorder SIGKILL mid-run with the real nodes; a continuation that cannot converge (typed error, ERROR)."""

from __future__ import annotations

import hashlib
import signal
import time

import pytest
from cdpr_stability_msgs.msg import ReferenceVerdict
from diagnostic_msgs.msg import DiagnosticStatus
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from fault_helpers import PLANT_ARGS, ROOT, Link, node_command, set_parameter

FLUSH_S = 0.2


def read_bag(path):
    typestore = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        return [(c.topic, t, typestore.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages()]


def digest(folder) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.mark.timeout(90)
def test_recorder_sigkill_mid_run_keeps_a_readable_bag_and_a_restart_starts_a_new_one(
        ros_processes, test_node, tmp_path):
    bags = tmp_path / "bags"
    recorder = ros_processes.start(node_command("recorder", f"output_dir:={bags}", "bag_name:=first",
                                                f"flush_period_s:={FLUSH_S}", "discovery_period_s:=0.2"),
                                   "recorder", cwd=ROOT)
    ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}", "max_reference_age_s:=5.0"),
                        "monitor", cwd=ROOT)
    link = Link(test_node)
    assert link.spin_until(lambda: link.domains and link.requests.get_subscription_count() >= 2, 60.0)
    assert link.spin_until(lambda: "recording /cdpr/verdict" in recorder.log_path.read_text(), 10.0)
    link.spin_until(lambda: False, 1.0)
    for i in range(20):
        assert link.request(link.message(0.001 * i, 0.0)).accepted
        link.spin_until(lambda: False, 0.1)
    recorder.send_signal(signal.SIGKILL)
    killed_ns = time.time_ns()
    assert recorder.wait(timeout=10) == -signal.SIGKILL

    first = bags / "first"
    messages = read_bag(first)
    topics = {topic for topic, _, _ in messages}
    assert {"/cdpr/state", "/cdpr/verdict", "/cdpr/reference_request", "/cdpr/domain", "/cdpr/configuration"} <= topics
    recorded_states = {(m.header.stamp.sec, m.header.stamp.nanosec) for t, _, m in messages if t == "/cdpr/state"}
    recorded_requests = [m.point.x for t, _, m in messages if t == "/cdpr/reference_request"]
    first_state = min(recorded_states)
    older = [s for s in link.states if (s.header.stamp.sec, s.header.stamp.nanosec) >= first_state
             and s.header.stamp.sec * 10**9 + s.header.stamp.nanosec < killed_ns - int((FLUSH_S + 0.3) * 1e9)]
    assert len(older) > 20
    missing = [s.header.stamp for s in older if (s.header.stamp.sec, s.header.stamp.nanosec) not in recorded_states]
    assert not missing, f"{len(missing)} of {len(older)} states older than the flush period are not in the bag"
    assert recorded_requests[:19] == [0.001 * i for i in range(19)]  # the last may be within the flush period
    before = digest(first)

    restarted = ros_processes.start(node_command("recorder", f"output_dir:={bags}", "flush_period_s:=0.2",
                                                 "discovery_period_s:=0.2"), "recorder_restarted", cwd=ROOT)
    assert link.spin_until(lambda: "recording /cdpr/state" in restarted.log_path.read_text(), 20.0)
    link.spin_until(lambda: False, 3.0)  # matching can lag the log line on a loaded machine
    restarted.send_signal(signal.SIGINT)
    assert restarted.wait(timeout=15) == 0, restarted.log_path.read_text()
    new = [p for p in bags.iterdir() if p.name != "first"]
    assert len(new) == 1 and new[0].name.startswith("rosbag2_"), new
    assert any(topic == "/cdpr/state" for topic, _, _ in read_bag(new[0]))
    assert digest(first) == before  # the killed bag was not touched


@pytest.mark.timeout(90)
def test_a_domain_whose_curve_cannot_be_traced_comes_from_rays_in_bounded_time_and_is_served(
        ros_processes, test_node, tmp_path):
    """C_moy = 10 N m: the Hopf curve cannot be traced (the domain is ~0.6 mm across); the domain comes
    from rays, certified, in bounded time, and the monitor serves it instead of going blind (issue 18)."""
    from cdpr_stability.domain import load_or_compute
    from cdpr_stability.model import CDPRParams, ControllerKind

    started = time.monotonic()
    domain = load_or_compute(CDPRParams(c_moy=10.0), ControllerKind.PID, 0.5, cache_dir=tmp_path / "direct")
    assert time.monotonic() - started < 20.0
    assert domain.info["boundary_curve"] == "rays" and domain.info["rays_because"]
    assert domain.certification.certified and 0 < domain.area < 1e-5
    assert len(list((tmp_path / "direct").glob("*.npz"))) == 1

    ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}",
                                               "max_reference_age_s:=5.0"), "monitor", cwd=ROOT)
    link = Link(test_node)
    assert link.spin_until(lambda: link.domains and link.requests.get_subscription_count(), 60.0)
    first = link.domains[-1]
    assert link.request(link.message(0.02, 0.0)).accepted
    assert set_parameter(test_node, "/cdpr/plant", "mean_torque", 10.0).successful
    changed = time.monotonic()
    assert link.spin_until(lambda: link.domains[-1].config_hash != first.config_hash, 30.0), \
        monitor.log_path.read_text()[-2000:]
    assert time.monotonic() - changed < 30.0 and 0 < link.domains[-1].area < 1e-5
    # served, not blind: each refusal says why from the new domain (0.02 m is far outside it; the centre is
    # inside but closer to the boundary than the 0.01 m safety margin)
    assert link.spin_until(lambda: link.request(link.message(0.02, 0.0)).domain_id == link.domains[-1].domain_id, 10.0)
    outside = link.request(link.message(0.02, 0.0))
    assert not outside.accepted and outside.reason == ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN
    centre = link.request(link.message(0.0, 0.0))   # within 0.6 mm of the boundary: never accepted
    assert not centre.accepted and centre.domain_id == link.domains[-1].domain_id
    assert centre.reason in (ReferenceVerdict.REASON_BELOW_SAFETY_MARGIN, ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN)
    assert monitor.poll() is None
