"""Shared fixtures: every ROS process a test starts runs on loopback, in its own domain."""

from __future__ import annotations

import os
import random
import sys

import pytest

from cdpr_stability.rosenv import child_environment, ensure_localhost

sys.path.insert(0, os.path.dirname(__file__))
from process_helpers import stop_processes  # noqa: E402

ensure_localhost()
# The venv is the ament prefix (share/ament_index, lib/<pkg>): ros2 run and ament_index look there.
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
# One domain per test session (and per xdist worker) so parallel runs never see each other.
os.environ["ROS_DOMAIN_ID"] = os.environ.get("CDPR_TEST_DOMAIN_ID") or str(random.Random(os.getpid()).randint(1, 100))
os.environ.setdefault("ROS_LOG_DIR", "/tmp/cdpr_stability_test_ros_logs")


@pytest.fixture
def ros_env(tmp_path) -> dict[str, str]:
    """Environment for child ROS processes of one test: LOCALHOST, the session's domain, a temp log dir."""
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir()
    return child_environment(int(os.environ["ROS_DOMAIN_ID"]), str(log_dir))


class RosProcesses:
    """Starts child processes with the loopback ROS environment; stops them all at teardown."""

    def __init__(self, env: dict[str, str], log_dir) -> None:
        self.env = env
        self.log_dir = log_dir
        self.processes: list = []

    def start(self, argv: list[str], name: str, extra_env: dict[str, str] | None = None, **kwargs):
        import subprocess

        env = dict(self.env, **(extra_env or {}))
        out = open(self.log_dir / f"{name}.log", "w")
        proc = subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT, **kwargs)
        proc.log_path = self.log_dir / f"{name}.log"
        self.processes.append(proc)
        return proc

    def stop_all(self) -> None:
        stop_processes(self.processes)


@pytest.fixture
def ros_processes(ros_env, tmp_path):
    """Factory of ROS child processes (separate processes, real DDS on loopback)."""
    procs = RosProcesses(ros_env, tmp_path)
    yield procs
    procs.stop_all()


class SpinningNode:
    """An rclpy node in the test process, with a helper that spins until a condition holds."""

    def __init__(self, name: str) -> None:
        import rclpy

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def call(self, client, request, timeout: float = 10.0, attempt_s: float = 2.0):
        """Call an idempotent service and return its response.

        A call made right after discovery can lose its response: ``service_is_ready`` covers the
        request direction only, and the server's reply writer may not have matched this client's
        reader yet. An unanswered call is therefore repeated every ``attempt_s`` until ``timeout``.
        ``request`` may be a zero-argument callable making the request (a fresh stamp per attempt)."""
        import time

        make = request if callable(request) else (lambda: request)
        deadline = time.monotonic() + timeout
        assert self.spin_until(client.service_is_ready, timeout), f"{client.srv_name} not available"
        while True:
            future = client.call_async(make())
            if self.spin_until(future.done, min(attempt_s, max(0.0, deadline - time.monotonic()))):
                return future.result()
            client.remove_pending_request(future)
            assert time.monotonic() < deadline, f"no response from {client.srv_name} in {timeout} s"

    def spin_until(self, condition, timeout: float) -> bool:
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return bool(condition())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def test_node(request):
    """An rclpy node living in the test process (the other end of the DDS link)."""
    node = SpinningNode("test_" + request.node.name.replace("[", "_").replace("]", "_").replace("-", "_")[:40])
    yield node
    node.close()
