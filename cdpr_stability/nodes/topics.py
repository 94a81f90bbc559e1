"""The suite's topic and service names, and the QoS of its latched topics: one home for each.

Names are relative (resolved in the node's namespace, remappable), except ``/diagnostics``, which
ROS tools expect at the root. :func:`absolute` gives the name a client outside the namespace uses,
``absolute(VERDICT)`` = ``/cdpr/verdict`` under the launcher's namespace.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: Transient local, reliable, depth 1: a subscriber that joins late still receives the last message (the
#: reference in force, the domain, the plant's configuration, the domain markers).
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)

NAMESPACE = "/cdpr"  # the launcher's (cdpr_stability.cli.launcher.NAMESPACE), for absolute names

# the monitor's
REFERENCE_REQUEST = "reference_request"  # sub, PointStamped: requests to gate
REFERENCE = "reference"                  # pub, latched PointStamped: the reference in force
VERDICT = "verdict"                      # pub, ReferenceVerdict: one per request
MARGIN = "margin"                        # pub, StabilityMargin
DOMAIN = "domain"                        # pub, latched DomainDescription
CHECK_REFERENCE = "check_reference"      # srv, CheckReference: a dry run
DIAGNOSTICS = "/diagnostics"             # pub, DiagnosticArray
# the plant's
STATE = "state"                          # pub, PlantState
POSE = "pose"                            # pub, PoseStamped
CONFIGURATION = "configuration"          # pub, latched PlantConfiguration
RESET = "reset"                          # srv, std_srvs/Trigger


def absolute(name: str, namespace: str = NAMESPACE) -> str:
    """``namespace/name`` for a relative name; an absolute name as it is."""
    return name if name.startswith("/") else f"{namespace.rstrip('/')}/{name}"
