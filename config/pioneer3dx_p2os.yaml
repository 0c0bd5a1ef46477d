# A real Pioneer 3-DX on the p2os driver: the free fit of `identify_base` on three recordings
# (keyboard teleop, 112-146 s each), the same on all three: velocity lag 0.53-0.65 s plus a
# transport delay of 0.19-0.20 s, V gain 0.86-0.96, W gain 0.85-0.91, |dV/dt| <= 0.39 m/s^2,
# |W| <= 0.94 rad/s, V <= 0.5 m/s. This file keeps the delay apart (the identify_base default
# folds it into a 0.81-0.95 s lag): the tracker's preview plans with both.
# Units in the comments; read by robust_tracker.sim.robot.load_robot_limits.
robot:
  name: pioneer3dx_p2os
  max_linear_velocity: 0.5        # m/s, the largest |V| seen (identify_base: a lower bound)
  max_angular_velocity: 0.94      # rad/s, the largest |W| seen
  max_linear_acceleration: 0.39   # m/s^2, the largest |dV/dt| seen
  max_angular_acceleration: 1.745 # rad/s^2 = 100 deg/s^2: not in the identified figures; the
                                  #   Pioneer family's operating default RotAccel (as pioneer2dx.yaml)
  velocity_time_constant: 0.654   # s, free fit: tau (with the delay below)
  command_delay: 0.189            # s, free fit: transport delay
  # Applied V, W = gain x command (the limits above are on the command and scale with it, so
  # the simulated base delivers at most 0.91 x 0.5 m/s: the seen figures are lower bounds
  # anyway). The midpoints of the three fits' ranges (V 0.86-0.96, W 0.85-0.91): the model is
  # then within 5.5 % (V) and 3.4 % (W) of every recording, well inside the H-infinity design's
  # gain family (config/design_robot.yaml margins: 10 % and 15 %).
  linear_gain: 0.91               # -
  angular_gain: 0.88              # -
  command_timeout: 0.5            # s, from pioneer2dx.yaml (not identifiable)
  wheel_base: 0.33                # m, from pioneer2dx.yaml (not identifiable)
  footprint_radius: 0.25          # m, from pioneer2dx.yaml (not identifiable)

# Assumed wheel-odometry errors, from pioneer2dx.yaml (not identified).
odometry_noise:
  distance_sigma: 0.01              # m / sqrt(m)
  rotation_sigma: 0.02              # rad / sqrt(rad)
  rotation_per_distance_sigma: 0.01 # rad / sqrt(m)
  heading_drift: 0.0017             # rad / m
