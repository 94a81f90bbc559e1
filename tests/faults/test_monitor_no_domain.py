"""Issue 18 over DDS (real plant and monitor processes): a monitor with no domain to serve refuses every
reference with the reason, says it once in its log and in its ERROR diagnostics, and keeps running:

* a domain whose interior certification fails for real (``certify_min_decay_rate`` above the interior's
  slowest decay) is neither served nor published;
* no usable domain: the centre not above ``min_tension`` (5 N against the 1 N pretension C_moy / R), and a
  plant retuned to PID ω0 = 0.01 rad/s (a 45 µm domain, below the minimum disc);
* a computation past ``domain_time_budget_s``: the "domain computation failed" ERROR path; a valid budget
  retries it, a configuration change gives the next domain."""

from __future__ import annotations

import time

import pytest
from cdpr_stability_msgs.msg import ReferenceVerdict
from diagnostic_msgs.msg import DiagnosticStatus

from fault_helpers import PLANT_ARGS, ROOT, Link, node_command, set_parameter

NOT_READY = ReferenceVerdict.REASON_DOMAIN_NOT_READY


def ask(link: Link, x: float, y: float, timeout: float = 20.0) -> ReferenceVerdict:
    """The verdict on (x, y), the request resent every 0.5 s until one arrives (a request published before
    the monitor's reader, or a verdict before ours, matched is lost: volatile topics)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        count = len(link.verdicts)
        link.requests.publish(link.message(x, y))
        if link.spin_until(lambda: len(link.verdicts) > count, 0.5):
            return link.verdicts[-1]
    raise AssertionError(f"no verdict on ({x}, {y}) in {timeout} s")


def last_monitor_status(link: Link) -> DiagnosticStatus | None:
    statuses = [s for array in link.diagnostics for s in array.status if s.name == "cdpr_stability: monitor"]
    return statuses[-1] if statuses else None


def wait_for_status(link: Link, level: int, text: str, timeout: float = 60.0) -> DiagnosticStatus:
    def seen() -> bool:
        status = last_monitor_status(link)
        return status is not None and status.level == level and text in status.message
    assert link.spin_until(seen, timeout), last_monitor_status(link)
    return last_monitor_status(link)


def log_count(process, text: str) -> int:
    """ERROR lines of the process's log containing ``text`` (the rate-limited rejection lines quote it too)."""
    return sum(text in line for line in process.log_path.read_text().splitlines() if line.startswith("[ERROR]"))


def assert_all_refused(link: Link, why: str) -> None:
    """Inside, at the centre and far away: every request refused as DOMAIN_NOT_READY with the reason's text."""
    for x, y in ((0.02, 0.0), (0.0, 0.0), (0.0, -0.05), (0.5, 0.5)):
        verdict = ask(link, x, y)
        assert not verdict.accepted and verdict.reason == NOT_READY, verdict.reason_text
        assert verdict.reason_text.startswith("refused: ") and why in verdict.reason_text, verdict.reason_text
        assert verdict.domain_id == ""


def start(ros_processes, test_node, tmp_path, *monitor_args: str):
    ros_processes.start(node_command("plant", *PLANT_ARGS), "plant", cwd=ROOT)
    monitor = ros_processes.start(node_command("monitor", f"cache_dir:={tmp_path / 'cache'}", "max_reference_age_s:=5.0",
                                               *monitor_args), "monitor", cwd=ROOT)
    link = Link(test_node)
    assert link.spin_until(lambda: link.requests.get_subscription_count() and link.states, 60.0)
    return monitor, link


@pytest.mark.timeout(120)
def test_an_uncertified_domain_is_neither_served_nor_published(ros_processes, test_node, tmp_path):
    # the paper's PID domain: its interior's slowest decay is ~8e-4 1/s (just inside the Hopf boundary)
    monitor, link = start(ros_processes, test_node, tmp_path, "certify_min_decay_rate:=0.01")
    status = wait_for_status(link, DiagnosticStatus.ERROR, "is not certified")
    assert "decay no faster than certify_min_decay_rate 0.01 1/s" in status.message
    assert_all_refused(link, "is not certified")
    link.spin_until(lambda: False, 1.0)
    assert not link.domains                                    # not published: the plant never indexes it
    assert log_count(monitor, "is not certified") == 1         # one line, not one per request
    assert log_count(monitor, "refusing every reference") == 1
    # asymptotic stability only (the default): the same configuration is served, certified
    assert set_parameter(test_node, "/cdpr/monitor", "certify_min_decay_rate", 0.0).successful
    assert link.spin_until(lambda: link.domains, 60.0), monitor.log_path.read_text()[-2000:]
    assert link.domains[-1].interior_certified
    accepted = ask(link, 0.02, 0.0)
    assert accepted.accepted and accepted.domain_id == link.domains[-1].domain_id, accepted.reason_text
    assert monitor.poll() is None


@pytest.mark.timeout(150)
def test_no_usable_domain_is_said_once_and_every_reference_refused_with_it(ros_processes, test_node, tmp_path):
    monitor, link = start(ros_processes, test_node, tmp_path, "min_tension:=5.0")
    # C_moy / R = 0.05 N m / 0.05 m = 1 N per cable at the centre: 5 N is infeasible there
    why = "no usable domain: at the centre T1 = 1, T2 = 1, T3 = 1 N, not above min_tension 5 N"
    status = wait_for_status(link, DiagnosticStatus.ERROR, why)
    assert "PID ω0=0.5" in status.message
    assert_all_refused(link, why)
    link.spin_until(lambda: False, 1.0)
    assert not link.domains and log_count(monitor, why) == 1

    # a feasible floor: a domain is served
    assert set_parameter(test_node, "/cdpr/monitor", "min_tension", 0.0).successful
    assert link.spin_until(lambda: link.domains, 60.0), monitor.log_path.read_text()[-2000:]
    served = link.domains[-1]
    assert ask(link, 0.02, 0.0).accepted
    wait_for_status(link, DiagnosticStatus.OK, "margin")

    # the plant retuned to PID ω0 = 0.01 rad/s (accepted by the plant): a domain 45 µm across
    assert set_parameter(test_node, "/cdpr/plant", "omega0", 0.01).successful
    status = wait_for_status(link, DiagnosticStatus.ERROR, "no usable domain: the domain's area")
    assert "PID ω0=0.01" in status.message
    assert_all_refused(link, "no usable domain: the domain's area")
    assert [d.domain_id for d in link.domains] == [served.domain_id]    # nothing new published
    assert log_count(monitor, "no usable domain: the domain's area") == 1
    assert monitor.poll() is None


@pytest.mark.timeout(150)
def test_a_computation_past_its_time_budget_is_an_error_the_monitor_survives(ros_processes, test_node, tmp_path):
    monitor, link = start(ros_processes, test_node, tmp_path, "domain_time_budget_s:=0.001")
    why = "domain computation failed: DomainTimeBudgetExceeded: domain computation stopped before"
    status = wait_for_status(link, DiagnosticStatus.ERROR, why)
    assert "more than its time budget of 0.001 s" in status.message
    assert_all_refused(link, why)
    assert log_count(monitor, why) == 1 and not link.domains
    assert not list((tmp_path / "cache").glob("*.npz"))        # nothing stored
    # the descriptor's range: a budget of 0 is refused by rclpy, the failed state stays
    assert not set_parameter(test_node, "/cdpr/monitor", "domain_time_budget_s", 0.0).successful
    # a valid budget: the failed computation is tried again and served
    assert set_parameter(test_node, "/cdpr/monitor", "domain_time_budget_s", 60.0).successful
    assert link.spin_until(lambda: link.domains, 60.0), monitor.log_path.read_text()[-2000:]
    first = link.domains[-1]
    assert ask(link, 0.02, 0.0).accepted
    # and the next configuration gets its domain within the budget
    assert set_parameter(test_node, "/cdpr/plant", "omega0", 0.6).successful
    assert link.spin_until(lambda: link.domains[-1].config_hash != first.config_hash, 60.0), \
        monitor.log_path.read_text()[-2000:]
    verdict = ask(link, 0.02, 0.0)
    assert verdict.domain_id == link.domains[-1].domain_id and verdict.accepted, verdict.reason_text
    wait_for_status(link, DiagnosticStatus.OK, "margin")
    assert monitor.poll() is None
