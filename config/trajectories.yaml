# Built-in reference trajectories of robust_tracker.trajectories (seed paper Sect. 6, Figs. 10-12)
# and the defaults of robust_tracker.metrics. Every number carries its unit in the comment.
# Each built-in is tabulated every sample_period seconds (corners of a polyline are always nodes).
sample_period: 0.05              # s, time between tabulated reference points

abrupt:                          # Figs. 10-11: straight legs joined by abrupt heading changes
  speed: 0.2                     # m/s along the path (the paper's experiment runs slowly)
  waypoints:                     # m, [x, y] corners in driving order; turns: +90, +90, +135, +45, +90 deg
    - [0.0, 0.0]
    - [2.0, 0.0]
    - [2.0, 1.5]
    - [0.5, 1.5]
    - [1.5, 0.5]
    - [3.0, 0.5]
    - [3.0, 2.5]

sinusoid:                        # Fig. 12: robot starts at (0, 0), the reference at (1, 1)
  origin: [1.0, 1.0]             # m, first reference point [x, y]
  amplitude: 0.5                 # m, y = origin_y + amplitude * sin(2 pi (x - origin_x) / wavelength)
  wavelength: 3.0                # m
  length_x: 6.0                  # m, extent along x (two periods)
  speed_x: 0.2                   # m/s, constant rate of advance along x (path speed 0.20-0.29 m/s)
  start_pose: [0.0, 0.0, 0.0]    # [m, m, rad], where the robot starts

line_offset:                     # straight line, robot starts beside it
  origin: [0.0, 0.0]             # m, first reference point [x, y]
  heading: 0.0                   # rad, direction of the line
  length: 5.0                    # m
  speed: 0.3                     # m/s
  lateral_offset: 0.5            # m, robot starts this far to the LEFT of the first point (negative: right),
                                 #    facing along the line

circle:                          # counter-clockwise circle starting at its lowest point heading +x
  center: [0.0, 1.0]             # m, [x, y]
  radius: 1.0                    # m
  speed: 0.3                     # m/s
  laps: 1.0                      # turns (1 = once around)

parking:                         # a parking manoeuvre with two cusps (docs/navigation.md): forward, back round
                                 #    a quarter circle into a spot, a short pull forward. Pose headings oppose
                                 #    the travel on the backward legs; one constant speed, so the reference
                                 #    reverses at once at a cusp (a planner stamping poses at a constant speed)
  start: [0.0, 0.0, 0.0]         # [m, m, rad] first pose
  speed: 0.2                     # m/s along the path (the abrupt path's)
  legs:                          # driving order: [direction (1 forward, -1 backwards), length m, heading turn rad]
    - [1, 1.0, 0.0]              # forward 1 m
    - [-1, 0.5, 0.0]             # cusp; back 0.5 m
    - [-1, 0.7853981633974483, -1.5707963267948966]   # backwards round a 0.5 m quarter circle
    - [-1, 0.3, 0.0]             # straight back into the spot (heading -90 deg)
    - [1, 0.2, 0.0]              # cusp; pull forward 0.2 m

figure_eight:                    # lemniscate of Gerono: x = a sin(w t), y = (a / 2) sin(2 w t)
  center: [0.0, 0.0]             # m, [x, y], also the self-crossing point and the start
  half_width: 1.5                # m, a
  period: 50.0                   # s, time of one full figure (path speed up to 0.27 m/s)

figure_eight_step:               # the figure_eight's lemniscate at a constant path speed with one step up
                                 #    (the convoy leader's speed step: string stability, evaluate.convoy)
  center: [0.0, 0.0]             # m, [x, y], self-crossing point and start (heading 45 deg)
  half_width: 1.5                # m, a (9.15 m per figure)
  speed: 0.2                     # m/s, path speed before the step
  speed_step: 0.1                # m/s, added to the path speed at step_time
  step_time: 20.0                # s, time of the step (4 m into the figure)
  laps: 1.0                      # figures driven

line_step:                       # a straight line with the same speed step (the convoy's step response
                                 #    without curvature: bench/bench_convoy.py --trajectory line_step)
  start: [0.0, 0.0]              # m, [x, y]
  heading_deg: 0.0               # deg
  length: 10.0                   # m
  speed: 0.2                     # m/s, path speed before the step
  speed_step: 0.1                # m/s, added to the path speed at step_time
  step_time: 20.0                # s, time of the step (4 m along the line)

stops:                           # a polyline with stops (bench/bench_tracking.py): the reference halts at
                                 #    waypoints and goes on straight or after a turn on the spot
  speed: 0.25                    # m/s along the path between the stops
  waypoints:                     # m, [x, y] in driving order; turns: 0, +90, +135, -135 deg
    - [0.0, 0.0]
    - [1.5, 0.0]
    - [3.0, 0.0]
    - [3.0, 1.5]
    - [1.5, 0.0]
    - [0.0, 1.5]
  dwell: [0.0, 2.0, 3.0, 3.0, 2.0, 0.0]  # s standing still at each waypoint

sharp_corners:                   # a zig-zag of 150 deg turns (bench/bench_tracking.py)
  speed: 0.25                    # m/s along the path
  waypoints:                     # m, [x, y] in driving order; turns +150, -150, +150, -150 deg
    - [0.0, 0.0]
    - [1.5, 0.0]
    - [0.2, 0.75]
    - [1.7, 0.75]
    - [0.4, 1.5]
    - [1.9, 1.5]

projection:                      # robust_tracker.trajectories.project_onto_polyline
  window_m: 1.0                  # m, with a hint: search only this much path ahead of the hint

metrics:                         # robust_tracker.metrics.tracking_metrics
  goal_tolerance: 0.05           # m, "at the goal" radius around the final reference point
