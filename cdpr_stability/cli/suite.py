"""Suite commands: ``demo`` (the README's main job)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    demo = subparsers.add_parser("demo", help="run the node suite on the demo scenario (both controllers)")
    demo.set_defaults(handler=run_demo)


def run_demo(args: argparse.Namespace) -> int:
    from cdpr_stability.cli.smoke import run_smoke

    return run_smoke()
