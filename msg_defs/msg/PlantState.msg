# State of the simulated CDPR plant and its controller.
uint8 STATUS_OK=0
uint8 STATUS_WINDER_REACHED=1   # the platform reached a winder: integration stopped
uint8 STATUS_LEFT_WORKSPACE=2   # the platform left the winder triangle: integration stopped
uint8 STATUS_NON_FINITE=3       # the state became non-finite: integration stopped

# What became of the latest message on `reference` (the plant's own check, defence in depth).
uint8 REFERENCE_FOLLOWED=0           # from the monitor, inside the monitor's domain for this configuration
uint8 REFERENCE_PENDING=1            # held back until its publisher is identified / the matching domain arrives
uint8 REFERENCE_IGNORED_PUBLISHER=2  # not (only) the monitor publishes on `reference`: ignored
uint8 REFERENCE_IGNORED_OUTSIDE=3    # outside the monitor's domain for this configuration: ignored
uint8 REFERENCE_IGNORED_NOT_FINITE=4 # NaN or infinite coordinate: ignored

std_msgs/Header header            # frame_id: workspace frame
geometry_msgs/Point position      # m, platform position q (z = 0)
geometry_msgs/Vector3 velocity    # m/s, dq/dt
geometry_msgs/Vector3 integral    # m s, PID integral of (q - q_r); zero for PD
float64[3] cable_tensions         # N, Gamma_k / R (positive: the cable pulls)
float64[3] winding_torques        # N m, Gamma_k
geometry_msgs/Point reference     # m, reference in force q_r
string controller                 # "pd" or "pid"
float64 omega0                    # rad/s
float64 sim_time                  # s, simulated time since start
uint8 status                      # STATUS_*
string status_text
string config_hash                # PlantConfiguration.config_hash of the dynamics integrated now
uint8 reference_status            # REFERENCE_*: the latest reference message (the last good one stays in force)
string reference_status_text
