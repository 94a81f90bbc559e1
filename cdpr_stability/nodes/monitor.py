"""Placeholder: the monitor node is being written (issue 6)."""

import sys

from cdpr_stability.nodes.common import run_node

USAGE = "monitor: not implemented yet"


def main() -> int:
    return run_node(lambda: (_ for _ in ()).throw(NotImplementedError("monitor node")), USAGE)


if __name__ == "__main__":
    sys.exit(main())
