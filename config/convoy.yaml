# Convoy of robots, each following the one ahead with its own laser (issue 14; the seed paper's
# future work, Sect. 7, built from its leader following of Sect. 6.1). Read by
# robust_tracker.evaluate.convoy.load_convoy_config(). Distances in m, times in s, speeds in m/s.
# The distance kept is leader_follower.yaml's reference.follow_distance (1.0 m).

convoy:
  robots: 3                     # -, robot_0 (tracks the path) + followers robot_1 ... robot_{n-1}
  trajectory: figure_eight_step # built-in of robot_0's reference (trajectories.yaml: the figure-eight
                                #    at 0.2 m/s stepping to 0.3 m/s at 20 s)
  spacing: 0.8                  # m, start column: robot k starts k * spacing behind robot 0
  reference_delay: 4.0          # s, from the reference's publication to its first point
                                #    (followers' nodes up and scanning before robot 0 moves)
  hold_after_end: 5.0           # s, the run continues this long after the reference's last point
  rooms:                        # m, [x_min, y_min, x_max, y_max] of the walls around each trajectory's convoy
                                #    (the simulator's walls; a trajectory not listed runs in open space). A
                                #    real lidar's beam without a return says nothing (docs/leader_following.md),
                                #    so where a slow robot's side faces were learnt and no wall lies within
                                #    range behind them, no later beam clears them and they ghost the robot
                                #    that drives along that path: on the figure-eight in open space robot_2's
                                #    ratio was 1.5-5.7 (cooperative); in this 10 x 10 m lab 0.8-1.0
    figure_eight_step: [-5.0, -5.0, 5.0, 5.0]

metrics:
  band: 0.15                    # m, the target: |spacing - follow_distance| <= band once caught up
  catch_up_tolerance: 0.05      # m, a follower has caught up the first time, after it started
                                #    moving, that its spacing is within this of follow_distance
  start_motion: 0.05            # m, a follower has started moving once this far from its start
  wrong_target_distance: 0.5    # m, a leader estimate farther than this from the predecessor's true
                                #    centre (or nearer another robot) is a wrong-target scan
                                #    (half the spacing: a wrong robot is ~1 m away)
  speed_step_min: 0.05          # m/s, smallest jump in the reference's path speed taken as the step
  step_window: 8.0              # s after the leader's speed step over which peak spacing errors are taken:
                                #    the step's transient (a follower's reference takes the new speed
                                #    within ~3 s: estimate, 2 s horizon, 0.46 s lag), ending before the
                                #    last follower reaches the figure-eight's crossing, whose laser
                                #    occlusions disturb the spacing on their own

# The link-loss scenario (bench_convoy.py --link-loss, the DDS test): every follower hears nothing
# from its predecessor (odometry, velocity command) for `duration` s, from `before_step` s before
# robot 0's speed step; each falls back to laser-only with a string-stable time headway.
link_loss:
  before_step: 1.0              # s, the loss starts this long before the speed step ...
  duration: 5.0                 # s, ... and lasts this long (the issue's 5 s)
  recovery: 10.0                # s, the target: every spacing back within the band this long after
                                #    the link's return
  min_spacing: 0.5              # m, the target: no follower ever nearer its predecessor than this
