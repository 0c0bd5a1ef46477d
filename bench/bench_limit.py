"""The physical limit on every built-in trajectory, and each controller's ratio to it.

    python bench/bench_limit.py [--processes N] [TRAJECTORY ...]

For each trajectory: every controller's closed-loop run (evaluate.closed_loop), the physical limit
(robust_tracker.evaluate.limit: the whole command sequence optimised with the future and the true
plant known, warm-started from the controllers' own commands) and, over the same window (the
reference's duration plus 5 s), each controller's RMS position error and its ratio to the limit.
Also the solver's status, evaluations, the change on a perturbed restart and its time.
"""
import argparse
import multiprocessing
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.evaluate.closed_loop import CONTROLLERS, make_controller, run_closed_loop  # noqa: E402
from robust_tracker.evaluate.limit import physical_limit, window_rms  # noqa: E402
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402


def one(name):
    limits = load_robot_limits()
    trajectory = builtin_trajectory(name)
    runs = {c: run_closed_loop(make_controller(c, limits), trajectory, limits) for c in CONTROLLERS}
    result = physical_limit(trajectory, limits, [run.commands for run in runs.values()])
    return name, {c: window_rms(run, trajectory) for c, run in runs.items()}, result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('trajectories', nargs='*', default=list(BUILTIN_TRAJECTORIES))
    parser.add_argument('--processes', type=int, default=None)
    options = parser.parse_args(argv)
    with multiprocessing.Pool(options.processes or os.cpu_count() or 1) as pool:
        rows = pool.map(one, options.trajectories)
    print('| trajectory | limit [mm] | ' + ' | '.join('%s [mm] (x limit)' % c for c in CONTROLLERS)
          + ' | solver | restart change | time |')
    print('|---|---|' + '---|' * len(CONTROLLERS) + '---|---|---|')
    for name, rms, result in rows:
        limit = result.rms_position_error_m
        print('| %s | %.1f | %s | %d evaluations, status %d | %+.2f %% | %.1f s |' % (
            name, 1000 * limit,
            ' | '.join('%.1f (%.2f)' % (1000 * rms[c], rms[c] / limit) for c in CONTROLLERS),
            result.evaluations, result.status, 100 * result.restart_change, result.seconds),
            flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
