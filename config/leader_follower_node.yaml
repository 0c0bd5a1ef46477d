# ROS 2 parameter file of leader_follower_node (robust_tracker/leader_follower_node.py): the
# follower's reference from its laser for the leader-robot experiment of the paper's section 6.1.
# These are the node's defaults (test_leader_follower_node checks that they agree with the code).
# Use: ros2 run robust_tracker leader_follower_node --ros-args --params-file config/leader_follower_node.yaml
# Detection, tracking and breadcrumb numbers live in config/leader_follower.yaml (config_file).
/**:
  ros__parameters:
    config_file: ''           # '' = the packaged config/leader_follower.yaml
    config_profile: ''        # '' = the Pioneer 2DX leader; 'person' for a walking person
    laser_file: ''            # '' = config/laser.yaml (mount_x/y/yaw of the laser on the follower)
    follow_distance: 0.0      # m, kept behind the leader (see distance_mode); 0 = the YAML's (1.0 m)
    lost_timeout: 0.0         # s, leader unseen this long -> LOST -> empty path (stop); 0 = the YAML's (2.5 s)
    odom_timeout: 0.2         # s, scans without odometry within this of their stamp are skipped
    scan_latency: 0.0         # s, each scan was taken this long before its stamp: the pose at stamp - this
                              #    (measure it: leader_replay --scan-latency auto; the Neato's driver: ~0.25 s)
    reference_rate: 0.0       # Hz, max rate of leader_reference; 0 = one path per scan (10 Hz)
    min_leader_speed: 0.05    # m/s, a caught-up follower keeps a moving reference while the leader is faster
    reference_horizon: 2.0    # s, duration of each timed reference path
    distance_mode: euclidean  # euclidean: follow_distance in a straight line to the leader (Fig. 13b); along_track: arc length
    identity_jump: 0.5        # m, an estimate this far from its own one-scan prediction is logged as a possible identity switch
    diagnostics_file: ''      # '' = the packaged config/diagnostics.yaml (thresholds of the /diagnostics levels)
    hardware_id: ''           # hardware_id of the /diagnostics status; '' = the node's namespace and name
    cooperative: false        # a convoy follower: the predecessor's speed and acceleration from predecessor/odom
                              #    (+ predecessor/cmd_vel) as feed-forward; the laser keeps the gap and heading
    spacing_policy: constant  # constant: follow_distance; time_headway: follow_distance + time_headway * own speed
    time_headway: 0.0         # s, of the time_headway policy; 0 = the YAML's reference.fallback_time_headway
    predecessor_timeout: 0.3  # s, predecessor data this old at a scan are stale (6 odometry periods at 20 Hz)
    predecessor_max_offset: 0.3  # m, predecessor odometry disagreeing with the laser by more is not used
    robot_file: ''            # '' = config/pioneer2dx.yaml (the predecessor's velocity lag and acceleration limit)
