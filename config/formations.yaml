# Formations of robust_tracker.reference.formation (issue 14: the seed paper's Sect. 7 future work)
# and the settings of their feasibility check and slot-error metrics. Units in the comments.
#
# A slot is one robot: its name is the robot's namespace (its tracker listens on <name>/path), its
# offset (along, left) [m] is in the frame of the formation's path: along = ahead of the path
# point along the path's heading, left = to its left. Slot k's reference is the rigid-body point
# p(t) + R(theta(t)) (along, left): the formation keeps its shape on curves.
formations:
  diamond_1m:                    # four robots on the corners of a square of 1 m sides turned 45 deg,
                                 # centred on the path: neighbours 1 m apart, 0.7071 m from the centre
    slots:
      - {name: robot_0, along: 0.7071, left: 0.0}     # m, front
      - {name: robot_1, along: 0.0, left: 0.7071}     # m, left
      - {name: robot_2, along: -0.7071, left: 0.0}    # m, back
      - {name: robot_3, along: 0.0, left: -0.7071}    # m, right
  line_abreast_1m:               # three robots side by side, 1 m apart
    slots:
      - {name: robot_0, along: 0.0, left: 1.0}        # m
      - {name: robot_1, along: 0.0, left: 0.0}        # m
      - {name: robot_2, along: 0.0, left: -1.0}       # m

feasibility:                     # reference.formation.check_feasibility / load_slot_limits
  limit_fraction: 0.9            # -, share of each robot limit (robot file: velocities and
                                 #    accelerations) a slot's reference may use; the rest is the
                                 #    feedback's headroom
  min_forward_speed: 0.0         # m/s, a moving slot's velocity along the formation's heading must
                                 #    exceed this (0: it may never stop or reverse)

metrics:                         # evaluate.formation.slot_error_metrics
  settling_time: 5.0             # s after the path's first point before slot errors count. The robots
                                 #    start on their slots at rest and the built-in paths start at
                                 #    speed: the fastest slot of diamond_1m (0.51 m/s, outer side of the
                                 #    circle) needs 1.7 s at the 0.3 m/s^2 limit to reach its speed and
                                 #    then catches up; offline its slot error falls below 50 mm after
                                 #    about 4 s (bench/bench_formation.py). The final stop at the
                                 #    path's end (it ends at speed too) is inside the window.
