"""cdpr_stability: online stability-domain monitoring for a 3-cable planar CDPR.

Layers, bottom up; each imports only the layers before it (``tests/foundation/test_layers.py``), and
nothing below ``nodes`` imports rclpy:

- ``rosenv``: the loopback environment, ``ROS_DOMAIN_ID`` checks, bounded params-file reads;
- ``model``: physics, controllers;
- ``continuation``: the generic engine (knows no robot);
- ``domain`` (model, continuation): the CDPR stability domain, its margin and cache, the boundary kinds;
- ``gate`` (domain): the reference-gate policy, the plant's guard, the graph's integrity rules;
- ``suite`` (gate, domain, rosenv): scenarios, the verdict tally, the figure of a run;
- ``bag`` (rosenv): MCAP I/O;
- ``nodes`` (suite, gate, domain, model, bag, rosenv): thin rclpy adapters;
- ``cli`` (all of the above): the ``cdpr-stability`` commands and the launcher, which starts the nodes
  by module name.
"""

import re
from pathlib import Path


def _manifest_version() -> str:
    """The version in ``package.xml``, its one home (colcon and ament read it there; setup.py takes it from
    here): the source tree's next to the package, else the installed distribution's, which setup.py
    stamped from the same file."""
    manifest = Path(__file__).resolve().parents[1] / "package.xml"
    if manifest.is_file():
        found = re.search(r"<version>\s*([^<\s]+)\s*</version>", manifest.read_text(encoding="utf-8"))
        if found:
            return found.group(1)
    from importlib.metadata import version

    return version("cdpr_stability")


__version__ = _manifest_version()
