# Baseline tracking controllers compared against the H-infinity tracker (robust_tracker.baselines).
# The gains are the winners of baselines.tune() over the search spaces in tuning: below
# (closed loop, real simulator, all built-in trajectories); docs/baseline_tuning.md has the
# search space, budget, winners and scores.
baselines:
  sample_time: 0.1                 # s, control period of both baselines (Pioneer 2DX cycle)
  goal_tolerance: 0.05             # m, goal radius around the final point (= trajectories.yaml
                                   #    metrics.goal_tolerance)
  goal_speed: 0.01                 # m/s and rad/s, goal needs the measured speeds below this
                                   #    (= tracker.yaml goal_speed)
  nominal_speed: 0.2               # m/s, speed along untimed (geometric) paths, both baselines
                                   #      (= tracker.yaml path_speed of the H-infinity tracker)

  # Kanayama et al. (1990): V = v_r cos(e_th) + k_x e_x,  W = w_r + v_r (k_y e_y + k_theta sin e_th)
  kanayama:
    k_x: 1.0                       # 1/s      (tuned, docs/baseline_tuning.md)
    k_y: 9.0                       # rad/m^2  (tuned; = k_theta^2 / 4)
    k_theta: 6.0                   # rad/m    (tuned)
    max_lead: 0.5                  # m, untimed paths: how far the reference may run ahead of the
                                   #    robot's projection onto the path before it waits
    goal_timeout: 10.0             # s, stop this long after the reference ends if the goal was
                                   #    not reached (= tracker.yaml goal_timeout)

  # Nav2 Regulated Pure Pursuit (Jazzy): same parameter names and meaning, Nav2 defaults where
  # not tuned. desired_linear_vel is not here: it is set per trajectory to the trajectory's
  # nominal speed (length / duration), the fair comparison.
  pure_pursuit:
    lookahead_dist: 0.6                        # m    (tuned, docs/baseline_tuning.md)
    use_velocity_scaled_lookahead_dist: false  #      (tuned)
    min_lookahead_dist: 0.3                    # m
    max_lookahead_dist: 0.9                    # m
    lookahead_time: 1.5                        # s
    use_regulated_linear_velocity_scaling: false  #   (tuned)
    regulated_linear_scaling_min_radius: 0.9   # m
    regulated_linear_scaling_min_speed: 0.25   # m/s
    approach_velocity_scaling_dist: 0.6        # m
    min_approach_linear_velocity: 0.05         # m/s
    use_rotate_to_heading: true
    rotate_to_heading_min_angle: 1.2           # rad  (tuned; Nav2 default 0.785)
    rotate_to_heading_angular_vel: 1.8         # rad/s
    yaw_goal_tolerance: 0.25                   # rad (Nav2 SimpleGoalChecker default)
    max_robot_pose_search_dist: 1.0            # m, progress search window along the path

  # Nav2 MPPI (nav2_mppi_controller, Jazzy): robust_tracker/control/mppi.py. Nav2's parameter
  # names; Nav2's defaults except where marked (the module docstring says why).
  mppi:
    batch_size: 1000               # rollouts per iteration (Nav2 default)
    time_steps: 28                 # steps per rollout, horizon 28 x 0.1 = 2.8 s = Nav2's horizon
                                   #   (tuned, docs/baseline_tuning.md; Nav2 default 56 steps x 0.05 s)
    model_dt: 0.1                  # s, rollout step; MUST equal sample_time (Nav2 default 0.05 s
                                   #    for its 20 Hz loop; Nav2 refuses model_dt < controller period)
    iteration_count: 1             # optimisation iterations per control sample (Nav2 default)
    temperature: 0.3               # softmax temperature, cost units (tuned; = Nav2 default)
    gamma: 0.015                   # control-cost trade-off (Nav2 default)
    vx_std: 0.2                    # m/s, sampling std of the linear velocity (Nav2 default)
    wz_std: 0.4                    # rad/s, sampling std of the angular velocity (Nav2 default)
    vx_min: -0.35                  # m/s, most negative linear velocity (Nav2 default)
    # vx_max, wz_max, ax_max, ax_min, az_max: not set = the robot's limits (config/pioneer2dx.yaml);
    # set them here (m/s, rad/s, m/s^2, m/s^2 <= 0, rad/s^2) to restrict MPPI further.
    regenerate_noises: false       # true: new noise every cycle; false: drawn once per reset (Nav2 default)
    open_loop: true                # true: rollouts start from the last command, false: from the
                                   #       speed measured from the poses (tuned; Nav2 default false)
    seed: 0                        # seed of the noise generator (deterministic runs)
    prune_distance: 1.7            # m, local plan length ahead of the robot (Nav2 path handler default)
    path_resolution: 0.05          # m, spacing of the local plan's points (a 5 cm costmap's plan)
    max_robot_pose_search_dist: 1.0  # m, progress search window along the path (as pure_pursuit)
    yaw_goal_tolerance: 0.25       # rad (Nav2 SimpleGoalChecker default)
    goal_timeout: 10.0             # s, stop this long after the reference ends if the goal was
                                   #    not reached (= kanayama.goal_timeout)
    # Critics: Nav2 Jazzy defaults (docs.nav2.org MPPI configuration guide); thresholds in m of
    # remaining path, offsets in plan points (path_resolution apart), angles in rad.
    critics:
      ConstraintCritic: {enabled: true, cost_weight: 4.0, cost_power: 1}
      GoalCritic: {enabled: true, cost_weight: 5.0, cost_power: 1, threshold_to_consider: 1.4}
      GoalAngleCritic: {enabled: true, cost_weight: 3.0, cost_power: 1, threshold_to_consider: 0.5}
      PathAlignCritic: {enabled: true, cost_weight: 10.0, cost_power: 1, threshold_to_consider: 0.5,
                        offset_from_furthest: 20, trajectory_point_step: 4, use_path_orientations: false}
      PathFollowCritic: {enabled: true, cost_weight: 5.0, cost_power: 1, threshold_to_consider: 1.4,
                         offset_from_furthest: 6}
      PathAngleCritic: {enabled: true, cost_weight: 2.2, cost_power: 1, threshold_to_consider: 0.5,
                        offset_from_furthest: 4, max_angle_to_furthest: 0.785398, mode: 0}
      PreferForwardCritic: {enabled: true, cost_weight: 5.0, cost_power: 1, threshold_to_consider: 0.5}
      # ours, timed trajectories only: mean distance of each rollout point to the reference at
      # that point's own time [m], times cost_weight
      TrackingCritic: {enabled: true, cost_weight: 50.0, cost_power: 1}   # cost_weight tuned

  # Search spaces of baselines.tune(): the Cartesian product of the axes (an axis entry that is
  # a mapping sets several parameters together). At most `budget` configurations each.
  tuning:
    budget: 24                     # configurations per controller
    kanayama:
      axes:
        k_x: [0.5, 1.0, 2.0, 4.0]                 # 1/s
        lateral:                                  # k_y = k_theta^2 / 4: critically damped lateral loop
          - {k_theta: 2.0, k_y: 1.0}              # rad/m, rad/m^2
          - {k_theta: 4.0, k_y: 4.0}
          - {k_theta: 6.0, k_y: 9.0}
          - {k_theta: 8.0, k_y: 16.0}
          - {k_theta: 12.0, k_y: 36.0}
          - {k_theta: 16.0, k_y: 64.0}            # Kanayama et al.'s own gains (0.16/cm, 6.4e-3/cm^2)
    pure_pursuit:
      axes:
        lookahead:                                # m, s
          - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.3}
          - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.45}
          - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.6}
          - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.9}
          - {use_velocity_scaled_lookahead_dist: true, lookahead_time: 1.5, min_lookahead_dist: 0.3, max_lookahead_dist: 0.9}
          - {use_velocity_scaled_lookahead_dist: true, lookahead_time: 3.0, min_lookahead_dist: 0.3, max_lookahead_dist: 0.9}
        curvature_regulation:                     # m
          - {use_regulated_linear_velocity_scaling: false}
          - {use_regulated_linear_velocity_scaling: true, regulated_linear_scaling_min_radius: 0.9}
        rotate_to_heading_min_angle: [0.785, 1.2] # rad
    # MPPI: 2 x 3 x 2 x 2 = 24. Fixed before the search (after two exploratory runs, Nav2 defaults
    # and open_loop: true; docs/baseline_tuning.md).
    mppi:
      axes:
        open_loop: [false, true]                  # Nav2 default false
        TrackingCritic.cost_weight: [5.0, 15.0, 50.0]   # our timed-trajectory critic
        time_steps: [28, 56]                      # horizon 2.8 s (Nav2's) or 5.6 s (Nav2's step count)
        temperature: [0.3, 0.1]                   # Nav2 default 0.3
