# ROS 2 parameter file of pioneer_sim_node (robust_tracker/pioneer_sim_node.py): the simulated
# Pioneer 2DX follower and, for the leader-following experiment of the paper's section 6.1, a
# leader robot and the follower's laser. These are the node's defaults (test_pioneer_sim_node
# checks that they agree with the code); launch files pass this file and override per run.
# Units in the comments. Robot limits come from robot_file, the laser from laser_file, the
# leader footprint from leader_file ('' = the packaged config/*.yaml).
/**:
  ros__parameters:
    # robots: one robot on odom, ground_truth, scan, cmd_vel (the default), or several, each
    # under its namespace (robot_0/odom, robot_0/ground_truth, robot_0/scan, robot_0/cmd_vel, ...)
    # and each laser seeing the other robots' footprints (leader_file's) and the walls:
    # robots: [robot_0, robot_1, robot_2]          (default: []; an empty list cannot be written here)
    # robot_poses: [x0, y0, theta0, x1, ...]       [m, m, rad] world start poses, one per robot
    #                                              (default: []: a column behind the start pose)
    robot_spacing: 1.0            # m, distance between robots lined up behind the start pose
    # follower (the first robot)
    robot_file: ''                # '' = config/pioneer2dx.yaml (limits, velocity lag, odometry noise)
    initial_x: 0.0                # m, start pose (of the first robot) in the world (odom) frame
    initial_y: 0.0                # m
    initial_theta: 0.0            # rad
    start_at_trajectory: ''       # built-in trajectory name: start at its initial pose instead
    odom_noise: false             # true: odom integrates the wheel-odometry error model of robot_file
    seed: -1                      # -, seed of odometry and range noise; -1 = nondeterministic
    use_stamped_cmd_vel: false    # true: cmd_vel is geometry_msgs/TwistStamped
    sim_rate: 100.0               # Hz, integration steps (exact closed-form steps of 10 ms)
    odom_rate: 20.0               # Hz, odom, ground_truth and leader/odom
    odom_frame_id: odom           # world frame of odom, ground_truth and leader/odom
    base_frame_id: base_link      # child frame of odom and ground_truth
    # variances of (x, y, z, roll, pitch, yaw) [m^2, rad^2]; planar robot: z/roll/pitch unknown
    pose_covariance_diagonal: [0.001, 0.001, 1000000.0, 1000000.0, 1000000.0, 0.001]
    # variances of (vx, vy, vz, wx, wy, wz) [m^2/s^2, rad^2/s^2]
    twist_covariance_diagonal: [0.001, 0.001, 1000000.0, 1000000.0, 1000000.0, 0.001]
    # laser on the follower (SICK LMS200-like, config/laser.yaml)
    publish_scan: true
    laser_file: ''                # '' = config/laser.yaml
    scan_rate: 0.0                # Hz; 0 = scan_rate of laser_file (10 Hz)
    scan_noise: true              # Gaussian range noise of laser_file (range_noise_std)
    laser_frame_id: laser
    # walls: flat list [x1, y1, x2, y2, ...] of segments in the world frame [m], e.g.
    # walls: [-1.0, 3.0, 6.0, 3.0]   (default: none; an empty list cannot be written here)
    walls_file: ''                # YAML with walls: [[x1, y1, x2, y2], ...]; '' = none
    # leader robot
    leader_mode: none             # none | trajectory | cmd_vel (driven by leader/cmd_vel)
    leader_trajectory: abrupt     # built-in trajectory of the leader in trajectory mode
    leader_start_delay: 0.0       # s, the leader waits this long before driving
    leader_initial_x: 1.5         # m, leader start in the follower's initial frame: ahead
    leader_initial_y: 0.0         # m, left
    leader_initial_theta: 0.0     # rad, relative heading
    leader_file: ''               # '' = config/leader_follower.yaml (leader: footprint_length/width)
    leader_visible: true          # false: the leader vanishes from the scan (leader lost)
    leader_frame_id: leader/base_link
    # navigation (docs/navigation.md); both can be set at run time (ros2 param set)
    # obstacles: [x, y, width, length, ...]         [m] boxes in the world (odom) frame: centre, extent
    #                                              along x, extent along y; seen by the laser and hit by
    #                                              the robot (default: []: none)
    # localization_offset: [x, y, theta]           [m, m, rad] the map->odom transform of a simulated
    #                                              localiser publishing localization (PoseWithCovariance-
    #                                              Stamped, frame map); default []: no localiser. A change
    #                                              at run time is a one-off relocalisation jump.
    localization_noise: [0.02, 0.02, 0.01]   # [m, m, rad] std of the localization pose (AMCL-like)
    localization_rate: 10.0       # Hz, localization publication rate
