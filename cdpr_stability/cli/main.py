"""``cdpr-stability``: analysis commands (ray, domain, surface, margin, simulate) and the suite (up, demo, replay).

Each command module registers its sub-commands with ``register(subparsers)``; heavy imports
happen inside the handlers so that ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from cdpr_stability import __version__
from cdpr_stability.cli.arguments import EXIT_BAD_INPUT, OneLineParser

COMMAND_MODULES = ("cdpr_stability.cli.suite", "cdpr_stability.cli.analysis", "cdpr_stability.cli.design")
# stdout closed by the reader (``cdpr-stability domain --json | head -c 10``): the shell's status of a
# process killed by SIGPIPE (128 + 13), without the BrokenPipeError traceback
EXIT_BROKEN_PIPE = 141


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="cdpr-stability",
        description="Stability domain of a 3-cable planar CDPR under PD/PID control, and its ROS 2 monitor.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. Bad input (including an unusable exported ROS_DOMAIN_ID) exits 2 with one
    line on stderr; a reader that closes stdout early ends the command quietly with 141."""
    from cdpr_stability.rosenv import RosEnvironmentError

    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except RosEnvironmentError as error:
        print(f"{args.command}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
