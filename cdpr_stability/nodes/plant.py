"""Placeholder: the plant node is being written (issue 6)."""

import sys

from cdpr_stability.nodes.common import run_node

USAGE = "plant: not implemented yet"


def main() -> int:
    return run_node(lambda: (_ for _ in ()).throw(NotImplementedError("plant node")), USAGE)


if __name__ == "__main__":
    sys.exit(main())
