"""Ctrl-C at any moment of a node's start-up ends it cleanly: exit 0, no traceback (real processes)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from fault_helpers import ROOT, node_command


@pytest.mark.parametrize("node", ["plant", "monitor", "recorder"])
@pytest.mark.parametrize("delay_s", [0.3, 0.6, 1.0, 1.5])   # from the import of the package on
def test_sigint_during_start_up_exits_0_without_a_traceback(node, delay_s, ros_env, tmp_path):
    argv = node_command(node, *([f"output_dir:={tmp_path}"] if node == "recorder" else []),
                        *([f"cache_dir:={tmp_path}"] if node == "monitor" else []))
    process = subprocess.Popen(argv, env=ros_env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay_s)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err


def test_the_quiet_start_handler_is_only_for_node_programs(ros_env):
    """Importing the nodes package elsewhere (tests, the CLI) leaves Python's Ctrl-C handling alone."""
    code = "import signal, cdpr_stability.nodes; print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)"
    result = subprocess.run([sys.executable, "-c", code], env=ros_env, cwd=ROOT, capture_output=True, text=True,
                            timeout=60)
    assert result.stdout.strip() == "True", result.stderr
