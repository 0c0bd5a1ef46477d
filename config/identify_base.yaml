# Thresholds and search ranges of `identify_base BAG` (robust_tracker/bags/identify_base.py) and
# of its fitting core robust_tracker.sim.identification. Units in the comments.
#
# The model fitted per channel (V and W) is the simulator's velocity loop without its rate limit:
#   measured(t) = gain * [1 / (tau s + 1)] command(t - delay)
# with the commands held between messages (zero before the first one) and, for
# odometry.velocity: mean, each odometry sample the mean of that over the interval since the
# previous sample (encoder-increment odometry; robust_tracker.sim.simulator.velocity_lag_response).
identify_base:
  excitation:
    # A command change of at least this much counts as excitation [m/s for V, rad/s for W]:
    # smaller steps are within the noise of ordinary wheel odometry.
    min_step_linear: 0.05           # [m/s]
    min_step_angular: 0.1           # [rad/s]
    # Command changes closer together than this form one excitation (a ramp is many small
    # steps; teleop repeats its last command) [s].
    merge_gap: 0.5
    # A segment runs from the start of an excitation to the next one, at most this long [s]
    # (a continuously changing command is cut into pieces of this length).
    max_segment: 8.0
    # Odometry samples a segment needs to be fitted on its own [-].
    min_segment_samples: 6
    # Excited segments each channel needs, or the bag is refused [-] (the spread across
    # segments is the fit's confidence figure; one segment has none).
    min_segments: 2
  odometry:
    # Median odometry rate below which the bag is refused [Hz]: the lag of a base (tenths of a
    # second) cannot be resolved from slower samples.
    min_rate: 4.0
    # An odometry gap longer than this inside a segment drops that segment [s].
    max_gap: 1.0
    # How the odometry's twist relates to the wheels: 'mean' = the mean velocity over the
    # interval since the previous sample (encoder increments, what diff_drive_controller and
    # most drivers report); 'instantaneous' = the velocity at the stamp.
    velocity: mean
    # Where the measured velocity comes from: 'twist' (the Odometry twist), 'pose' (differences
    # of consecutive poses: interval means by construction), or 'auto' (the twist, unless it is
    # zero throughout while the pose moves more than pose_motion).
    velocity_source: auto
    pose_motion: 0.05               # [m]
  commands:
    # A cmd_vel gap longer than this while the held command is not zero ends the segment
    # there [s]: the base's own command timeout may have stopped it, which the model cannot know.
    max_gap: 1.0
  fit:
    # Search ranges of the time constant tau and the delay [s]: a coarse grid of coarse_step,
    # refined around the best point down to resolution.
    max_time_constant: 2.0          # [s]
    max_delay: 1.0                  # [s]
    coarse_step: 0.05               # [s]
    resolution: 0.001               # [s]
    # History before a segment that the model replays (older commands are taken as held
    # since long before) [s]; at 10 tau the error is below e^-10 of a step.
    history: 20.0
    # Refusals after the fit: a steady gain below min_gain (the base did not follow cmd_vel),
    # a residual RMS above max_relative_rms of the median step (the model does not explain the
    # odometry), or tau / delay on the upper end of the search range.
    min_gain: 0.2                   # [-]
    max_relative_rms: 0.5           # [-]
  limits:
    # Observed acceleration: the velocity change between odometry samples at least this far
    # apart over their distance in time [s] (noise on single samples would divide by one
    # sample period).
    accel_window: 0.2
    # The odometry velocity is taken through a running median of this many samples first (odd;
    # 1 = none): one noisy sample is not a speed the base reached [-].
    median_samples: 3
  robot_file:
    # How the written robot file folds the transport delay (see the module docstring of
    # robust_tracker.bags.identify_base):
    #   true  velocity_time_constant = the lag-only fit (delay held at 0: tau absorbs the dead
    #         time, the convention of config/pioneer2dx.yaml), command_delay = 0;
    #   false velocity_time_constant = tau, command_delay = delay of the free fit.
    fold_delay: true
    # velocity_time_constant written is at least this [s] (the robot loader needs tau > 0).
    min_time_constant: 0.01
  # A recording plan of steps and turns: what bench/bench_identify.py and the tests drive a
  # simulated base through, and a plan to drive your own base through (teleop or a script):
  # each (V, W) pair held `hold` seconds, from rest, back to rest at the end. The robot file's
  # speed limits are the fastest the recording shows, so the plan climbs to the speeds the
  # tracker may use (here the Pioneer's 1.0 m/s and 2.6 rad/s) in steps that stay below the
  # acceleration limit times the lag (0.2 m/s, 0.7 rad/s: the Pioneer's 0.3 m/s^2 and
  # 1.75 rad/s^2 at tau = 0.8 s), where the fitted model (no rate limit) holds.
  recording_plan:
    linear: [0.2, 0.4, 0.6, 0.8, 1.0, 0.8, 0.6, 0.4, 0.2, 0.0,
             0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
             0.2, 0.2, 0.0]                                                   # [m/s]
    angular: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
              0.7, 1.4, 2.1, 2.6, 2.1, 1.4, 0.7, 0.0, -0.7, -1.4, -2.1, -2.6, -2.1, -1.4, -0.7, 0.0,
              0.7, -0.7, 0.0]                                                 # [rad/s]
    hold: 4.0                       # [s] per pair: several time constants
    command_rate: 10.0              # [Hz] cmd_vel
    odometry_rate: 20.0             # [Hz] of the simulated odometry
    odometry_noise: [0.005, 0.01]   # [m/s, rad/s] std of the simulated odometry's velocity noise
