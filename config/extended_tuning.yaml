# The extended search the baselines get because the H-infinity tracker was searched more than the
# 24 configurations of baselines.tuning (design weights and run-time settings, about 250
# configurations in all, docs/hinf_tuning.md). Same harness and objective as
# robust_tracker.evaluate.tuning (every built-in trajectory, mean RMS position error, a missed goal
# ranks last); run: python bench/bench_extended_tuning.py [kanayama|pure_pursuit]
extended_tuning:
  budget: 250                       # configurations per controller
  kanayama:
    axes:
      k_x: [0.5, 1.0, 1.5, 2.0, 3.0, 4.0]          # 1/s
      k_theta: [2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0]   # rad/m
      k_y: [1.0, 4.0, 9.0, 16.0, 36.0]            # rad/m^2 (Kanayama: k_y = k_theta^2 / 4 is critically damped)
      max_lead: [0.5]                              # m (untimed paths only: no built-in is untimed)
  pure_pursuit:
    axes:
      lookahead:                                    # m, s
        - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.25}
        - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.3}
        - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.4}
        - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.5}
        - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.6}
        - {use_velocity_scaled_lookahead_dist: false, lookahead_dist: 0.75}
        - {use_velocity_scaled_lookahead_dist: true, lookahead_time: 1.0, min_lookahead_dist: 0.25, max_lookahead_dist: 0.9}
        - {use_velocity_scaled_lookahead_dist: true, lookahead_time: 1.5, min_lookahead_dist: 0.3, max_lookahead_dist: 0.9}
      rotate_to_heading_min_angle: [0.785, 1.0, 1.2, 1.5]   # rad
      rotate_to_heading_angular_vel: [1.2, 1.8, 2.4]         # rad/s
      use_regulated_linear_velocity_scaling: [false, true]
