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
