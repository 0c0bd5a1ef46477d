# Parameters of tracker_node (robust_tracker/tracker_node.py), ROS 2 parameter file.
# Use: ros2 run robust_tracker tracker_node --ros-args --params-file config/tracker_node.yaml
# The file parameters default to the packaged config/pioneer2dx.yaml and config/tracker.yaml
# (an empty string means the same); controller_file defaults to the controller that tracker_file
# names (its controller_file setting), the same one make_hinf_tracker loads.
/**:
  ros__parameters:
    # controller_file: /path/to/controller.yaml   # K_rd and its sample time T0 (design_controller)
    # robot_file: /path/to/pioneer2dx.yaml        # speed and acceleration limits
    # tracker_file: /path/to/tracker.yaml         # arrival, virtual-time path speed, ...
    feedforward: ''              # preview | lag | none; '' = tracker_file's (preview: the planned commands the base can follow)
    odom_timeout: 0.5            # [s] odometry older than this stops the robot (0.01 .. 10)
    use_stamped_cmd_vel: false   # true: geometry_msgs/TwistStamped (Jazzy diff_drive_controller)
    cmd_vel_frame_id: base_link  # header.frame_id of TwistStamped commands
    check_frame_id: true         # reject paths not in the odometry frame (no tf2 in the node)
    frame_id: ''                 # '' = the odometry's frame; else the frame both must be in
    ignore_path_stamps: false    # true: follow every path as an untimed geometric path
    latency_compensation: true   # advance the odometry pose by its twist to the control instant
    shutdown_ack_timeout: 0.5    # [s] max wait for the final zero command to be acknowledged (keeps a signal's exit within 1 s)
    max_path_poses: 500000       # [-] a path with more poses is refused (stop) before it is converted
    max_path_coordinate: 100000.0  # [m] a path pose farther than this from the origin (x or y) is refused
    odom_quaternion_tolerance: 0.01  # [-] odometry with |quaternion norm - 1| above this is refused (zero velocity)
    clock_timeout: 1.0           # [s, wall] use_sim_time: /clock standing still this long stops the robot, with a warning
    autostart: true              # configure + activate at startup (lifecycle node); false: wait for ros2 lifecycle set / a lifecycle manager
    diagnostics_file: ''         # '' = the packaged config/diagnostics.yaml (thresholds of the /diagnostics levels)
    hardware_id: ''              # hardware_id of the /diagnostics status; '' = the node's namespace and name
    # navigation (docs/navigation.md); numbers of the features in navigation_file
    localization_topic: ''       # a localiser's map pose: a path in its frame is tracked through map->odom; '' = none (read-only)
    localization_type: pose      # pose (PoseWithCovarianceStamped, AMCL) | odometry (nav_msgs/Odometry in the map frame) (read-only)
    goal_heading_tolerance: 0.0  # [rad] turn on the spot to the final pose's heading before the goal; 0 = off
    safety_scan_topic: ''        # LaserScan of the safety stop; '' = off (read-only)
    slowdown_time: 2.0           # [s] the plan swept for laser returns (at least the stopping distance)
    stop_distance: 0.2           # [m] stop with laser returns this close ahead of the footprint along the plan
    navigation_file: ''          # '' = the packaged config/navigation.yaml
