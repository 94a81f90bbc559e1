# The usable stability domain the monitor serves (stable AND tension-feasible AND in the workspace).
std_msgs/Header header            # frame_id: the workspace frame of the references
string domain_id                  # content hash of (model parameters, controller, analysis settings)
string controller                 # "pd" or "pid"
float64 omega0                    # rad/s, controller natural frequency
string[] parameter_names          # every model and analysis parameter the domain was computed with
float64[] parameter_values        # same order as parameter_names (SI units)
BoundaryPolyline[] boundaries     # outer boundary first
float64 area                      # m^2, area of the usable domain
bool interior_certified           # an interior scan found no unstable pocket
float64 interior_min_decay_rate   # 1/s, min over the scan of -max Re(eigenvalue) (> 0: stable)
uint32 interior_samples           # number of references the interior scan checked
string code_version               # cdpr_stability version that computed it
string config_hash                # PlantConfiguration.config_hash of the plant configuration it is for
