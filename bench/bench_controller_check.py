"""What the loop check of a controller file costs tracker_node at configure and on a run-time
``controller_file`` (robust_tracker.design.loop.check_controller_loop): per shipped file, the
median and worst wall time of loading the file and of the check, and the worst spectral radius.

    .venv/bin/python bench/bench_controller_check.py [--repeats 50]

The first check in a process also imports scipy.linalg (expm); that one-off cost is printed
separately, from a fresh interpreter.
"""
import argparse
import os
import subprocess
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from robust_tracker.config import ConfigError, config_path  # noqa: E402
from robust_tracker.control.controller_file import load_controller  # noqa: E402
from robust_tracker.design.loop import check_controller_loop  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402

CASES = [['controller.yaml'], ['controller_lagaware.yaml'], ['controller_robust.yaml'],
         ['controller_robust_fast.yaml'], ['controller_robust.yaml', 'controller_robust_fast.yaml']]
FIRST_CALL = '''
import time
from robust_tracker.control.controller_file import load_controller
from robust_tracker.design.loop import check_controller_loop
controller = load_controller()
start = time.perf_counter()
try:
    check_controller_loop(controller, 0.46, 0.0)
except ValueError:
    pass
print('%.6f' % (time.perf_counter() - start))
'''


def timed(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times)), 1e3 * float(np.max(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=50)
    options = parser.parse_args()
    robot = load_robot_limits()
    lag, delay = robot.velocity_time_constant, robot.command_delay
    print('robot %s: velocity lag %g s, command delay %g s' % (robot.name, lag, delay))
    print('%-52s %15s %15s  %s' % ('controller file(s)', 'load [ms]', 'check [ms]', 'verdict'))
    for names in CASES:
        paths = [config_path(name) for name in names]
        path = paths if len(paths) > 1 else paths[0]
        controller = load_controller(path)

        def check():
            try:
                return 'ok, worst radius %.4f' % check_controller_loop(controller, lag, delay)
            except ConfigError as error:
                return 'refused (%s)' % str(error).split(': ', 1)[1][:60]
        verdict = check()
        load = timed(lambda: load_controller(path), options.repeats)
        checking = timed(check, options.repeats)
        print('%-52s %6.2f (%6.2f) %6.2f (%6.2f)  %s' % (
            ' + '.join(names), load[0], load[1], checking[0], checking[1], verdict), flush=True)
    first = subprocess.run([sys.executable, '-c', FIRST_CALL], capture_output=True, text=True,
                           cwd=REPO, check=True)
    print('first check in a fresh process (scipy.linalg import included): %.1f ms' % (
        1e3 * float(first.stdout)))
    print('(median (worst) of %d repeats)' % options.repeats)


if __name__ == '__main__':
    main()
