"""H-infinity tracker vs the Kanayama and Regulated-Pure-Pursuit baselines, same harness.

    python bench/bench_tracking.py

Every controller runs on every built-in trajectory with the Pioneer 2DX limits of
config/pioneer2dx.yaml in the same simulator (no odometry noise), each with its configured
(tuned) parameters. Prints one table: RMS/max position error (time-indexed reference), RMS/max
cross-track error (path geometry), time to goal, mean controller microseconds per step, and the
simulator's real-time factor.
"""
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.evaluate.closed_loop import CONTROLLERS, evaluate  # noqa: E402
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


def main():
    limits = load_robot_limits()
    header = ('%-13s %-13s %9s %9s %9s %9s %8s %7s %6s' % (
        'trajectory', 'controller', 'rms pos', 'max pos', 'rms xtrk', 'max xtrk', 'goal [s]',
        'final', 'us/step'))
    print(header)
    print('-' * len(header))
    wins = []
    for name in BUILTIN_TRAJECTORIES:
        trajectory = builtin_trajectory(name)
        rows = {}
        for controller in CONTROLLERS:
            _, metrics = evaluate(controller, trajectory, limits)
            rows[controller] = metrics
            print('%-13s %-13s %8.1fmm %8.1fmm %8.1fmm %8.1fmm %8s %5.1fmm %6.1f' % (
                name, controller, 1e3 * metrics['rms_position_error_m'],
                1e3 * metrics['max_position_error_m'], 1e3 * metrics['rms_cross_track_error_m'],
                1e3 * metrics['max_cross_track_error_m'],
                '%.1f' % metrics['time_to_goal_s'] if math.isfinite(metrics['time_to_goal_s'])
                else 'never', 1e3 * metrics['final_position_error_m'],
                metrics['controller_step_us']))
        best = min(rows, key=lambda c: rows[c]['rms_position_error_m'])
        wins.append((name, best))
    print('-' * len(header))
    print('lowest RMS position error: ' + ', '.join('%s: %s' % item for item in wins))
    print('simulator real-time factor (one robot, dt = 0.02 s): %.0fx' %
          simulator_real_time_factor(limits))


if __name__ == '__main__':
    main()
