# Run-time settings of the H-infinity tracker (robust_tracker.control.hinf.HinfTracker).
# The controller matrices and the sample time T0 come from the file named by controller_file
# below (config/controller.yaml, the paper's design; config/controller_lagaware.yaml the lag-aware one).
# What the tracker takes from the robot file instead of a setting (config/pioneer2dx.yaml): the
# feed-forward is sampled velocity_time_constant + command_delay ahead; commands stay within
# max_*_acceleration x velocity_time_constant of the base's predicted velocity (the base's own
# acceleration limit takes over there); corners are where the reference turns faster than
# max_angular_velocity. Each setting below and each of those choices is ablated in
# docs/hinf_tuning.md (bench/bench_ablation.py).
tracker:
  # Two-degree-of-freedom structure: a feed-forward command added to the H-infinity feedback.
  #   preview  (timed references) the commands the base can follow, planned every period over a
  #            receding horizon from the robot file's lag, delay, gains and limits
  #            (control/preview.py); the H-infinity loop holds the robot to the plan's nominal
  #            pose. An untimed path is planned along a timing of its own (path_speed below,
  #            slowed into corners, at what the base can accelerate and brake), re-timed every
  #            horizon; its clock waits for the robot as the virtual-time reference does.
  #   lag      the reference's own velocities (v_r cos(e_theta), w_r) one velocity lag (+ the
  #            command delay) ahead, with the corner windows below.
  #   none     pure feedback (lags a 0.2 m/s reference by about 0.2 m, test_control_law).
  # Ablated in docs/hinf_tuning.md (bench/bench_ablation.py).
  feedforward: preview
  preview:
    horizon: 4.0                    # [s] receding horizon of the plan
    # [s] every period's command is free this far ahead; beyond, one command per block (move
    # blocking: a long horizon with few unknowns)
    fine: 1.0
    block: 0.3
    iterations: 1                   # [-] Gauss-Newton steps per control period (warm-started)
    substeps: 1                     # [-] kinematics substeps per period in the plan's model (2: the same to 0.1 mm)
    # [s^2] weights of a command change (V in m/s, W in rad/s) against a metre of position
    # error per sample: keeps the plan from chattering where the position error is flat
    smoothness: [0.05, 0.02]
    # [s] weight of a command beyond the base's acceleration band (m/s or rad/s over it)
    acceleration_weight: 10.0
    # [-] the position error across the reference's heading counts 1 + this times the error
    # along it: corners cut less (max cross-track), for a little more lag along the path
    cross_weight: 1.5
    # [m/rad] weight of the heading error, once the reference rests at the path's end, against a
    # metre of position error (the positions alone leave the heading there free: a plan turned
    # to correct the last millimetres would stop turned by 0.2-0.5 rad; docs/navigation.md)
    end_heading_weight: 0.2
  # How the error is put in the model frame of eq. (7) (theta0 = 45 deg):
  #   robot      the world error in the frame of the robot's own heading, rotated so that heading
  #              lies at theta0: the point eq. (3) is linearised at, whatever the heading error.
  #   reference  the same in the frame of the reference heading.
  #   bearing    eqs. (54)-(55) literally: the distance to the reference at n along 45 deg, the
  #              orientation towards the reference at n + aim_samples.
  error_frame: reference
  # Aim point of eq. (55) ('bearing' only): the reference this many samples ahead.
  aim_samples: 1                    # [-]
  # 'bearing' only: the distance handed to K_rd is limited to this, so the linear design stays
  # in its region while the robot is far away (Fig. 12 start).
  max_position_error: 0.4           # [m]
  # 'robot' and 'reference': the error is limited separately along the frame's heading (V may
  # catch up quickly, up to the speed limit) and across it (W stays in the linear region; the
  # robot approaches a distant path at a bounded angle). Also the distance limit while arriving.
  max_along_error: 2.0              # [m]
  max_cross_error: 0.2              # [m] (0.2 in the 24-configuration search, docs/hinf_tuning.md)
  # Corners, only where the reference turns faster than the base can (timed: a tabulated segment
  # above max_angular_velocity within the window; untimed: every vertex of the polyline): the
  # feed-forward w is the mean turn rate over turn_window, and the feed-forward v (untimed: the
  # virtual-time reference) is scaled by cos(corner_slowdown * turn within the window), so the
  # base starts turning before the corner, slows into it and cuts it by little. 0 = off.
  turn_window: 1.0                  # [s] (1.0 in the search)
  corner_slowdown: 0.8              # [-] (0.8 in the search)
  # The discrete controller make_hinf_tracker and tracker_node load (a name in config/ or a
  # path). Default: the lag-aware design (config/design_lagaware.yaml: the paper's weights with
  # the base's 0.46 s velocity lag in G11, reduced to 5 states) with the settings of the
  # 24-configuration search in docs/hinf_tuning.md. controller.yaml is the paper's own K_rd
  # (3 states); with it the tracker is far more sensitive to delay (10-20 ms of command delay
  # raise the abrupt path's RMS error by 12 %, 50 ms by 33 %) and misses the paper's 100 mm there.
  controller_file: controller_robust.yaml
  # The feedback's forward speed is scaled by max(0, cos(e_theta)): the robot turns towards the
  # reference before the feedback drives it on when the heading error is large.
  heading_gate: true
  # Arrival (paper §1: change the desired orientation instead of switching controllers):
  # once the reference has ended, the desired orientation points at the final point and only
  # the error along the robot's heading is regulated, counted as the robot faces the goal
  # (cos^2 of the turn: turn first, then drive); within freeze_radius the desired orientation is
  # frozen at the heading it has there, so the bearing cannot flip (no dither at the goal).
  freeze_radius: 0.015              # [m]
  # While arriving the robot turns almost on the spot, where the design's V-theta coupling is
  # gone; the heading error handed to K_rd is limited so the turn stays slow enough for the
  # base's velocity lag and angular acceleration limit (no spinning past the goal).
  # 0.7 rad: with the lag-aware K_rd (W gain on e_theta about 0.75 1/s) 0.3 rad turned the robot
  # so slowly that it circled the goal until goal_timeout in the Monte Carlo test.
  max_arrival_heading_error: 0.7    # [rad] (0.7 with controller_lagaware.yaml)
  # [m] goal reached: commands go to zero and stay there, once the robot, its command and the
  # base's predicted velocity are still (goal_speed) and the robot is within goal_tolerance of
  # the final point, or, inside freeze_radius, within goal_tolerance along the frozen line (a
  # sideways residual would need a manoeuvre; the distance is then below freeze_radius).
  # 5 mm: 1 of 155 noise-free runs of the robustness family left undeclared, p95 final error
  # 9.2 mm (8 mm: 10.6 mm on the abrupt path; docs/hinf_tuning.md).
  goal_tolerance: 0.005
  goal_speed: 0.01                  # [m/s] ... when the robot and its command are also slower than this (W likewise, rad/s)
  goal_timeout: 10.0                # [s] give up regulating and stop this long after the reference ends
  # Untimed geometric paths ("virtual time"): the reference advances along the path at
  # path_speed while the robot keeps up, and waits for the robot when it falls behind (with the
  # preview: the clock of the path's timing, against the plan's nominal pose). It speeds up and
  # brakes into the path's (or a stretch's) end at what the base can do (the robot file's
  # max_linear_acceleration through its lag), so the robot keeps up from rest and at cusps.
  path_speed: 0.2                   # [m/s]
  wait_start: 0.15                  # [m] error at which the reference starts to slow down
  wait_stop: 0.4                    # [m] error at which it stops and waits

# H-infinity settings search (robust_tracker.control_law.tune, docs/hinf_tuning.md): the same
# harness, score and budget as the baselines (config/baselines.yaml tuning.budget = 24). The
# corner window and slow-down are no axes: with the preview they act on no timed path.
tuning:
  axes:
    error_frame: [robot, reference]
    max_cross_error: [0.15, 0.2, 0.3]   # [m] (max_along_error 2.0)
