"""Placeholder: the scenario_player node is being written (issue 6)."""

import sys

from cdpr_stability.nodes.common import run_node

USAGE = "scenario_player: not implemented yet"


def main() -> int:
    return run_node(lambda: (_ for _ in ()).throw(NotImplementedError("scenario_player node")), USAGE)


if __name__ == "__main__":
    sys.exit(main())
