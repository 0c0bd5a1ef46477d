"""H-infinity tracker vs the Kanayama and Regulated-Pure-Pursuit baselines, same harness.

    python bench/bench_tracking.py [--limit]

Every controller runs on every built-in trajectory with the Pioneer 2DX limits of
config/pioneer2dx.yaml in the same simulator (no odometry noise), each with its configured
(tuned) parameters. Prints one table: RMS/max position error (time-indexed reference), RMS/max
cross-track error (path geometry), time to goal, final error, the controller's wall time per
step (mean and 99th percentile over the run's steps, microseconds), and the simulator's real-time
factor. Last, MPPI's step time at Nav2's default 56 time steps (its configured horizon is tuned;
the batch is Nav2's 1000 in both), on the figure-eight.
"""
import argparse
import math
import multiprocessing
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.control.mppi import load_mppi_params  # noqa: E402
from robust_tracker.evaluate.closed_loop import CONTROLLERS, evaluate, limit_metrics  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402
from robust_tracker.sim.simulator import PioneerSimulator  # noqa: E402
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory  # noqa: E402


def simulator_real_time_factor(limits, seconds=200.0, dt=0.02):
    simulator = PioneerSimulator(limits)
    steps = int(seconds / dt)
    started = time.perf_counter()
    for k in range(steps):
        if k % 5 == 0:
            simulator.command(0.4, 0.3 * math.sin(0.01 * k), simulator.time)
        simulator.step(dt)
    return seconds / (time.perf_counter() - started)


def _limit_row(name):
    """(trajectory, limit metrics) of one built-in (robust_tracker.evaluate.limit)."""
    _, metrics = limit_metrics(builtin_trajectory(name), load_robot_limits())
    return name, metrics


def print_limits(processes=None):
    """The physical limit per trajectory and every controller's RMS over the same window (the
    reference's duration + 5 s) with its ratio to the limit."""
    with multiprocessing.Pool(processes or os.cpu_count() or 1) as pool:
        rows = pool.map(_limit_row, BUILTIN_TRAJECTORIES)
    print()
    print('physical limit (evaluate --controller limit): RMS position error over the reference + 5 s')
    print('| trajectory | limit [mm] | ' + ' | '.join('%s [mm] (x limit)' % c for c in CONTROLLERS)
          + ' | solver evaluations | restart change | time |')
    print('|---|---|' + '---|' * len(CONTROLLERS) + '---|---|---|')
    for name, metrics in rows:
        print('| %s | %.1f | %s | %d | %+.2f %% | %.1f s |' % (
            name, 1000 * metrics['rms_position_error_m'],
            ' | '.join('%.1f (%.2f)' % (1000 * metrics['%s_window_rms_m' % c],
                                        metrics['%s_over_limit' % c]) for c in CONTROLLERS),
            metrics['solver_evaluations'], 100 * metrics['restart_change'], metrics['seconds']),
            flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--limit', action='store_true',
                        help='also the physical limit per trajectory and the ratios to it '
                             '(about a minute on 2 cores)')
    options = parser.parse_args(argv)
    limits = load_robot_limits()
    header = ('%-13s %-13s %9s %9s %9s %9s %8s %7s %8s %8s' % (
        'trajectory', 'controller', 'rms pos', 'max pos', 'rms xtrk', 'max xtrk', 'goal [s]',
        'final', 'us/step', 'p99 us'))
    print(header)
    print('-' * len(header))
    wins = []
    for name in BUILTIN_TRAJECTORIES:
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
                metrics['controller_step_us'], p99))
        best = min(rows, key=lambda c: rows[c]['rms_position_error_m'])
        wins.append((name, best))
    print('-' * len(header))
    print('lowest RMS position error: ' + ', '.join('%s: %s' % item for item in wins))
    print('simulator real-time factor (one robot, dt = 0.02 s): %.0fx' %
          simulator_real_time_factor(limits))
    if 'mppi' in CONTROLLERS:
        run, metrics = evaluate('mppi', builtin_trajectory('figure_eight'), limits, time_steps=56)
        print('mppi at Nav2 time_steps 56 (batch_size %d), figure_eight: %.0f us/step mean, '
              '%.0f us p99, RMS position error %.1f mm' % (
                  load_mppi_params().batch_size, metrics['controller_step_us'],
                  1e6 * float(np.percentile(run.step_seconds, 99)),
                  1e3 * metrics['rms_position_error_m']))
    if options.limit:
        print_limits()


if __name__ == '__main__':
    main()
