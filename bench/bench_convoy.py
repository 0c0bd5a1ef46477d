"""The convoy of config/convoy.yaml offline: the same pieces as the DDS demo, one process, no DDS.

    python bench/bench_convoy.py [--seeds 6] [--robots 3] [--distance-mode euclidean|along_track]
                                 [--trajectory line_step]

robot_0's H-infinity tracker follows the convoy's reference (reference_delay after the start);
robot k (k >= 1) sees robot k-1 only through its own simulated laser
(robust_tracker.sim.multi_robot.MultiRobotWorld, every laser seeing the other robots), runs the
leader tracker and the breadcrumb reference on each scan and turns them into its timed reference
with leader_follower_node's own ``follow_trajectory``; its tracker takes each new reference
bumplessly, as tracker_node does. Sampling as in the demo: 100 Hz integration, 10 Hz scans and
control. Prints, per follower and over the seeds (laser noise), the metrics of
robust_tracker.evaluate.convoy (spacing min/mean/max once caught up, wrong-target scans,
string-stability ratio), so a change of the follow logic or the detector can be measured in
seconds before it is tried over DDS (one seed here reproduces the DDS demo's spacing within a
few centimetres).
"""
import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.config import config_path, load_yaml, ros_parameters  # noqa: E402
from robust_tracker.control.hinf import make_hinf_tracker  # noqa: E402
from robust_tracker.evaluate.convoy import (convoy_metrics, exact_follower_demand,  # noqa: E402
                                            load_convoy_config)
from robust_tracker.nodes.leader_follower_node import follow_trajectory  # noqa: E402
from robust_tracker.perception.config import load_leader_follower_config  # noqa: E402
from robust_tracker.perception.follow_reference import (BreadcrumbReference,  # noqa: E402
                                                         LeaderSpeedTrend)
from robust_tracker.perception.leader_tracker import LeaderTracker  # noqa: E402
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory  # noqa: E402
from robust_tracker.sim.laser import load_laser_config  # noqa: E402
from robust_tracker.sim.multi_robot import MultiRobotWorld, RobotSpec, lineup_poses  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402

SIM_STEPS_PER_SAMPLE = 10     # 100 Hz integration per 10 Hz scan / control sample


def node_parameters(distance_mode):
    """leader_follower_node's follow parameters from config/leader_follower_node.yaml."""
    params = ros_parameters(load_yaml(config_path('leader_follower_node.yaml')),
                            'leader_follower_node.yaml')
    chosen = {key: params[key] for key in ('min_leader_speed', 'reference_horizon')}
    chosen['distance_mode'] = distance_mode or params['distance_mode']
    return chosen


def run_convoy(robots, seed, params, trajectory=None):
    """One convoy run (robot 0 on ``trajectory``, default config/convoy.yaml's); returns (names,
    ground-truth rows per robot, estimate rows per follower, robot 0's reference rows)."""
    convoy = load_convoy_config()
    limits, laser = load_robot_limits(), load_laser_config()
    config = load_leader_follower_config()
    path = builtin_trajectory(trajectory or convoy.trajectory)
    delay = convoy.reference_delay
    reference = Trajectory(path.name, path.t - path.t[0] + delay, path.x, path.y, path.theta,
                           timed=True)
    names = convoy.names(robots)
    starts = lineup_poses(path.initial_pose(), robots, convoy.spacing)
    world = MultiRobotWorld([RobotSpec(name, pose) for name, pose in zip(names, starts)],
                            limits, laser)
    trackers = [make_hinf_tracker(limits) for _ in names]
    sample = trackers[0].sample_time
    trackers[0].reset(reference, world.odom_pose(0), delay)
    detectors = [None] + [LeaderTracker(config, laser_mount=laser.mount) for _ in names[1:]]
    crumbs = [None] + [BreadcrumbReference(config) for _ in names[1:]]
    trends = [None] + [LeaderSpeedTrend(config) for _ in names[1:]]
    tracking = [True] + [False] * (robots - 1)
    commands = [(0.0, 0.0)] * robots
    truths = {name: [] for name in names}
    estimates = {name: [] for name in names[1:]}
    rng = np.random.default_rng(seed)
    end = delay + path.duration + convoy.hold_after_end
    while world.time < end:
        now = world.time
        scans = world.scan(rng=rng)
        for i in range(1, robots):
            pose = world.odom_pose(i)
            estimate = detectors[i].update(now, pose, scans[i], laser.angle_min,
                                           laser.angle_increment, laser.range_min,
                                           laser.range_max, laser.angle_max)
            if not estimate.valid:
                crumbs[i].reset()
                trends[i].reset()
                if tracking[i]:          # the empty path: tracker_node stops
                    tracking[i] = False
                    commands[i] = (0.0, 0.0)
                continue
            estimates[names[i]].append((now,) + tuple(estimate.position))
            ref = crumbs[i].update(tuple(estimate.position), pose)
            local = follow_trajectory(crumbs[i], ref, estimate, pose, config, params,
                                      trends[i].update(now, estimate.velocity))
            timed = Trajectory(local.name, local.t + now, local.x, local.y, local.theta,
                               timed=True)
            trackers[i].reset(timed, pose, now, keep_state=tracking[i])
            tracking[i] = True
        for i, name in enumerate(names):
            if tracking[i]:
                commands[i] = trackers[i].step(now, world.odom_pose(i))
            world.command(i, *commands[i])
            x, y, theta = world.state(i)[:3]
            truths[name].append((now, x, y, theta))
        for _ in range(SIM_STEPS_PER_SAMPLE):
            world.step(sample / SIM_STEPS_PER_SAMPLE)
    rows = np.column_stack([reference.t, reference.x, reference.y])
    return names, {k: np.array(v) for k, v in truths.items()}, \
        {k: np.array(v).reshape(-1, 3) for k, v in estimates.items()}, rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=6, help='runs (laser-noise seeds 0..N-1)')
    parser.add_argument('--robots', type=int, default=None, help='default: config/convoy.yaml')
    parser.add_argument('--distance-mode', choices=('euclidean', 'along_track'), default=None)
    parser.add_argument('--trajectory', default=None,
                        help="robot_0's built-in reference (default: config/convoy.yaml's; "
                             "line_step: the same speed step on a straight line)")
    args = parser.parse_args(argv)
    convoy = load_convoy_config()
    robots = args.robots or convoy.robots
    params = node_parameters(args.distance_mode)
    trajectory = args.trajectory or convoy.trajectory
    print('convoy of %d robots on %s, %s following, %d seeds' % (
        robots, trajectory, params['distance_mode'], args.seeds))
    per_follower = {}
    started = time.perf_counter()
    for seed in range(args.seeds):
        names, truths, estimates, reference = run_convoy(robots, seed, params, trajectory)
        result = convoy_metrics(names, truths, estimates, convoy.metrics, reference=reference)
        for follower in result['followers']:
            per_follower.setdefault(follower['name'], []).append(follower)
        print('  seed %d done (%.0f s)' % (seed, time.perf_counter() - started), flush=True)
    band = convoy.metrics.band
    distance = load_leader_follower_config().reference.follow_distance
    print('%-8s %-6s %8s %8s %8s %7s %7s' % ('follower', 'seed', 'min [m]', 'mean [m]', 'max [m]',
                                            'wrong', 'ratio'))
    for name, runs in per_follower.items():
        for seed, f in enumerate(runs):
            ratio = f['string_stability_ratio']
            print('%-8s %-6d %8s %8s %8s %7d %7s' % (
                name, seed, _m(f['spacing_min_m']), _m(f['spacing_mean_m']),
                _m(f['spacing_max_m']), f['wrong_target_scans'],
                '-' if ratio is None or not math.isfinite(ratio) else '%.2f' % ratio))
        within = sum(1 for f in runs if f['max_spacing_error_m'] is not None
                     and f['max_spacing_error_m'] <= band)
        clean = sum(1 for f in runs if f['wrong_target_scans'] == 0)
        print('%-8s runs within %.2f +- %.2f m: %d of %d; without a wrong-target scan: %d of %d'
              % (name, distance, band, within, len(runs), clean, len(runs)))
    limit = load_robot_limits().max_linear_acceleration
    print('What holding exactly %.2f m behind the predecessor on its true track demands (last seed; '
          'max_linear_acceleration %.2f m/s^2):' % (distance, limit))
    delay = convoy.reference_delay
    for k in range(1, len(names)):
        t, speed, accel = exact_follower_demand(truths[names[k - 1]], distance, delay + 5.0,
                                                delay + reference[-1, 0] - reference[0, 0])
        if not accel.size:
            print('  %s: the run is too short to tell' % names[k])
            continue
        over = float(np.mean(np.abs(accel) > limit))
        print('  %s: speed 5-95 %% %.2f..%.2f m/s, |acceleration| 95th percentile %.2f m/s^2, above the '
              'limit %.0f %% of the time' % (names[k], *np.percentile(speed, [5, 95]),
                                             np.percentile(np.abs(accel), 95), 100 * over))
    return 0


def _m(value):
    return '-' if value is None else '%.3f' % value


if __name__ == '__main__':
    sys.exit(main())
