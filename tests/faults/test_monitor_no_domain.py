"""Issue 18 over DDS (real plant and monitor processes): a monitor with no domain to serve refuses every
reference with the reason, says it once in its log and in its ERROR diagnostics, and keeps running:

* a domain whose interior certification fails for real (``certify_min_decay_rate`` above the interior's
  slowest decay) is neither served nor published;
* no usable domain: the centre not above ``min_tension`` (5 N against the 1 N pretension C_moy / R), and a
  floor 50 µN below it (the tension-limited domain, a triangle of inradius 50 µm, is below the 0.1 mm disc);
  the plant itself refuses PID ω0 = 0.01 rad/s (a 45 µm domain) and the monitor goes on serving;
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


def expect_no_domain(link: Link, monitor, why: str, published: tuple[str, ...] = ()) -> DiagnosticStatus:
    """The ERROR diagnostics say ``why``, every request is refused with it, one ERROR log line says it, and
    nothing beyond ``published`` (domain ids) came out on ``domain``; returns the diagnostics status."""
    status = wait_for_status(link, DiagnosticStatus.ERROR, why)
    assert_all_refused(link, why)
    link.spin_until(lambda: False, 1.0)
    assert [d.domain_id for d in link.domains] == list(published)
    assert log_count(monitor, why) == 1, monitor.log_path.read_text()[-2000:]
    return status


def expect_served(link: Link, monitor, test_node, node: str, name: str, value: float):
    """Setting ``node``'s parameter ``name`` to ``value`` gives a new domain, certified, published and serving:
    (0.02, 0) accepted on it and OK diagnostics; returns the DomainDescription."""
    count = len(link.domains)
    assert set_parameter(test_node, node, name, value).successful
    assert link.spin_until(lambda: len(link.domains) > count, 60.0), monitor.log_path.read_text()[-2000:]
    domain = link.domains[-1]
    assert domain.interior_certified
    verdict = ask(link, 0.02, 0.0)
    assert verdict.accepted and verdict.domain_id == domain.domain_id, verdict.reason_text
    wait_for_status(link, DiagnosticStatus.OK, "margin")
    return domain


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
    status = expect_no_domain(link, monitor, "is not certified")   # not published: the plant never indexes it
    assert "decay no faster than certify_min_decay_rate 0.01 1/s" in status.message
    assert log_count(monitor, "refusing every reference") == 1
    # asymptotic stability only (the default): the same configuration is served, certified
    expect_served(link, monitor, test_node, "/cdpr/monitor", "certify_min_decay_rate", 0.0)
    assert monitor.poll() is None


@pytest.mark.timeout(150)
def test_no_usable_domain_is_said_once_and_every_reference_refused_with_it(ros_processes, test_node, tmp_path):
    monitor, link = start(ros_processes, test_node, tmp_path, "min_tension:=5.0")
    # C_moy / R = 0.05 N m / 0.05 m = 1 N per cable at the centre: 5 N is infeasible there
    why = "no usable domain: at the centre T1 = 1, T2 = 1, T3 = 1 N, not above min_tension 5 N"
    assert "PID ω0=0.5" in expect_no_domain(link, monitor, why).message

    # a feasible floor: a domain is served
    served = expect_served(link, monitor, test_node, "/cdpr/monitor", "min_tension", 0.0)

    # the plant refuses to be retuned to PID ω0 = 0.01 rad/s (a domain 45 µm across, below the disc of its
    # check): the monitor keeps serving its domain
    result = set_parameter(test_node, "/cdpr/plant", "omega0", 0.01)
    assert not result.successful, "the plant accepted omega0 0.01"
    assert "no usable domain near the centre: unstable at 0.045" in result.reason, result.reason
    verdict = ask(link, 0.02, 0.0)
    assert verdict.accepted and verdict.domain_id == served.domain_id, verdict.reason_text

    # a floor 50 µN below the centre's 1 N: every cable above it only within 50 µm of the centre (the
    # tensions change by 1 N/m there): the computed domain's inradius is below the 0.1 mm disc
    assert set_parameter(test_node, "/cdpr/monitor", "min_tension", 0.99995).successful
    status = expect_no_domain(link, monitor, "no usable domain: the domain's inradius about the centre 0.05 mm",
                              (served.domain_id,))
    assert "is below the disc of 0.1 mm" in status.message and "PID ω0=0.5" in status.message
    assert monitor.poll() is None


@pytest.mark.timeout(150)
def test_a_computation_past_its_time_budget_is_an_error_the_monitor_survives(ros_processes, test_node, tmp_path):
    monitor, link = start(ros_processes, test_node, tmp_path, "domain_time_budget_s:=0.001")
    why = "domain computation failed: DomainTimeBudgetExceeded: domain computation stopped before"
    assert "more than its time budget of 0.001 s" in expect_no_domain(link, monitor, why).message
    assert not list((tmp_path / "cache").glob("*.npz"))        # nothing stored
    # the descriptor's range: a budget of 0 is refused by rclpy, the failed state stays
    assert not set_parameter(test_node, "/cdpr/monitor", "domain_time_budget_s", 0.0).successful
    # a valid budget: the failed computation is tried again and served
    first = expect_served(link, monitor, test_node, "/cdpr/monitor", "domain_time_budget_s", 60.0)
    # and the next configuration gets its domain within the budget
    assert expect_served(link, monitor, test_node, "/cdpr/plant", "omega0", 0.6).config_hash != first.config_hash
    assert monitor.poll() is None
