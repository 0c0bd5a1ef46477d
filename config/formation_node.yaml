# Parameters of formation_node (robust_tracker/nodes/formation_node.py), ROS 2 parameter file.
# Use: ros2 run robust_tracker formation_node --ros-args --params-file config/formation_node.yaml
# The node lays the formation's slots (config/formations.yaml) on one timed path and publishes
# one timed nav_msgs/Path per robot on <robot namespace>/path, after checking each against the
# robot's limits (robot_file).
/**:
  ros__parameters:
    formation: diamond_1m        # a formation of formation_file
    formation_file: ''           # '' = config/formations.yaml (formations, feasibility settings)
    robot_namespaces: ['']       # one namespace per slot, in the formation's order; [''] = the slot names
    trajectory: ''               # built-in name (abrupt, sinusoid, line_offset, circle, figure_eight);
                                 #    '' = wait for a timed path on formation/path
    trajectory_file: ''          # t,x,y[,theta] CSV [s, m, m, rad]; overrides trajectory when set
    trajectories_file: ''        # YAML of the built-ins; '' = config/trajectories.yaml
                                 #    (config/formation_trajectories.yaml: formation-scale ones)
    robot_file: ''               # '' = config/pioneer2dx.yaml: the limits every slot is checked against
    frame_id: odom               # frame of the slot paths (the trackers' odometry frame)
    start_delay: 2.0             # [s] from publication to the first slot point (built-in/CSV path)
    wait_for_robots: 10.0        # [s] stamp and publish a built-in/CSV path once every slot topic has a
                                 #    subscriber (its tracker), at most this long after the start or a
                                 #    parameter change (0 = at once): a tracker that gets its path after
                                 #    the path's start shifts it, and its robot would lag its slot
    republish_period: 0.0        # [s] republish the slot paths this often (0 = once; transient-local anyway)
    on_infeasible: refuse_formation   # refuse_formation: publish no slot path when any slot is
                                      #   infeasible; refuse_slot: publish the feasible slots only
