"""``cdpr-stability``: analysis commands (ray, domain, surface, margin, simulate) and the suite (up, demo, replay).

Each command module registers its sub-commands with ``register(subparsers)``; heavy imports
happen inside the handlers so that ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from cdpr_stability import __version__

COMMAND_MODULES = ("cdpr_stability.cli.suite", "cdpr_stability.cli.analysis")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cdpr-stability",
        description="Stability domain of a 3-cable planar CDPR under PD/PID control, and its ROS 2 monitor.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.handler(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
