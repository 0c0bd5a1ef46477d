# Formation-scale built-in trajectories (read by reference.trajectories.builtin_trajectory with
# this file as its config_file; formation_node's trajectories_file, formation_sim.launch.py's
# default). Same builders and units as config/trajectories.yaml.
#
# Why not config/trajectories.yaml's sinusoid: its crests (amplitude 0.5 m, wavelength 3 m) turn on
# a radius of 0.456 m, so any slot more than 0.456 m to the inner side, such as the side robots of
# diamond_1m (0.7071 m), would have to drive backwards there (forward speed v (1 - left kappa) < 0):
# formation_node reports that path as infeasible. The sinusoid below has the same amplitude and a
# 6 m wavelength: radius 1.82 m at the crests.
sample_period: 0.05              # s, time between tabulated reference points

sinusoid:                        # y = origin_y + amplitude sin(2 pi (x - origin_x) / wavelength)
  origin: [0.0, 0.0]             # m, first reference point [x, y] (the formation's centre)
  amplitude: 0.5                 # m
  wavelength: 6.0                # m
  length_x: 6.0                  # m, one period
  speed_x: 0.25                  # m/s along x (path speed 0.25-0.28 m/s), 24 s
  start_pose: [0.0, 0.0, 0.0]    # [m, m, rad] (unused by a formation: every robot starts on its slot)

circle:                          # counter-clockwise, as config/trajectories.yaml's circle
  center: [0.0, 1.0]             # m, [x, y]
  radius: 1.0                    # m: the inner slot of diamond_1m drives a 0.29 m circle
  speed: 0.3                     # m/s
  laps: 1.0                      # turns, 21 s
