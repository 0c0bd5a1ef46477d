"""The convoy of config/convoy.yaml offline: the same pieces as the DDS demo, one process, no DDS.

    python bench/bench_convoy.py [--seeds 6] [--robots 3] [--mode cooperative|laser-only|both]
                                 [--trajectory line_step] [--link-loss] [--latency 0.0]
                                 [--spacing constant|time_headway] [--distance-mode euclidean|along_track]

robot_0's H-infinity tracker follows the convoy's reference (reference_delay after the start);
robot k (k >= 1) sees robot k-1 through its own simulated laser
(robust_tracker.sim.multi_robot.MultiRobotWorld, every laser seeing the other robots), runs the
leader tracker and the breadcrumb reference on each scan and turns them into its timed reference
with leader_follower_node's own ``follow_trajectory`` and ``ConvoyFollower``; its tracker takes
each new reference bumplessly, as tracker_node does. In ``cooperative`` mode each follower also
gets its predecessor's odometry (20 Hz, as pioneer_sim_node publishes it) and velocity command
(10 Hz, the tracker's) as leader_follower_node gets them over DDS; ``--link-loss`` silences both
for every follower for ``link_loss.duration`` s from ``link_loss.start`` s before the speed step
(config/convoy.yaml); ``--latency`` delays every one of those messages. Sampling as in the demo:
100 Hz integration, 10 Hz scans and control.

Prints, per mode, per follower and over the seeds (laser noise), the metrics of
robust_tracker.evaluate.convoy: spacing min/mean/max once caught up, wrong-target scans,
string-stability ratio (and, with --link-loss, the closest approach, the time back in the band
after the link's return and the ratio during the fallback), so a change of the follow logic or
the detector can be measured in seconds before it is tried over DDS.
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
                                            feedforward_delay, headway_bound,
                                            load_convoy_config)
from robust_tracker.nodes.leader_follower_node import follow_trajectory  # noqa: E402
from robust_tracker.perception.config import load_leader_follower_config  # noqa: E402
from robust_tracker.perception.follow_reference import (BreadcrumbReference,  # noqa: E402
                                                         ConvoyFollower, LeaderSpeedTrend)
from robust_tracker.perception.leader_tracker import LeaderTracker  # noqa: E402
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory  # noqa: E402
from robust_tracker.sim.laser import load_laser_config  # noqa: E402
from robust_tracker.sim.multi_robot import MultiRobotWorld, RobotSpec, lineup_poses  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402

SIM_STEPS_PER_SAMPLE = 10     # 100 Hz integration per 10 Hz scan / control sample
ODOM_EVERY = 5                # integration steps between odometry messages (20 Hz, pioneer_sim_node)
MODES = ('cooperative', 'laser-only')


def node_parameters(distance_mode=None, cooperative=True, spacing_policy=None):
    """leader_follower_node's follow parameters from config/leader_follower_node.yaml."""
    params = ros_parameters(load_yaml(config_path('leader_follower_node.yaml')),
                            'leader_follower_node.yaml')
    chosen = {key: params[key] for key in ('min_leader_speed', 'reference_horizon', 'time_headway',
                                           'predecessor_timeout', 'predecessor_max_offset')}
    chosen['distance_mode'] = distance_mode or params['distance_mode']
    chosen['spacing_policy'] = spacing_policy or params['spacing_policy']
    chosen['cooperative'] = bool(cooperative)
    return chosen


def convoy_follower(config, params, limits):
    """The ConvoyFollower leader_follower_node builds from these parameters."""
    return ConvoyFollower(config, cooperative=params['cooperative'], policy=params['spacing_policy'],
                          time_headway=params['time_headway'], timeout=params['predecessor_timeout'],
                          max_offset=params['predecessor_max_offset'],
                          lag=limits.velocity_time_constant,
                          max_acceleration=limits.max_linear_acceleration)


def run_convoy(robots, seed, params, trajectory=None, silent=None, latency=0.0):
    """One convoy run (robot 0 on ``trajectory``, default config/convoy.yaml's); ``silent``:
    (start, end) [s of simulated time] during which no follower hears its predecessor;
    ``latency`` [s]: each of the predecessor's messages arrives this much later. Returns
    a dict: ``names``, ground-truth rows per robot (``truths``), estimate rows per follower
    (``estimates``), robot 0's reference rows (``reference``), per follower the rows (t, gap,
    gap target) of the gap it kept (``gaps``), the rows (t, speed) of the feed-forward speed its
    tracker takes from each new reference (``feedforward``: the reference's speed one
    ``preview`` ahead, as HinfTracker samples it) and the scans it spent in each convoy mode
    (``modes``)."""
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
                            limits, laser, convoy.walls(trajectory or convoy.trajectory))
    trackers = [make_hinf_tracker(limits) for _ in names]
    sample = trackers[0].sample_time
    trackers[0].reset(reference, world.odom_pose(0), delay)
    detectors = [None] + [LeaderTracker(config, laser_mount=laser.mount) for _ in names[1:]]
    crumbs = [None] + [BreadcrumbReference(config) for _ in names[1:]]
    trends = [None] + [LeaderSpeedTrend(config) for _ in names[1:]]
    convoys = [None] + [convoy_follower(config, params, limits) for _ in names[1:]]
    tracking = [True] + [False] * (robots - 1)
    commands = [(0.0, 0.0)] * robots
    truths = {name: [] for name in names}
    estimates = {name: [] for name in names[1:]}
    gaps = {name: [] for name in names[1:]}
    feedforward = {name: [] for name in names[1:]}
    modes = {name: {} for name in names[1:]}
    preview = limits.velocity_time_constant + limits.command_delay
    rng = np.random.default_rng(seed)
    end = delay + path.duration + convoy.hold_after_end

    def heard(now):
        return silent is None or not (silent[0] <= now < silent[1])

    in_flight = []       # (arrival time, the follower's link method, its arguments)

    def send(method, *args):
        in_flight.append((args[0] + latency, method, args))

    def deliver(now):
        while in_flight and in_flight[0][0] <= now + 1e-9:
            _, method, args = in_flight.pop(0)
            method(*args)

    while world.time < end:
        now = world.time
        deliver(now)
        scans = world.scan(rng=rng)
        for i in range(1, robots):
            pose = world.odom_pose(i)
            estimate = detectors[i].update(now, pose, scans[i], laser.angle_min,
                                           laser.angle_increment, laser.range_min,
                                           laser.range_max, laser.angle_max)
            if not estimate.valid:
                crumbs[i].reset()
                trends[i].reset()
                convoys[i].reset()
                if tracking[i]:          # the empty path: tracker_node stops
                    tracking[i] = False
                    commands[i] = (0.0, 0.0)
                continue
            estimates[names[i]].append((now,) + tuple(estimate.position))
            plan = convoys[i].plan(now, estimate.position, world.state(i)[3])
            modes[names[i]][plan.mode] = modes[names[i]].get(plan.mode, 0) + 1
            gaps[names[i]].append((now, plan.gap, plan.gap_target))
            ref = crumbs[i].update(tuple(estimate.position), pose, plan.gap)
            local = follow_trajectory(crumbs[i], ref, estimate, pose, config, params,
                                      trends[i].update(now, estimate.velocity), plan)
            timed = Trajectory(local.name, local.t + now, local.x, local.y, local.theta,
                               timed=True)
            feedforward[names[i]].append((now, float(timed.sample(now + preview)[3])))
            trackers[i].reset(timed, pose, now, keep_state=tracking[i])
            tracking[i] = True
        for i, name in enumerate(names):
            if tracking[i]:
                commands[i] = trackers[i].step(now, world.odom_pose(i))
            world.command(i, *commands[i])
            x, y, theta = world.state(i)[:3]
            truths[name].append((now, x, y, theta))
            if i + 1 < robots and convoys[i + 1].link is not None and heard(now):
                send(convoys[i + 1].link.add_command, now, commands[i][0])
        for step in range(SIM_STEPS_PER_SAMPLE):
            world.step(sample / SIM_STEPS_PER_SAMPLE)
            if (step + 1) % ODOM_EVERY == 0 and heard(world.time):
                for i in range(robots - 1):
                    link = convoys[i + 1].link
                    if link is not None:
                        send(link.add_odometry, world.time, world.odom_pose(i), world.state(i)[3])
            deliver(world.time)
    rows = np.column_stack([reference.t, reference.x, reference.y])
    return {'names': names, 'truths': {k: np.array(v) for k, v in truths.items()},
            'estimates': {k: np.array(v).reshape(-1, 3) for k, v in estimates.items()},
            'reference': rows, 'gaps': {k: np.array(v).reshape(-1, 3) for k, v in gaps.items()},
            'feedforward': {k: np.array(v).reshape(-1, 2) for k, v in feedforward.items()},
            'preview': preview, 'modes': modes}


def link_loss_window(convoy, trajectory):
    """(start, end) [s of simulated time] of the link loss: ``link_loss.start`` s before robot 0's
    speed step, for ``link_loss.duration`` s (config/convoy.yaml)."""
    from robust_tracker.evaluate.convoy import speed_step_time
    path = builtin_trajectory(trajectory)
    step = speed_step_time(np.column_stack([path.t - path.t[0], path.x, path.y]),
                           convoy.metrics.speed_step_min)
    if step is None:
        raise SystemExit('trajectory %s has no speed step: no link-loss scenario' % trajectory)
    start = convoy.reference_delay + step - convoy.link_loss.before_step
    return start, start + convoy.link_loss.duration


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=6, help='runs (laser-noise seeds 0..N-1)')
    parser.add_argument('--robots', type=int, default=None, help='default: config/convoy.yaml')
    parser.add_argument('--mode', choices=MODES + ('both',), default='both',
                        help='cooperative (the predecessor\'s odometry and command over the '
                             'network) or laser-only (default: both)')
    parser.add_argument('--spacing', choices=('constant', 'time_headway'), default=None,
                        help='spacing policy (default: config/leader_follower_node.yaml)')
    parser.add_argument('--distance-mode', choices=('euclidean', 'along_track'), default=None)
    parser.add_argument('--trajectory', default=None,
                        help="robot_0's built-in reference (default: config/convoy.yaml's; "
                             "line_step: the same speed step on a straight line)")
    parser.add_argument('--link-loss', action='store_true',
                        help='every follower hears nothing from its predecessor for '
                             'link_loss.duration s around the speed step (config/convoy.yaml)')
    parser.add_argument('--latency', type=float, default=0.0,
                        help='extra delay [s] of every message from the predecessor (network)')
    args = parser.parse_args(argv)
    convoy = load_convoy_config()
    robots = args.robots or convoy.robots
    trajectory = args.trajectory or convoy.trajectory
    modes = MODES if args.mode == 'both' else (args.mode,)
    silent = link_loss_window(convoy, trajectory) if args.link_loss else None
    distance = load_leader_follower_config().reference.follow_distance
    band = convoy.metrics.band
    for mode in modes:
        params = node_parameters(args.distance_mode, mode == 'cooperative', args.spacing)
        print('convoy of %d robots on %s, %s, %s following, %s spacing, %d seeds%s%s' % (
            robots, trajectory, mode, params['distance_mode'], params['spacing_policy'], args.seeds,
            '' if silent is None else ', every link silent %.1f-%.1f s' % silent,
            '' if not args.latency else ', link latency %.2f s' % args.latency), flush=True)
        per_follower, started, run = {}, time.perf_counter(), None
        for seed in range(args.seeds):
            run = run_convoy(robots, seed, params, trajectory, silent, args.latency)
            result = convoy_metrics(run['names'], run['truths'], run['estimates'], convoy.metrics,
                                    reference=run['reference'],
                                    gaps={k: v[:, :2] for k, v in run['gaps'].items()},
                                    link_loss=silent)
            step = result['speed_step_s']
            for follower in result['followers']:
                follower['modes'] = run['modes'][follower['name']]
                follower['delay'] = None if step is None else feedforward_delay(
                    run['feedforward'][follower['name']], run['truths'][follower['predecessor']],
                    run['preview'], step - 2.0, step + 6.0)
                per_follower.setdefault(follower['name'], []).append(follower)
        print('  %d runs in %.0f s' % (args.seeds, time.perf_counter() - started))
        print_table(per_follower, distance, band, silent is not None)
        heading = np.unwrap(np.arctan2(np.diff(run['reference'][:, 2]),
                                       np.diff(run['reference'][:, 1])))
        if np.ptp(heading) < 1e-6:      # the feed-forward delay is only defined on a straight line
            print_headway(per_follower, run['preview'])
    if run is not None:
        print_demand(run, convoy, distance)
    return 0


def print_table(per_follower, distance, band, link_loss):
    """Per follower and seed: spacing, wrong-target scans, ratio (and the link-loss figures);
    then the counts against the targets."""
    head = '%-8s %-5s %8s %8s %8s %6s %6s' % ('follower', 'seed', 'min [m]', 'mean [m]', 'max [m]',
                                             'wrong', 'ratio')
    if link_loss:
        head += ' %8s %7s %7s' % ('closest', 'back[s]', 'fb.rat')
    print(head + '  modes (scans)')
    for name, runs in per_follower.items():
        for seed, f in enumerate(runs):
            line = '%-8s %-5d %8s %8s %8s %6d %6s' % (
                name, seed, _m(f['spacing_min_m']), _m(f['spacing_mean_m']),
                _m(f['spacing_max_m']), f['wrong_target_scans'], _r(f['string_stability_ratio']))
            if link_loss:
                line += ' %8s %7s %7s' % (_m(f['closest_m']), _m(f['back_in_band_s'], 1),
                                          _r(f['fallback_ratio']))
            print(line + '  ' + ', '.join('%s %d' % item for item in sorted(f['modes'].items())))
        within = sum(1 for f in runs if f['max_spacing_error_m'] is not None
                     and f['max_spacing_error_m'] <= band)
        clean = sum(1 for f in runs if f['wrong_target_scans'] == 0)
        ratios = [f['string_stability_ratio'] for f in runs if f['string_stability_ratio'] is not None]
        summary = ('%-8s within %.2f +- %.2f m: %d of %d; no wrong-target scan: %d of %d'
                   % (name, distance, band, within, len(runs), clean, len(runs)))
        if ratios:
            summary += '; ratio <= 1: %d of %d (max %.2f)' % (
                sum(1 for r in ratios if r <= 1.0), len(ratios), max(ratios))
        if link_loss:
            fallback = [f['fallback_ratio'] for f in runs if f['fallback_ratio'] is not None]
            summary += '; closest %.3f m; back in band after %s s' % (
                min(f['closest_m'] for f in runs),
                _m(max((f['back_in_band_s'] for f in runs if f['back_in_band_s'] is not None),
                       default=None), 1))
            if fallback:
                summary += '; fallback ratio <= 1: %d of %d (max %.2f)' % (
                    sum(1 for r in fallback if r <= 1.0), len(fallback), max(fallback))
        print(summary)


def print_headway(per_follower, preview):
    """Per follower: the delay of its feed-forward speed behind its predecessor's true speed
    around the step (evaluate.convoy.feedforward_delay; on a straight line, where the point at
    the follow distance moves as the predecessor does) and the time headway it implies
    (headway_bound, docs/convoy.md)."""
    lag = load_robot_limits().velocity_time_constant
    for name, runs in per_follower.items():
        delays = [f['delay'] for f in runs if f['delay'] is not None]
        if delays:
            print('%-8s feed-forward delay behind the predecessor %.2f..%.2f s (median %.2f): '
                  'string-stable time headway >= %.2f s (lag %.2f s, preview %.2f s)' % (
                      name, min(delays), max(delays), float(np.median(delays)),
                      headway_bound(lag, max(delays), preview), lag, preview))


def print_demand(run, convoy, distance):
    """What holding exactly ``distance`` behind each predecessor's true track demands (last run)."""
    limit = load_robot_limits().max_linear_acceleration
    print('What holding exactly %.2f m behind the predecessor on its true track demands (last run; '
          'max_linear_acceleration %.2f m/s^2):' % (distance, limit))
    names, truths, reference = run['names'], run['truths'], run['reference']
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


def _m(value, digits=3):
    return '-' if value is None else '%.*f' % (digits, value)


def _r(value):
    return '-' if value is None or not math.isfinite(value) else '%.2f' % value


if __name__ == '__main__':
    sys.exit(main())
