"""The navigation workflows (docs/navigation.md) offline: map frame, relocalisation, parking, safety.

    python bench/bench_navigation.py [--seeds 5] [--no-limit] [--robot YAML] [--parking]

Every figure comes from robust_tracker.evaluate.navigation.run_navigation: tracker_node's loop
(NavigationTracker with its NavigationInputs) on the Pioneer simulator with its laser, the
localiser simulated as pioneer_sim_node does it, all on one clock (deterministic per seed).
Prints one table per workflow:

1. map frame: the abrupt path in a map frame offset by (1 m, 0, 0.3 rad) from odom, AMCL-like
   localisation noise (2 cm, 2 cm, 0.01 rad at 10 Hz), against the same path in the odom frame:
   the path given with the localiser's first fix, and 1 s after it (as a planner gives a path from a
   localised pose);
2. relocalisation: a 0.2 m jump of the map->odom transform 12 s into a 0.2 m/s line (across,
   along and diagonal to it), timed and untimed (planned along a timing of its own from where
   its virtual-time reference is): the correction taken at once with the plan moved (shipped)
   and at its bounded rate (ablation); how long until the true error (untimed: the distance
   from the line) stays under 2 cm, the largest command change per sample during it
   against the acceleration limits, and the CPU time of each control period over the run
   (inputs and law: the 99th percentile, and the largest, on an untimed path the sample that
   gives it its timing);
3. parking (config/trajectories.yaml parking: two cusps, backwards round a quarter circle),
   timed and untimed, with goal_heading_tolerance 0.02 rad: the largest distance from the path,
   the RMS against the physical limit (robust_tracker.evaluate.limit, the optimiser free to
   command V < 0; untimed: both against the timing its reference drew,
   evaluate.navigation.retimed_reference; the ablations: the plan's heading left free where
   the path has ended (end_heading_weight 0), and the virtual-time reference with the 'lag'
   feed-forward instead of the preview along the path's own timing), final heading error,
   the largest heading deviation from the path (a spin at a cusp would show here);
4. safety stop: a 0.3 m box on a line path (timed and untimed), removed at 30 s, and a 0.4 m
   person crossing the path at 0.2 m/s: the smallest gap between the footprint and the obstacle,
   collisions, and how soon the robot moves again once the way is clear;
5. unchanged: the H-infinity tracker alone against the navigation tracker on every built-in
   (no new parameter set): the RMS errors must be identical.
"""
import argparse
import dataclasses
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.config import config_path  # noqa: E402
from robust_tracker.control.hinf import load_tracker_settings, make_hinf_tracker  # noqa: E402
from robust_tracker.control.navigation import NavigationTracker, load_navigation_settings  # noqa: E402
from robust_tracker.evaluate.closed_loop import evaluate, run_closed_loop, run_metrics  # noqa: E402
from robust_tracker.evaluate.limit import physical_limit, window_rms  # noqa: E402
from robust_tracker.evaluate.metrics import tracking_metrics  # noqa: E402
from robust_tracker.evaluate.navigation import retimed_reference, run_navigation  # noqa: E402
from robust_tracker.reference.cusps import split_at_cusps  # noqa: E402
from robust_tracker.reference.frames import compose, inverse  # noqa: E402
from robust_tracker.reference.trajectories import (BUILTIN_TRAJECTORIES, Trajectory,  # noqa: E402
                                                   builtin_trajectory)
from robust_tracker.sim.obstacles import obstacle_rows  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402

OFFSET = (1.0, 0.0, 0.3)            # m, m, rad: map->odom of the map-frame workflow
NOISE = (0.02, 0.02, 0.01)          # m, m, rad: AMCL-like localisation noise
LOCALISED = 1.0                     # s the localiser runs before the path of table 1's last rows
JUMP = 0.2                          # m
JUMP_TIME = 12.0                    # s into the line
SETTLE = 0.02                       # m
TURN_TOLERANCE = 0.02               # rad, goal_heading_tolerance of the parking runs
STOP_DISTANCE = 0.2                 # m, tracker_node's default
REMOVAL = 30.0                      # s, the box is removed


def line(length=6.0, speed=0.2, timed=True):
    """A straight path along +x from the origin (headings 0)."""
    x = np.arange(0.0, length + 1e-9, 0.05)
    if timed:
        return Trajectory('line', x / speed, x, np.zeros(x.size), np.zeros(x.size))
    return Trajectory.from_path('line', x, np.zeros(x.size), np.zeros(x.size))


def settle_time(times, errors, since, band, window=10.0):
    """Seconds after ``since`` until ``errors`` stays below ``band`` for the rest of ``window``
    seconds (inf: not by then)."""
    after = (times >= since) & (times <= since + window)
    bad = np.flatnonzero(errors[after] >= band)
    if not bad.size:
        return 0.0
    if bad[-1] + 1 >= np.count_nonzero(after):
        return math.inf
    return float(times[after][bad[-1] + 1] - since)


def window_metrics(run, trajectory, hold=5.0):
    """tracking_metrics of a run's map-frame poses over the reference and ``hold`` s more (the
    physical limit's window: a run that declares its goal later does not average in more
    samples at rest)."""
    inside = run.times <= float(trajectory.t[-1]) + hold + 1e-9
    return tracking_metrics(run.times[inside], run.map_poses[inside, 0],
                            run.map_poses[inside, 1], trajectory)


def map_frame(limits, seeds):
    trajectory = builtin_trajectory('abrupt')
    odom = run_navigation(trajectory, limits, trajectory.initial_pose(), hold_time=5.0)
    base = window_metrics(odom, trajectory)
    start = compose(inverse(OFFSET), trajectory.initial_pose())
    rows, later = [], []
    for seed in range(seeds):
        for lead, kept in ((0.0, rows), (LOCALISED, later)):
            run = run_navigation(trajectory, limits, start, offset=OFFSET, noise=NOISE, seed=seed,
                                 hold_time=5.0, lead_time=lead)
            kept.append(window_metrics(run, trajectory))
            kept[-1]['goal'] = run.goal_time
    print('\n1. map frame: abrupt path, map->odom (1 m, 0, 0.3 rad), noise 2 cm / 0.01 rad, '
          '%d seeds' % seeds)
    print('(RMS over the reference + 5 s)')
    print('| | RMS position [mm] | ratio to odom | RMS cross-track [mm] | ratio to odom | goal [s] |')
    print('|---|---|---|---|---|---|')
    print('| odom frame | %.1f | 1 | %.1f | 1 | %.1f |' % (
        1e3 * base['rms_position_error_m'], 1e3 * base['rms_cross_track_error_m'],
        odom.goal_time))
    for label, kept in (('map frame', rows), ('map frame, the path %g s after the localiser started' % LOCALISED,
                                                later)):
        for name, pick in (('mean', np.mean), ('worst', np.max)):
            pos = pick([r['rms_position_error_m'] for r in kept])
            cross = pick([r['rms_cross_track_error_m'] for r in kept])
            print('| %s, %s | %.1f | %.3f | %.1f | %.3f | %.1f |' % (
                label, name, 1e3 * pos, pos / base['rms_position_error_m'], 1e3 * cross,
                cross / base['rms_cross_track_error_m'], pick([r['goal'] for r in kept])))


def relocalisation(limits, seeds):
    print('\n2. relocalisation: a %.1f m jump of map->odom %.0f s into a 0.2 m/s line, %d seeds; '
          'acceleration limits %.2f m/s^2, %.2f rad/s^2' % (
              JUMP, JUMP_TIME, seeds, limits.max_linear_acceleration,
              limits.max_angular_acceleration))
    print('| path | jump | relocalisation absorbed | under 2 cm for good after [s] (per seed, '
          'within 10 s) | largest abs(dV)/T0 [m/s^2] | largest abs(dW)/T0 [rad/s^2] | before the '
          'jump: abs(dV)/T0, abs(dW)/T0 | CPU per period: p99, largest [ms] |')
    print('|---|---|---|---|---|---|---|---|')
    jumps = (('across', (0.0, JUMP)), ('along', (JUMP, 0.0)),
             ('diagonal', (JUMP / math.sqrt(2), JUMP / math.sqrt(2))))
    # the plan moved with the correction taken at once (shipped), against the correction's
    # bounded rate (the ablation); an untimed path is planned along a timing of its own from
    # where its virtual-time reference is
    ways = {'timed': (('at once, the plan moved', False), ('at the bounded rate (ablation)', True)),
            'untimed': (('at once, timed from its reference', False),
                        ('at the bounded rate (ablation)', True))}
    cases = [(kind, label, shift, way, at_rate) for kind in ('timed', 'untimed')
             for label, shift in jumps for way, at_rate in ways[kind]]
    for kind, label, (dx, dy), way, at_rate in cases:
        path = line(timed=kind == 'timed')
        start = compose(inverse(OFFSET), path.initial_pose())
        jumped = (OFFSET[0] + dx, OFFSET[1] + dy, OFFSET[2])
        settles, dv, dw, dv0, dw0, cost = [], [], [], [], [], []
        for seed in range(seeds):
            run = run_navigation(path, limits, start, offset=OFFSET, noise=NOISE,
                                 jumps=[(JUMP_TIME, jumped)], seed=seed, absorb_at_rate=at_rate)
            if path.timed:
                xr, yr, _, _, _ = path.sample(run.times)
                error = np.hypot(run.map_poses[:, 0] - xr, run.map_poses[:, 1] - yr)
            else:                       # an untimed path: the distance from the line
                error = np.abs(run.map_poses[:, 1])
            settles.append(settle_time(run.times, error, JUMP_TIME, SETTLE))
            rate = np.abs(np.diff(run.commands, axis=0)) / 0.1
            during = (run.times[1:] > JUMP_TIME - 0.5) & (run.times[1:] < JUMP_TIME + 6.0)
            before = (run.times[1:] > JUMP_TIME - 6.0) & (run.times[1:] < JUMP_TIME - 0.5)
            dv.append(rate[during, 0].max())
            dw.append(rate[during, 1].max())
            dv0.append(rate[before, 0].max())
            dw0.append(rate[before, 1].max())
            cost.append(run.step_seconds)
        cost = 1e3 * np.concatenate(cost)
        print('| %s | %s | %s | %s | %.2f | %.2f | %.2f, %.2f | %.2f, %.2f |' % (
            kind, label, way, ', '.join('%.1f' % s for s in settles), max(dv), max(dw),
            max(dv0), max(dw0), np.percentile(cost, 99), cost.max()), flush=True)


def parking(limits, with_limit):
    timed = builtin_trajectory('parking')
    untimed = Trajectory.from_path('parking', timed.x, timed.y, timed.theta)
    final = timed.final_pose()
    cusps = [piece.trajectory.final_pose()[:2] for piece in split_at_cusps(timed)[:-1]]
    print('\n3. parking: %.2f m, %d cusps, goal_heading_tolerance %.2f rad' % (
        timed.length, len(cusps), TURN_TOLERANCE))
    print('| path | largest distance from the path [mm] | RMS [mm] | physical limit [mm] | '
          'ratio | final position error [mm] | final heading error [rad] | largest heading '
          'deviation within 0.3 m of a cusp [rad] | goal [s] |')
    print('|---|---|---|---|---|---|---|---|---|')
    free_heading = {'preview': dataclasses.replace(load_tracker_settings().preview, end_heading_weight=0.0)}
    for label, path, settings in (
            ('timed', timed, None), ('untimed', untimed, None),
            ('untimed, end heading free (ablation)', untimed, free_heading),
            ('untimed, feedforward lag (ablation)', untimed, {'feedforward': 'lag'})):
        run = run_navigation(path, limits, path.initial_pose(),
                             goal_heading_tolerance=TURN_TOLERANCE, tracker_settings=settings)
        _, distance, segment, _, _ = path.project(run.poses[:, 0], run.poses[:, 1])
        deviation = np.abs(np.angle(np.exp(1j * (run.poses[:, 2] - path.headings[segment]))))
        near = np.zeros(len(run.times), dtype=bool)
        for x, y in cusps:
            near |= np.hypot(run.poses[:, 0] - x, run.poses[:, 1] - y) < 0.3
        heading = abs(math.remainder(run.poses[-1, 2] - final[2], 2.0 * math.pi))
        position = math.hypot(run.poses[-1, 0] - final[0], run.poses[-1, 1] - final[1])
        # an untimed path: against the timing its virtual-time reference drew, and that
        # timing's limit
        reference = path if path.timed else retimed_reference(run, 'parking_untimed')
        rms = window_rms(run.as_closed_loop(), reference)
        limit = ratio = math.nan
        if with_limit:
            limit = physical_limit(reference, limits, [run.commands]).rms_position_error_m
            ratio = rms / limit
        print('| %s | %.1f | %s | %s | %s | %.1f | %.4f | %.3f | %.1f |' % (
            label, 1e3 * distance.max(), '%.1f' % (1e3 * rms),
            '%.1f' % (1e3 * limit) if math.isfinite(limit) else '-',
            '%.2f' % ratio if math.isfinite(ratio) else '-', 1e3 * position, heading,
            deviation[near].max(), run.goal_time))


def _moving_again(run, since):
    """Seconds after ``since`` until the robot's true speed exceeds 2 cm/s."""
    speed = np.hypot(np.diff(run.poses[:, 0]), np.diff(run.poses[:, 1])) / 0.1
    moving = np.flatnonzero((run.times[1:] >= since) & (speed > 0.02))
    return float(run.times[1:][moving[0]] - since) if moving.size else math.inf


def safety(limits):
    box = obstacle_rows([3.0, 0.0, 0.3, 0.3])
    print('\n4. safety stop (stop_distance %.2f m, slowdown_time 2 s): a 0.3 m box at x = 3 m '
          'removed at %.0f s; a 0.4 m person crossing at x = 2.2 m, 0.2 m/s' % (
              STOP_DISTANCE, REMOVAL))
    print('| obstacle | path | smallest gap footprint-obstacle [mm] | collisions | stopped '
          '[s] | moving again after the way is clear [s] | goal [s] |')
    print('|---|---|---|---|---|---|---|')

    def person(t):
        y = -2.0 + 0.2 * (t - (8.0 - 2.0 / 0.2))
        return obstacle_rows([2.2, y, 0.4, 0.4]) if abs(y) < 2.5 else None

    # the person's box leaves the footprint's strip (half width 0.19 m + padding) at
    clear = 8.0 + (0.2 + 0.19 + 0.02) / 0.2
    for label, obstacles, free in (('box', lambda t: box if t < REMOVAL else None, REMOVAL),
                                   ('person', person, clear)):
        for timed in (True, False):
            run = run_navigation(line(8.0, timed=timed), limits, (0.0, 0.0, 0.0),
                                 obstacles=obstacles, safety=True, stop_distance=STOP_DISTANCE,
                                 seed=1, duration=80.0)
            stopped = np.count_nonzero(run.scales == 0.0) * 0.1
            print('| %s | %s | %.0f | %d | %.1f | %.2f | %.1f |' % (
                label, 'timed' if timed else 'untimed', 1e3 * run.clearance.min(),
                run.collisions, stopped, _moving_again(run, free), run.goal_time))


def unchanged(limits):
    print('\n5. no new parameter: the navigation tracker against the H-infinity tracker alone')
    print('| trajectory | hinf RMS position [mm] | navigation tracker [mm] | identical |')
    print('|---|---|---|---|')
    for name in BUILTIN_TRAJECTORIES:
        trajectory = builtin_trajectory(name)
        _, alone = evaluate('hinf', trajectory, limits)
        wrapped = NavigationTracker(make_hinf_tracker(limits), load_navigation_settings())
        metrics = run_metrics(run_closed_loop(wrapped, trajectory, limits), trajectory)
        print('| %s | %.3f | %.3f | %s |' % (
            name, 1e3 * alone['rms_position_error_m'], 1e3 * metrics['rms_position_error_m'],
            'yes' if metrics['rms_position_error_m'] == alone['rms_position_error_m'] else 'NO'))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=5, help='noise seeds per figure (default 5)')
    parser.add_argument('--no-limit', action='store_true',
                        help='skip the physical limit of the parking paths (~30 s)')
    parser.add_argument('--robot', metavar='YAML', default=None,
                        help='robot file (a path, or a name in config/; default: the Pioneer 2DX)')
    parser.add_argument('--parking', action='store_true', help='the parking table alone')
    options = parser.parse_args(argv)
    robot = options.robot
    if robot and not os.path.exists(robot):
        robot = config_path(robot)
    limits = load_robot_limits(robot)
    if options.parking:
        parking(limits, not options.no_limit)
        return
    map_frame(limits, options.seeds)
    relocalisation(limits, max(1, options.seeds // 2 + 1))
    parking(limits, not options.no_limit)
    safety(limits)
    unchanged(limits)


if __name__ == '__main__':
    main()
