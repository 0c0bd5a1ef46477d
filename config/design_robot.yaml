# How `design_controller --robot ROBOT.yaml` turns a robot file (config/pioneer2dx.yaml's format,
# e.g. one written by `identify_base`) into a design (robust_tracker.design.synthesis
# .robot_design_config):
#   design_controller --robot my_robot.yaml --output my_controller.yaml
# The design is `base` with the base's own model put in: G11 behind the robot's
# velocity_time_constant (and its command_delay as a Pade term when it has one), and the plant
# family the sampled loop must be stable over, before a controller is written, set around that
# model by the margins below (widened to the spread across segments the identification found).
robot_design:
  # The design the robot's model goes into (weights, operating point, grids, T0): the Pioneer's
  # lag-aware robust design, a name in config/ or a path (--config overrides it).
  base: design_robust.yaml
  # Pade order of a nominal command_delay > 0 in G11 [-].
  pade_order: 1
  margins:
    # The family's lag is tau (1 -/+ time_constant) [-], widened to the identified range.
    time_constant: 0.3
    # The family's delay is [max(0, d - delay), d + delay] [s], widened to the identified range
    # (a robot file with the delay folded into tau: [0, delay]).
    delay: 0.1
    # The family's input gains are K (1 -/+ margin) around the identified steady gain (1 for a
    # robot file without identification) [-], widened to the identified range.
    linear_gain: 0.1
    angular_gain: 0.15
  # The family's speeds [m/s]: this range, its upper end capped at the robot's
  # max_linear_velocity (the base design holds its family up to 0.5 m/s; above,
  # config/design_robust_fast.yaml's companion design takes over).
  velocity: [0.1, 0.5]
  # Balanced truncation keeps the fewest states (at least the base's reduction.order) whose
  # error bound 2 sum(sigma_i>r) is at most this [-]: the Pioneer's design reduces to 5 states
  # with a bound of 0.613; a slower or faster base may need a sixth state for the same fidelity.
  reduction_error_bound_max: 0.62
  # A robot file from identify_base with the delay folded into tau also carries the free fit
  # (tau and delay, identification.joint): the sampled loop must be stable on that model too,
  # at every family speed and gain corner (Pade of the base's plant_family.pade_order).
  check_free_fit: true
