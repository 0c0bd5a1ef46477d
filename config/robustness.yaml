# Plant variation of the evaluator (python -m robust_tracker.evaluate --lag/--delay/...) and the
# robustness benchmark (bench/bench_robustness.py). Read by robust_tracker.evaluate.variation and
# robust_tracker.evaluate.metrics. The controllers keep their nominal model and settings: only the
# simulated plant is varied. Units in the comments.

divergence:                  # a run "diverged" when ...
  cross_track_m: 1.0         # m, ... its cross-track error exceeds this ...
  after_s: 15.0              # s, ... at any sample later than this after the trajectory's start

goal:
  near_m: 0.05               # m, final error under which a run "ends near the goal" (for the count
                             #    of goals the controller never declared although it got there)

seed: 20240915               # seed of the Latin hypercube and of every draw's slip / odometry noise

# Joint draws: a Latin hypercube over these ranges, [low, high] each.
family:
  draws: 120                 # number of joint draws (each on every built-in trajectory, every controller)
  noise_free_every: 2        # every 2nd draw (odd index) has no slip and no odometry noise, so that
                             #    missed goals can be counted on noise-free runs; the others get the
                             #    drawn slip and the robot file's odometry noise (0: no noise-free draws)
  lag_s: [0.2, 0.8]          # s, velocity-lag time constant of V and W
  delay_s: [0.0, 0.2]        # s, pure transport delay of the commands
  v_scale: [0.9, 1.1]        # applied V per commanded V (wheel-radius error)
  w_scale: [0.85, 1.15]      # applied W per commanded W (track-width error)
  slip: [0.0, 0.1]           # std of the multiplicative slip on applied V and W (noisy draws only)
  start_offset_m: [0.0, 0.3] # m, distance of the start from the trajectory's initial pose (any direction)
  start_turn_rad: [-0.5236, 0.5236]  # rad (+-30 deg), start heading minus the initial pose's

# One-factor sweeps around the nominal plant: each value alone, the rest nominal.
sweeps:
  lag_s: [0.2, 0.3, 0.6, 0.8]                 # s
  delay_s: [0.05, 0.1, 0.13, 0.2]             # s
  v_scale: [0.9, 0.95, 1.05, 1.1]             # 1
  w_scale: [0.85, 0.92, 1.08, 1.15]           # 1
  slip: [0.05, 0.1]                           # 1 (std)
  odometry_noise: [true]                      # the robot file's odometry noise alone
  start_offset: [[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, -0.3, 0.0],
                 [0.0, 0.0, 0.5236], [0.0, 0.0, -0.5236]]   # [m forward, m left, rad turned]

# --quick: the same ranges, fewer draws, and only each sweep's extreme values.
quick:
  draws: 40                  # joint draws
  sweeps:
    lag_s: [0.2, 0.8]
    delay_s: [0.1, 0.2]
    v_scale: [0.9, 1.1]
    w_scale: [0.85, 1.15]
    slip: [0.1]
    odometry_noise: [true]
    start_offset: [[0.0, 0.3, 0.0], [0.0, 0.0, 0.5236]]
