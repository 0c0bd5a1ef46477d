"""The simulated plant: the robot's limits (:mod:`.robot`), the kinematic Pioneer behind its
velocity lag (:mod:`.simulator`), the laser ray-caster (:mod:`.laser`), and a world of N robots
seeing each other with their lasers (:mod:`.multi_robot`). Imports ``config`` and
``reference``; knows nothing of the controllers."""
