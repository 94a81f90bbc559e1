"""Fails if any process of the project would use a DDS discovery range other than LOCALHOST."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cdpr_stability.rosenv import DISCOVERY_VARIABLE, LOCALHOST, child_environment, ensure_localhost

ROOT = Path(__file__).resolve().parents[2]
PROJECT_DIRS = ("cdpr_stability", "tests", "bench", "scripts")


def python_sources():
    for folder in PROJECT_DIRS:
        yield from (ROOT / folder).rglob("*.py")


def test_this_test_process_is_on_localhost():
    assert os.environ[DISCOVERY_VARIABLE] == LOCALHOST


@pytest.mark.parametrize("inherited", [None, "SUBNET", "SYSTEM_DEFAULT", "OFF"])
def test_child_environment_forces_localhost(inherited):
    base = {"PATH": "/usr/bin"}
    if inherited is not None:
        base[DISCOVERY_VARIABLE] = inherited
    env = child_environment(7, "/tmp/x", base=base)
    assert env[DISCOVERY_VARIABLE] == LOCALHOST
    assert env["ROS_DOMAIN_ID"] == "7"
    assert env["ROS_LOG_DIR"] == "/tmp/x"


def test_entry_points_default_to_localhost():
    env: dict[str, str] = {}
    ensure_localhost(env)
    assert env[DISCOVERY_VARIABLE] == LOCALHOST


def test_a_child_started_without_the_variable_gets_localhost(ros_env):
    """A node process started by hand (variable unset) ends up on LOCALHOST before rclpy reads it."""
    env = dict(ros_env)
    env.pop(DISCOVERY_VARIABLE)
    code = (
        "import os\n"
        "from cdpr_stability.rosenv import ensure_localhost\n"
        "ensure_localhost()\n"
        "import rclpy\n"
        "rclpy.init()\n"
        "print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'], os.getenv('ROS_AUTOMATIC_DISCOVERY_RANGE'))\n"
        "rclpy.shutdown()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [LOCALHOST, LOCALHOST]


def _calls(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            yield node


def _dotted(func: ast.AST) -> str:
    parts = []
    while isinstance(func, ast.Attribute):
        parts.append(func.attr)
        func = func.value
    if isinstance(func, ast.Name):
        parts.append(func.id)
    return ".".join(reversed(parts))


def test_every_rclpy_init_is_preceded_by_ensure_localhost():
    """Static check: a function that calls rclpy.init() calls ensure_localhost() (or is given a loopback env) first."""
    offenders = []
    for path in python_sources():
        if path.name == "conftest.py" or "tests" in path.relative_to(ROOT).parts:
            continue  # test processes get their environment from conftest / child_environment
        tree = ast.parse(path.read_text(), filename=str(path))
        for function in ast.walk(tree):
            if not isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            calls = sorted(_calls(function), key=lambda c: (c.lineno, c.col_offset))
            names = [_dotted(c.func) for c in calls]
            if "rclpy.init" in names:
                first_init = names.index("rclpy.init")
                if "ensure_localhost" not in names[:first_init]:
                    offenders.append(f"{path.relative_to(ROOT)}:{function.name}")
    assert not offenders, f"rclpy.init without ensure_localhost first: {offenders}"


SPAWNERS = {"subprocess.Popen", "subprocess.run", "subprocess.call", "subprocess.check_call",
            "subprocess.check_output", "asyncio.create_subprocess_exec", "os.execve", "os.spawnve"}


def test_every_spawned_process_gets_an_explicit_environment():
    """Static check: every process the project spawns is given env= (built by child_environment / ros_env)."""
    offenders = []
    for path in python_sources():
        tree = ast.parse(path.read_text(), filename=str(path))
        for call in _calls(tree):
            if _dotted(call.func) in SPAWNERS and not any(k.arg == "env" for k in call.keywords):
                offenders.append(f"{path.relative_to(ROOT)}:{call.lineno}")
    assert not offenders, f"processes spawned without env=: {offenders}"
