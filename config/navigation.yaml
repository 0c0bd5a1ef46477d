# Settings of tracker_node's navigation features (docs/navigation.md): paths in a localiser's map
# frame, cusps and the goal heading, and the laser safety stop. Read by robust_tracker.control
# (localization, navigation, safety) through tracker_node's navigation_file ('' = this file).
# The features themselves are switched on by tracker_node's parameters localization_topic,
# goal_heading_tolerance and safety_scan_topic (slowdown_time, stop_distance). Units in the comments.

localization:                 # robust_tracker.control.localization.MapOdomCorrection
  # a localisation stamped longer than this before it arrives is stale and refused (AMCL publishes
  # within ~0.1 s of its scan; a fused localiser at its own rate)
  timeout: 1.0                # [s]
  # odometry kept to interpolate the robot's odometry pose at a localisation's (and a scan's) stamp
  history: 3.0                # [s]
  # low-pass time constant of the measured map->odom correction against the localiser's noise
  # (judged at the robot): with AMCL-like noise (2 cm, 0.01 rad at 10 Hz) the robot's map pose
  # then jitters by ~3 mm, below goal_tolerance; odometry drifts ~1 cm per metre, 4 mm in 2 s at 0.2 m/s
  filter_time: 2.0            # [s]
  # a localisation that puts the robot farther than this from the filtered estimate is held back
  # (an outlier moves nothing) and, when jump_confirm in a row agree, taken at once: a
  # relocalisation (5 sigma of the AMCL-like noise above)
  jump_distance: 0.1          # [m]
  jump_angle: 0.1             # [rad]
  jump_confirm: 3             # [-] localisations in a row (0.3 s at 10 Hz)
  # the robot's map pose moves to the corrected one at most this fast, the rate reached in
  # ramp_time: after a relocalisation the path moves in the odometry frame at a speed the base
  # follows within its acceleration limits, a 0.2 m jump absorbed in ~1.8 s. Only while the law
  # follows no plan (untimed paths, feedforward lag, the arrival at a path's end, the goal-heading
  # turn, a path replaced while tracking): one that does takes a relocalisation at once and its
  # plan's approach keeps the commands within the limits (bench/bench_navigation.py, table 2)
  max_linear_rate: 0.15       # [m/s]
  max_angular_rate: 0.15      # [rad/s]
  ramp_time: 0.5              # [s]

cusps:                        # robust_tracker.control.navigation.NavigationTracker
  # an untimed path turns to its next stretch once its reference has reached the cusp and the
  # robot is this close to it along the path (a timed path: when its clock reaches the cusp)
  tolerance: 0.02             # [m]

goal_heading:                 # the turn on the spot to the final pose's heading (goal_heading_tolerance > 0)
  # rate = min(max_rate, gain x heading error, the rate the base stops from at the heading): with the
  # base's 0.46 s velocity lag a gain of 1 /s is damped (about 0.7), so the turn does not overshoot
  gain: 1.0                   # [1/s]
  max_rate: 1.0               # [rad/s]

safety:                       # robust_tracker.control.safety (safety_scan_topic non-empty)
  # the robot's footprint, a rectangle around the base frame (the Pioneer 2DX body, as the
  # simulator's: config/leader_follower.yaml leader.footprint_*), padded on every side
  footprint_length: 0.44      # [m] along the heading
  footprint_width: 0.38       # [m] across
  footprint_offset: 0.0       # [m] centre of the rectangle ahead of the base frame's origin
  padding: 0.02               # [m] covers the laser's range noise (1 cm) and the sweep's spacing
  # the scan's frame in the base frame (config/laser.yaml's mount: a front laser 0.16 m ahead)
  laser_x: 0.16               # [m]
  laser_y: 0.0                # [m]
  laser_yaw: 0.0              # [rad]
  # a scan stamped longer ago than this counts as blocked (5 scans of a 10 Hz laser)
  scan_timeout: 0.5           # [s]
  # from a return to the base acting on it: a scan period, a control period and the scan's age
  reaction_time: 0.25         # [s]
  # distance between the poses of the swept footprint along the plan
  spacing: 0.02               # [m]
