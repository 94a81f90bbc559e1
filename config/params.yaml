# Default parameters of the cdpr_stability node suite (ROS 2 params-file format).
# Used by `cdpr-stability up` (and launch/cdpr_stability.launch.py); the nodes run in /cdpr.
# Command-line options of `up` (--controller, --omega0, --time-scale, --bag-dir, --scenario)
# override the values below.

/cdpr/plant:
  ros__parameters:
    controller: pid          # pd | pid
    omega0: 0.5              # rad/s
    damping_ratio: 0.7       # xi
    mass: 1.0                # kg
    inertia: 5.0e-5          # kg m^2 (winder)
    radius: 0.05             # m
    friction: 0.7            # N/(m/s)
    mean_torque: 0.05        # N m (C_moy)
    unilateral_cables: false
    rate_hz: 100.0           # state publication rate
    step_s: 0.001            # RK4 step (s)
    time_scale: 1.0          # simulated seconds per wall-clock second
    monitor_node: monitor    # the only node (in this namespace) whose references and domain are followed

/cdpr/monitor:
  ros__parameters:
    safety_margin: 0.01      # m
    clamp: false
    max_reference_age_s: 1.0 # s; older (or future) stamps are STALE_STAMP
    min_tension: 0.0         # N
    certify_min_decay_rate: 0.0  # 1/s; a domain is served only if its interior decays faster than this
    domain_time_budget_s: 60.0   # s; a domain computation running longer is stopped and reported
    warn_margin: 0.02        # m
    stale_timeout_s: 1.0     # s
    margin_rate_hz: 10.0
    fallback: nearest_safe   # nearest_safe | centre: replaces a reference in force a new domain no longer admits
    cache_dir: ""            # "" = ~/.cache/cdpr_stability
    cache_max_entries: 64    # domains kept in the cache (least recently used evicted)
    request_queue_depth: 1000  # requests buffered while the monitor is busy (a loss is counted: 'unserved')
    plant_node: plant        # the node (in this namespace) whose configuration is gated against

/cdpr/recorder:
  ros__parameters:
    output_dir: bags/
    bag_name: ""             # "" = rosbag2_YYYY_MM_DD-HH_MM_SS
    compression: zstd
    flush_period_s: 0.5
    max_bag_size_mb: 100

/cdpr/scenario_player:
  ros__parameters:
    time_scale: 1.0          # keep equal to the plant's
    wait_for_domain_s: 300.0 # the first domain of a configuration may take a while to compute
    wait_timeout_s: 10.0
    linger_s: 2.0
    stale_age_s: 10.0

/cdpr/visualizer:
  ros__parameters:
    frame_id: cdpr_base      # frame of every marker: RViz's fixed frame
    rate_hz: 10.0            # markers/live publication rate
    line_width: 0.003        # m, boundary / triangle / cable lines
    text_height: 0.015       # m, labels
