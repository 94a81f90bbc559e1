# The monitor's decision on one reference request.
uint8 REASON_ACCEPTED=0
uint8 REASON_OUTSIDE_STABLE_DOMAIN=1   # beyond a fold / Hopf / branch-point boundary (see boundary_kind)
uint8 REASON_TENSION_INFEASIBLE=2      # a cable tension would fall below the minimum
uint8 REASON_OUTSIDE_WORKSPACE=3       # outside the winder triangle
uint8 REASON_NOT_FINITE=4              # NaN or infinite coordinate
uint8 REASON_WRONG_FRAME=5             # header.frame_id is not the workspace frame
uint8 REASON_STALE_STAMP=6             # header.stamp older than the allowed age (or in the future)
uint8 REASON_DOMAIN_NOT_READY=7        # no domain matching the plant configuration yet (fail-safe)
uint8 REASON_BELOW_SAFETY_MARGIN=8     # inside, but closer to the boundary than the safety margin
uint8 REASON_DOMAIN_CHANGED=9          # not a request: the domain changed and the reference in force was no
                                       # longer safe; the fallback (reference_in_force) replaced it
uint8 REASON_INTEGRITY_FAULT=10        # fail-safe: a second monitor, another publisher on reference /
                                       # configuration, or a configuration the plant's state contradicts

std_msgs/Header header
geometry_msgs/PointStamped request     # the request as received
bool accepted
bool clamped                           # clamp mode: the request was moved to the nearest safe point
uint8 reason                           # REASON_*
string reason_text                     # human-readable reason
BoundaryKind boundary_kind             # nearest boundary kind for the request
float64 margin                         # m, signed distance of the request to the boundary (NaN if unknown)
geometry_msgs/Point reference_in_force # m, the reference the plant follows after this decision
string domain_id
