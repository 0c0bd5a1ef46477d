"""The baselines' extended search (config/extended_tuning.yaml): the same harness, objective and
ranking as ``python -m robust_tracker.evaluate.tuning``, a larger budget, so that they get as
much search as the H-infinity tracker had. Prints the ten best configurations per controller.

    python bench/bench_extended_tuning.py [kanayama] [pure_pursuit]
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.config import config_path, load_yaml, require, require_section  # noqa: E402
from robust_tracker.evaluate.tuning import (BASELINE_CLASSES, grid_from_axes, tune,  # noqa: E402
                                            tuning_table)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('controllers', nargs='*', metavar='CONTROLLER',
                        help='kanayama and/or pure_pursuit (default: both)')
    options = parser.parse_args(argv)
    unknown = set(options.controllers) - {'kanayama', 'pure_pursuit'}
    if unknown:
        parser.error('unknown controller %s: kanayama or pure_pursuit' % ', '.join(sorted(unknown)))
    path = config_path('extended_tuning.yaml')
    section = require_section(load_yaml(path), 'extended_tuning', path)
    budget = require(section, 'budget', path, kind=int, minimum=1)
    for name in options.controllers or ('kanayama', 'pure_pursuit'):
        grid = grid_from_axes(require_section(section, name, path)['axes'], path)
        started = time.perf_counter()
        rows = tune(BASELINE_CLASSES[name], grid, budget=budget)
        print('%s: %d configurations (budget %d) in %.0f s, best %s, score %.1f mm' % (
            name, len(grid), budget, time.perf_counter() - started, rows[0].overrides,
            1000 * rows[0].score), flush=True)
        print(tuning_table(rows[:10]), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
