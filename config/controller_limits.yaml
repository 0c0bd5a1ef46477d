# What a controller file (config/controller*.yaml, written by design_controller) must satisfy to be
# loaded by the trackers, and what design_controller accepts as the design's sample time.
# Read by robust_tracker.control.controller_file.load_controller_limits.
controller_limits:
  # Accepted controller period T0 [s]. Below 0.01 s (100 Hz) the node floods cmd_vel and its
  # timer cannot keep up; above 1 s the robot drives a full second on one command with no
  # safety zero in between. The paper's T0 is 0.1 s.
  sample_time_min: 0.01             # [s]
  sample_time_max: 1.0              # [s]
  # Largest number of controller states accepted [-] (the designs give 3 to 9).
  max_states: 100
  # The loop check (robust_tracker.design.loop.check_controller_loop), which tracker_node applies
  # at configure and on a run-time controller_file: the file's K_rd, sampled, closed with the
  # robot file's plant (eq. (1) linearised at theta0 behind its velocity lag and command delay)
  # at loop_speed_points speeds over each speed range the file declares, must be stable with
  # the base's V and W gains each at x1, x1/g and xg. g = 1.5 (3.5 dB): a gain error of that
  # size is a base whose wheel radius, battery or identification is off by far more than the
  # +/-10-15 % design_robot.yaml plans for, and a K_rd that such an error destabilises is one
  # small step from chattering. The shipped lag-aware K_rd keep x2.0 (controller_lagaware),
  # x3.4 and x3.6 (controller_robust_fast, controller_robust) with config/pioneer2dx.yaml.
  loop_gain_margin: 1.5             # [-]
  # Speeds per declared range [-]: 9 over 0.1-0.9 m/s is a point every 0.1 m/s; the loop's
  # spectral radius changes smoothly with V (config/controller.yaml: 0.99 at 0.55 m/s, 1.004
  # at 0.65 m/s).
  loop_speed_points: 9
  # Pade order of the robot's command delay in the loop [-]: for d = 0.39 s (the Neato's dead
  # time) order 2 holds the phase of e^(-sd) within 1 deg up to 4 rad/s, beyond the loops'
  # crossover; order 1 is 2 deg off at 2 rad/s and 13 deg at 4 rad/s.
  loop_pade_order: 2
