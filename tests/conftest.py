"""Shared fixtures: every ROS process a test starts runs on loopback, in its own domain."""

from __future__ import annotations

import os
import random

import pytest

from cdpr_stability.rosenv import child_environment, ensure_localhost

ensure_localhost()
# One domain per test session (and per xdist worker) so parallel runs never see each other.
os.environ["ROS_DOMAIN_ID"] = os.environ.get("CDPR_TEST_DOMAIN_ID") or str(random.Random(os.getpid()).randint(1, 100))
os.environ.setdefault("ROS_LOG_DIR", "/tmp/cdpr_stability_test_ros_logs")


@pytest.fixture
def ros_env(tmp_path) -> dict[str, str]:
    """Environment for child ROS processes of one test: LOCALHOST, the session's domain, a temp log dir."""
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir()
    return child_environment(int(os.environ["ROS_DOMAIN_ID"]), str(log_dir))
