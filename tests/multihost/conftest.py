"""Fixtures of the multi-host tests: the namespace layout (see netns_helpers.py), deleted at teardown, and the
figures printed in the terminal summary. Skips (with the reason) where namespaces cannot be made."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from netns_helpers import Network, namespaces_available  # noqa: E402


@pytest.fixture(scope="module")
def network(tmp_path_factory):
    reason = namespaces_available()
    if reason is not None:
        pytest.skip(f"multi-host tests skipped: {reason}")
    log_dir = tmp_path_factory.mktemp("multihost")
    net = Network(str(os.getpid() % 100000), log_dir, int(os.environ["ROS_DOMAIN_ID"]))
    try:
        net.create()
        yield net
    finally:
        net.destroy()


FIGURES: list[str] = []


@pytest.fixture
def report():
    """``report(line)``: a measured figure, printed now (with -s) and in the terminal summary (always)."""

    def add(line: str) -> None:
        print("\n" + line)
        FIGURES.append(line)

    return add


def pytest_terminal_summary(terminalreporter):
    if FIGURES:
        terminalreporter.section("multi-host figures (network namespaces)")
        for line in FIGURES:
            terminalreporter.write_line(line)
