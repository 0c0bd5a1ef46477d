# What tracker_node and leader_follower_node publish on /diagnostics (diagnostic_msgs/DiagnosticArray,
# one DiagnosticStatus per node named "robust_tracker: <namespace/node>"), and when a value turns the
# status WARN or ERROR (robust_tracker.nodes.diagnostics). The status level is the worst of the checks;
# its message is the state followed by every value beyond its threshold. Units in the comments.
# A node reads another copy of this file through its diagnostics_file parameter.
diagnostics:
  period: 1.0                 # [s, steady clock] between two publications (also one on every state change)
  window: 2.0                 # [s] rolling window of the rates, loop periods and compute times

# tracker_node (robust_tracker.nodes.tracker_node)
tracker:
  # level of each state; a state not listed is OK (tracking, arriving, turning (to the goal heading),
  # goal_reached, waiting_for_path, waiting_for_odom, stopped (empty path), starting)
  warn_states: [unconfigured, inactive, stale_odom, invalid_odom, rejected_path, gave_up, clock_stopped,
                waiting_for_localization, slowed, safety_stop]
  error_states: [configure_failed, not_configured, fault]
  # the checks below apply while the node is active (commanding)
  odom_age_warn: 0.25         # [s] newest valid odometry older than this
  odom_age_error: 1.0         # [s]
  odom_rate_warn: 5.0         # [Hz] valid odometry messages per second below this
  odom_rate_error: 1.0        # [Hz]
  path_age_warn: 0.0          # [s] path in use received longer ago than this; 0 = not judged (a latched path may be old)
  # control loop, relative to the controller's sample time T0
  period_mean_tolerance: 0.1  # [-] |mean period - T0| above this fraction of T0 -> WARN
  period_max_warn: 1.5        # [-] longest period above this many T0 -> WARN (one missed sample is 2 T0)
  period_max_error: 3.0       # [-] ... above this many T0 -> ERROR
  compute_warn: 0.5           # [-] longest compute time of a cycle above this fraction of T0 -> WARN
  compute_error: 1.0          # [-] ... above this fraction of T0 -> ERROR (the loop cannot keep its rate)
  # tracking error (position error to the reference point) while tracking or arriving
  tracking_error_warn: 0.3    # [m]
  tracking_error_error: 1.0   # [m]

# leader_follower_node (robust_tracker.nodes.leader_follower_node)
leader:
  # level of each lock state of the leader tracker (SEARCHING -> TRACKING -> OCCLUDED -> LOST)
  warn_states: [SEARCHING, OCCLUDED]
  error_states: [LOST]
  scan_rate_warn: 5.0         # [Hz] processed scans per second below this (the laser gives 10 Hz)
  scan_rate_error: 1.0        # [Hz]
  scan_age_warn: 0.5          # [s] newest processed scan older than this
  scan_age_error: 2.0         # [s]
