"""H-infinity tracker vs the Kanayama, Regulated-Pure-Pursuit and MPPI baselines, same harness.

    python bench/bench_tracking.py [--robot YAML ...] [--limit] [--offsets] [--cost]

Every controller runs on every built-in trajectory and on two paths of our own (``stops``: halts
at waypoints, straight on or turning on the spot; ``sharp_corners``: a zig-zag of 150 deg turns;
config/trajectories.yaml) in the same simulator (no odometry noise), each with its configured
(tuned) parameters, on each robot file (default: the Pioneer 2DX of config/pioneer2dx.yaml and the
identified Pioneer 3-DX of config/pioneer3dx_p2os.yaml). Per robot one table: RMS/max position
error (time-indexed reference), RMS/max cross-track error (path geometry), time to goal, final
error, the controller's wall time per step (mean and 99th percentile, microseconds). Then the
simulator's real-time factor and MPPI's step time at Nav2's default 56 time steps (its configured
horizon is tuned; the batch is Nav2's 1000 in both), on the figure-eight.

--limit: per robot and trajectory the physical limit (robust_tracker.evaluate.limit) and every
controller's RMS over its window with the ratio to it, and how far the limit's solver is from
converged (the last restart's change; above -1 %: converged to 1 %).
--offsets: per robot and trajectory, every controller's RMS from six start offsets (0.3 m ahead,
behind, left, right; 30 deg left and right of the initial pose) over the limit's window (the
main table's RMS runs until each controller's goal + 5 s, so a late goal dilutes it), and the
offsets a peer wins.
--cost: the H-infinity tracker's cost per control period on every trajectory (the first robot):
wall time and this thread's CPU time (the machine is shared: CPU time is what the step costs,
wall time adds what other processes took), and K_rd's own step (output + state update) alone.
"""
import argparse
import math
import multiprocessing
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.config import config_path  # noqa: E402
from robust_tracker.control.mppi import load_mppi_params  # noqa: E402
from robust_tracker.evaluate.closed_loop import (CONTROLLERS, evaluate, limit_metrics,  # noqa: E402
                                                 make_controller, run_closed_loop)
from robust_tracker.evaluate.limit import window_rms  # noqa: E402
from robust_tracker.evaluate.variation import PlantVariation  # noqa: E402
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402
from robust_tracker.sim.simulator import PioneerSimulator  # noqa: E402

ROBOTS = ('pioneer2dx.yaml', 'pioneer3dx_p2os.yaml')
TRAJECTORIES = BUILTIN_TRAJECTORIES + ('stops', 'sharp_corners')
# (dx forward [m], dy left [m], dtheta [rad]) of the start from the trajectory's initial pose
OFFSETS = ((0.3, 0.0, 0.0), (-0.3, 0.0, 0.0), (0.0, 0.3, 0.0), (0.0, -0.3, 0.0),
           (0.0, 0.0, math.radians(30.0)), (0.0, 0.0, -math.radians(30.0)))


def _robot_path(name):
    return name if os.path.exists(name) else config_path(name)


def _label(name):
    return os.path.splitext(os.path.basename(name))[0]


def simulator_real_time_factor(limits, seconds=200.0, dt=0.02):
    simulator = PioneerSimulator(limits)
    steps = int(seconds / dt)
    started = time.perf_counter()
    for k in range(steps):
        if k % 5 == 0:
            simulator.command(0.4, 0.3 * math.sin(0.01 * k), simulator.time)
        simulator.step(dt)
    return seconds / (time.perf_counter() - started)


def print_table(robot):
    """The per-controller table of one robot file; returns {trajectory: best controller}."""
    limits = load_robot_limits(_robot_path(robot))
    header = ('%-13s %-13s %9s %9s %9s %9s %8s %7s %8s %8s' % (
        'trajectory', 'controller', 'rms pos', 'max pos', 'rms xtrk', 'max xtrk', 'goal [s]',
        'final', 'us/step', 'p99 us'))
    print('robot: %s' % _label(robot))
    print(header)
    print('-' * len(header))
    wins = []
    for name in TRAJECTORIES:
        trajectory = builtin_trajectory(name)
        rows = {}
        for controller in CONTROLLERS:
            run, metrics = evaluate(controller, trajectory, limits)
            rows[controller] = metrics
            p99 = 1e6 * float(np.percentile(run.step_seconds, 99))
            print('%-13s %-13s %8.1fmm %8.1fmm %8.1fmm %8.1fmm %8s %5.1fmm %8.1f %8.1f' % (
                name, controller, 1e3 * metrics['rms_position_error_m'],
                1e3 * metrics['max_position_error_m'], 1e3 * metrics['rms_cross_track_error_m'],
                1e3 * metrics['max_cross_track_error_m'],
                '%.1f' % metrics['time_to_goal_s'] if math.isfinite(metrics['time_to_goal_s'])
                else 'never', 1e3 * metrics['final_position_error_m'],
                metrics['controller_step_us'], p99), flush=True)
        wins.append((name, min(rows, key=lambda c: rows[c]['rms_position_error_m'])))
    print('-' * len(header))
    print('lowest RMS position error: ' + ', '.join('%s: %s' % item for item in wins))
    print()


def _limit_row(task):
    """(robot, trajectory, limit metrics) of one trajectory (robust_tracker.evaluate.limit)."""
    robot, name = task
    _, metrics = limit_metrics(builtin_trajectory(name), load_robot_limits(_robot_path(robot)))
    return robot, name, metrics


def print_limits(robots, processes=None):
    """The physical limit per robot and trajectory and every controller's RMS over the same
    window (the reference's duration + 5 s) with its ratio to the limit."""
    tasks = [(robot, name) for robot in robots for name in TRAJECTORIES]
    with multiprocessing.Pool(processes or os.cpu_count() or 1) as pool:
        rows = pool.map(_limit_row, tasks, chunksize=1)
    print('physical limit (evaluate --controller limit): RMS position error over the reference '
          '+ 5 s; restart change: the solver\'s last restart (above -1 %: converged to 1 %)')
    print('| robot | trajectory | limit [mm] | ' +
          ' | '.join('%s [mm] (x limit)' % c for c in CONTROLLERS) +
          ' | solver evaluations | restart change | time |')
    print('|---|---|---|' + '---|' * len(CONTROLLERS) + '---|---|---|')
    for robot, name, metrics in rows:
        print('| %s | %s | %.1f | %s | %d | %+.2f %% | %.0f s |' % (
            _label(robot), name, 1000 * metrics['rms_position_error_m'],
            ' | '.join('%.1f (%.2f)' % (1000 * metrics['%s_window_rms_m' % c],
                                        metrics['%s_over_limit' % c]) for c in CONTROLLERS),
            metrics['solver_evaluations'], 100 * metrics['restart_change'], metrics['seconds']),
            flush=True)
    print()


def _offset_run(task):
    """RMS position error over the limit's window (the reference's duration + 5 s: the same
    samples for every controller, whenever it declares its goal) from one start offset."""
    robot, name, offset, controller = task
    trajectory = builtin_trajectory(name)
    run, _ = evaluate(controller, trajectory, load_robot_limits(_robot_path(robot)),
                      variation=PlantVariation(start_offset=offset))
    return task, window_rms(run, trajectory)


def print_offsets(robots, processes=None):
    """Every controller's mean RMS over the six start offsets per robot and trajectory, and the
    offsets on which a peer has a lower RMS than the H-infinity tracker."""
    tasks = [(robot, name, offset, controller) for robot in robots for name in TRAJECTORIES
             for offset in OFFSETS for controller in CONTROLLERS]
    with multiprocessing.Pool(processes or os.cpu_count() or 1) as pool:
        results = dict(pool.map(_offset_run, tasks, chunksize=4))
    print('start offsets (0.3 m ahead / behind / left / right, 30 deg left / right): mean RMS '
          'position error over the reference + 5 s [mm]; peer ahead: offsets where a peer beats '
          "hinf (peer, its RMS / hinf's)")
    print('| robot | trajectory | ' + ' | '.join(CONTROLLERS) + ' | peer ahead |')
    print('|---|---|' + '---|' * len(CONTROLLERS) + '---|')
    for robot in robots:
        for name in TRAJECTORIES:
            means = {c: np.mean([results[(robot, name, o, c)] for o in OFFSETS])
                     for c in CONTROLLERS}
            ahead = []
            for offset in OFFSETS:
                mine = results[(robot, name, offset, 'hinf')]
                peer = min((c for c in CONTROLLERS if c != 'hinf'),
                           key=lambda c: results[(robot, name, offset, c)])
                if results[(robot, name, offset, peer)] < mine:
                    ahead.append('%s %s %.2f' % ('(%g, %g, %.0f deg)' % (
                        offset[0], offset[1], math.degrees(offset[2])), peer,
                        results[(robot, name, offset, peer)] / mine))
            print('| %s | %s | %s | %s |' % (
                _label(robot), name, ' | '.join('%.1f' % (1e3 * means[c]) for c in CONTROLLERS),
                '; '.join(ahead) or 'none'), flush=True)
    print()


class _Timed:
    """The tracker with its step and K_rd's own calls timed (wall and thread CPU time)."""

    def __init__(self, tracker):
        self.tracker = tracker
        self.wall, self.cpu, self.krd = [], [], []
        for runner in tracker._runners:
            self._wrap(runner)

    def _wrap(self, runner):
        output, advance, krd = runner.output, runner.advance, self.krd

        def timed_output(e):
            started = time.perf_counter()
            value = output(e)
            krd.append(time.perf_counter() - started)
            return value

        def timed_advance(e, wanted, applied):
            started = time.perf_counter()
            advance(e, wanted, applied)
            krd[-1] += time.perf_counter() - started
        runner.output, runner.advance = timed_output, timed_advance

    def __getattr__(self, key):
        return getattr(self.tracker, key)

    def step(self, time_, pose):
        wall, cpu = time.perf_counter(), time.thread_time()
        value = self.tracker.step(time_, pose)
        self.cpu.append(time.thread_time() - cpu)
        self.wall.append(time.perf_counter() - wall)
        return value


def print_cost(robot):
    """Cost per control period of the H-infinity tracker (preview included) on every trajectory."""
    limits = load_robot_limits(_robot_path(robot))
    print('cost per control period, hinf (%s): step = HinfTracker.step with the preview; K_rd = '
          'its output + state update [us]' % _label(robot))
    print('| trajectory | step wall mean | step wall p99 | step CPU mean | step CPU p99 | '
          'K_rd mean | K_rd p99 |')
    print('|---|---|---|---|---|---|---|')
    every = {'wall': [], 'cpu': [], 'krd': []}
    for name in TRAJECTORIES:
        trajectory = builtin_trajectory(name)
        timed = _Timed(make_controller('hinf', limits))
        run_closed_loop(timed, trajectory, limits)
        wall, cpu, krd = (1e6 * np.array(v) for v in (timed.wall, timed.cpu, timed.krd))
        for key, values in (('wall', wall), ('cpu', cpu), ('krd', krd)):
            every[key].append(values)
        print('| %s | %.0f | %.0f | %.0f | %.0f | %.1f | %.1f |' % (
            name, wall.mean(), np.percentile(wall, 99), cpu.mean(), np.percentile(cpu, 99),
            krd.mean(), np.percentile(krd, 99)), flush=True)
    wall, cpu, krd = (np.concatenate(every[key]) for key in ('wall', 'cpu', 'krd'))
    print('| all (%d periods) | %.0f | %.0f | %.0f | %.0f | %.1f | %.1f |' % (
        wall.size, wall.mean(), np.percentile(wall, 99), cpu.mean(), np.percentile(cpu, 99),
        krd.mean(), np.percentile(krd, 99)))
    # the same periods with feedforward: lag, timed alike: what a step costs on this machine
    # now without the preview (a yardstick for the load other processes put on it)
    lag = {'wall': [], 'cpu': [], 'krd': []}
    for name in TRAJECTORIES:
        timed = _Timed(make_controller('hinf', limits, feedforward='lag'))
        run_closed_loop(timed, builtin_trajectory(name), limits)
        for key in lag:
            lag[key].append(1e6 * np.array(getattr(timed, key)))
    wall, cpu, krd = (np.concatenate(lag[key]) for key in ('wall', 'cpu', 'krd'))
    print('| all, feedforward: lag (%d periods) | %.0f | %.0f | %.0f | %.0f | %.1f | %.1f |' % (
        wall.size, wall.mean(), np.percentile(wall, 99), cpu.mean(), np.percentile(cpu, 99),
        krd.mean(), np.percentile(krd, 99)))
    # K_rd alone in a hot loop (no timer around each call, caches warm): what the law costs
    runner = make_controller('hinf', limits)._runners[0]
    error, command = [0.01, -0.02], [0.1, 0.2]
    calls = 20000
    started = time.thread_time()
    for _ in range(calls):
        runner.advance(error, runner.output(error), command)
    print('K_rd alone, %d calls in a loop (CPU): %.1f us per output + state update' % (
        calls, 1e6 * (time.thread_time() - started) / calls))
    print()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--robot', action='append', metavar='YAML',
                        help='robot file (a name in config/ or a path); repeat for several '
                             '(default: %s)' % ', '.join(ROBOTS))
    parser.add_argument('--limit', action='store_true',
                        help='also the physical limit per robot and trajectory and the ratios '
                             'to it (minutes on 2 cores)')
    parser.add_argument('--offsets', action='store_true',
                        help='also every controller from six start offsets')
    parser.add_argument('--cost', action='store_true',
                        help="also the H-infinity tracker's cost per control period")
    parser.add_argument('--processes', type=int, default=None,
                        help='worker processes for --limit and --offsets (default: all cores)')
    options = parser.parse_args(argv)
    robots = tuple(options.robot or ROBOTS)
    for robot in robots:
        load_robot_limits(_robot_path(robot))     # a bad robot file fails here, before any run
    for robot in robots:
        print_table(robot)
    limits = load_robot_limits(_robot_path(robots[0]))
    print('simulator real-time factor (one robot, dt = 0.02 s): %.0fx' %
          simulator_real_time_factor(limits))
    if 'mppi' in CONTROLLERS:
        run, metrics = evaluate('mppi', builtin_trajectory('figure_eight'), limits, time_steps=56)
        print('mppi at Nav2 time_steps 56 (batch_size %d), figure_eight: %.0f us/step mean, '
              '%.0f us p99, RMS position error %.1f mm' % (
                  load_mppi_params().batch_size, metrics['controller_step_us'],
                  1e6 * float(np.percentile(run.step_seconds, 99)),
                  1e3 * metrics['rms_position_error_m']))
    print()
    if options.cost:
        print_cost(robots[0])
    if options.offsets:
        print_offsets(robots, options.processes)
    if options.limit:
        print_limits(robots, options.processes)


if __name__ == '__main__':
    main()
