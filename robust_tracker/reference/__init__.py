"""References: trajectories and paths (the :class:`.trajectories.Trajectory` type every later
stage uses), projection onto them, angle arithmetic. Imports only ``config``."""
