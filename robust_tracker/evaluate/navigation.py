"""The navigation workflows offline: tracker_node's loop with a localiser, cusps and a safety laser.

:func:`run_navigation` drives a :class:`robust_tracker.control.navigation.NavigationTracker` as
tracker_node does (its :class:`~robust_tracker.control.navigation.NavigationInputs`: odometry by
stamp, the map->odom correction, the newest scan) on a one-robot
:class:`~robust_tracker.sim.multi_robot.MultiRobotWorld` (eq. (1) behind the velocity lag, the
laser, the obstacles it collides with), the localiser simulated as pioneer_sim_node does it
(:func:`robust_tracker.sim.localizer.localization_pose`: the map->odom transform
composed with the true pose, plus noise). Everything on one simulated clock: the figures of
bench/bench_navigation.py, deterministic for a seed. No rclpy.
"""
import math
import time
from dataclasses import dataclass

import numpy as np

from ..control.hinf import make_hinf_tracker
from ..control.localization import load_localization_settings
from ..control.navigation import NavigationInputs, NavigationTracker, load_navigation_settings
from ..control.safety import load_safety_settings, scan_points
from .closed_loop import ClosedLoopRun
from ..reference.frames import compose
from ..reference.trajectories import Trajectory
from ..sim.laser import load_laser_config
from ..sim.localizer import localization_pose
from ..sim.multi_robot import MultiRobotWorld, RobotSpec
from ..sim.obstacles import box_gap

FOOTPRINT = (0.44, 0.38)   # m, the simulated Pioneer's body (config/leader_follower.yaml)


@dataclass
class NavigationRun:
    """One run, a row per control sample."""

    times: np.ndarray          # s
    poses: np.ndarray          # (N, 3) true poses, world (odom) frame
    references: np.ndarray     # (N, 3) the reference on the path (as given) the law tracked
    map_poses: np.ndarray      # (N, 3) true poses in the map frame of that sample
    commands: np.ndarray       # (N, 2) V, W
    scales: np.ndarray         # (N,) safety speed scale
    clearance: np.ndarray      # (N,) m between the footprint and the nearest obstacle (inf: none)
    collisions: int            # simulator steps the robot was blocked by an obstacle
    goal_time: float           # s (inf: not reached)
    tracker: NavigationTracker
    step_seconds: np.ndarray   # (N,) CPU time of each sample's control work (inputs and law)

    def as_closed_loop(self):
        """The run as a :class:`.closed_loop.ClosedLoopRun` (the true poses as its odometry),
        e.g. for :func:`.limit.window_rms`."""
        return ClosedLoopRun(self.times, self.poses, self.poses, self.commands,
                             np.zeros(len(self.times)), self.goal_time)


def run_navigation(trajectory, limits, start_pose, offset=None, noise=(0.0, 0.0, 0.0),
                   jumps=(), obstacles=None, safety=False, goal_heading_tolerance=0.0,
                   slowdown_time=2.0, stop_distance=0.2, duration=None, seed=0,
                   lead_time=0.0, substeps=5, hold_time=3.0, navigation_file=None,
                   absorb_at_rate=False, tracker_settings=None):
    """Track ``trajectory`` from the world pose ``start_pose`` as tracker_node would.

    ``offset``: the map->odom transform of a simulated localiser (10 Hz, ``noise`` std of x, y,
    theta); the path is then in the map frame and tracked through the correction. ``jumps``:
    (time, new offset) one-off relocalisation jumps. ``obstacles``: a function of time giving the
    obstacle box rows (or None). ``safety``: the safety stop on the simulated 10 Hz laser.
    Runs until ``hold_time`` after the goal, or ``duration`` [s] (default: the reference's
    duration, or its length at the virtual-time speed, plus 30 s). ``absorb_at_rate``: the
    ablation of :meth:`.control.navigation.NavigationInputs.advance`, a relocalisation absorbed at
    the correction's bounded rate even while the tracker plans. ``tracker_settings``: settings
    of config/tracker.yaml replaced (a dict; an ablation). ``lead_time`` [s]: the odometry and the
    localiser run this long before the path is given, the robot standing (a navigation stack plans
    from a localised pose); those samples are not in the run.
    """
    tracker = NavigationTracker(make_hinf_tracker(limits, **(tracker_settings or {})),
                                load_navigation_settings(navigation_file), goal_heading_tolerance)
    period = tracker.sample_time
    inputs = NavigationInputs(load_localization_settings(navigation_file),
                              load_safety_settings(navigation_file),
                              localizing=offset is not None, scanning=safety)
    laser = load_laser_config()
    obstacle_rows = (lambda _t: None) if obstacles is None else obstacles
    world = MultiRobotWorld([RobotSpec('', tuple(start_pose), FOOTPRINT, laser=safety)], limits,
                            laser if safety else None, obstacles=obstacle_rows(0.0))
    rng = np.random.default_rng(seed)
    jumps = sorted(jumps)
    if duration is None:
        duration = (trajectory.duration if trajectory.timed else
                    trajectory.length / tracker.settings.path_speed) + 30.0
    t0 = float(trajectory.t[0]) - lead_time
    in_map = offset is not None
    samples = int(math.ceil((duration + lead_time) / period)) + 1
    rows = {key: [] for key in ('t', 'pose', 'ref', 'map', 'cmd', 'scale', 'gap', 'cost')}
    goal_time = math.inf
    started = False
    for k in range(samples):
        now = t0 + k * period
        while jumps and jumps[0][0] <= now:
            offset = tuple(jumps.pop(0)[1])
        world.set_obstacles(obstacle_rows(now))
        truth = world.state(0)[:3]
        odom = world.odom_pose(0)
        localization = localization_pose(truth, offset, noise, rng) if in_map else None
        points = None
        if safety:
            ranges = world.scan(rng)[0]
            points = scan_points(ranges, laser.angle_min, laser.angle_increment, laser.range_min,
                                 laser.range_max)
        began = time.thread_time()
        inputs.add_odometry(now, odom)
        if in_map:
            inputs.correction.add_localization(now, localization, now)
            inputs.advance(period, odom, None if absorb_at_rate else tracker)
        if safety:
            inputs.add_scan(now, points)
        if now < float(trajectory.t[0]) - 1e-9:
            world.command(0, 0.0, 0.0)         # no path yet
            for _ in range(substeps):
                world.step(period / substeps)
            continue
        pose = inputs.control_pose(odom, in_map, tracker)
        if not started:
            tracker.reset(trajectory, pose, float(trajectory.t[0]))
            started = True
        scale, _ = inputs.speed_scale(tracker, pose, now, in_map, slowdown_time, stop_distance,
                                      limits)
        v, w = tracker.step(now, pose, scale)
        rows['cost'].append(time.thread_time() - began)
        body = np.concatenate((truth, FOOTPRINT))
        rows['t'].append(now)
        rows['pose'].append(truth)
        rows['ref'].append(tracker.reference_pose(now))
        rows['map'].append(compose(offset, truth) if in_map else truth)
        rows['cmd'].append((v, w))
        rows['scale'].append(scale)
        rows['gap'].append(min((box_gap(body, box) for box in world.obstacles), default=math.inf))
        if tracker.goal_reached and goal_time == math.inf:
            goal_time = now
        if now - goal_time >= hold_time:
            break
        world.command(0, v, w)
        for _ in range(substeps):
            world.step(period / substeps)
    return NavigationRun(np.array(rows['t']), np.array(rows['pose']), np.array(rows['ref']),
                         np.array(rows['map']),
                         np.array(rows['cmd']), np.array(rows['scale']), np.array(rows['gap']),
                         int(world.collisions[0]), goal_time, tracker, np.array(rows['cost']))


def retimed_reference(run, name='retimed'):
    """The timed path an untimed run's virtual-time reference (§1) drew: the reference pose the
    law tracked at every sample (:attr:`NavigationRun.references`, cusp stretches and the turn to
    the goal heading included) at the sample's time, up to the goal (or the run's end). The
    physical limit of an untimed path is the limit of this timing (:mod:`.limit`), and the run's
    RMS is taken against it: what any controller could do given the progress the tracker chose."""
    end = len(run.times) if not math.isfinite(run.goal_time) else \
        int(np.searchsorted(run.times, run.goal_time)) + 1
    references = run.references[:end]
    return Trajectory(name, run.times[:end], references[:, 0], references[:, 1],
                      references[:, 2])
