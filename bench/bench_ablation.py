"""Ablation of the H-infinity tracker: each design choice and run-time setting removed in turn.

    python bench/bench_ablation.py [--quick] [--draws N] [--processes N]

Every variant is the default tracker (config/tracker.yaml and the controller it names) with one
thing changed. Per variant the script prints the mean RMS position error over the built-in
trajectories (nominal plant), the abrupt path's max cross-track and final error, and over the
robustness family of config/robustness.yaml (its quick: section with --quick) the mean and worst
RMS and the goals the tracker did not declare in noise-free runs. Feeds docs/hinf_tuning.md.
"""
import argparse
import dataclasses
import math
import multiprocessing
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.control.hinf import load_tracker_settings, make_hinf_tracker  # noqa: E402
from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics  # noqa: E402
from robust_tracker.evaluate.variation import (family_draws, load_robustness_config,  # noqa: E402
                                               sweep_corners)
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory  # noqa: E402
from robust_tracker.sim.robot import load_odometry_noise, load_robot_limits  # noqa: E402

# (name, settings overrides, attributes set on the tracker after construction)
_PREVIEW = load_tracker_settings().preview


def _preview(**changes):
    return dict(preview=dataclasses.replace(_PREVIEW, **changes))


VARIANTS = [
    ('default', {}, {}),
    ("feed-forward one lag ahead (feedforward: lag, the previous default)",
     dict(feedforward='lag'), {}),
    ('no feed-forward', dict(feedforward='none'), {}),
    ('preview horizon 2 s (was 4)', _preview(horizon=2.0, fine=2.0), {}),
    ('preview without move blocking (every command free over 4 s)', _preview(fine=4.0), {}),
    ('preview without the cross-track weight', _preview(cross_weight=0.0), {}),
    ('preview without command smoothing', _preview(smoothness=(0.0, 0.0)), {}),
    ('preview, 2 Gauss-Newton steps per period (was 1)', _preview(iterations=2), {}),
    ('preview, no corner window and slow-down', dict(turn_window=0.0, corner_slowdown=0.0), {}),
    ('lag, no corner window and slow-down', dict(feedforward='lag', turn_window=0.0,
                                                 corner_slowdown=0.0), {}),
    ('error frame: robot', dict(error_frame='robot'), {}),
    ('no cross-error limit (max_cross_error 2 m)', dict(max_cross_error=2.0), {}),
    ('no heading gate', dict(heading_gate=False), {}),
    ('K_rd state kept on arrival', {}, dict(_reset_on_arrival=False)),
]

# nominal runs: the built-ins and our paths with stops and sharp corners (the family: built-ins)
NOMINAL = BUILTIN_TRAJECTORIES + ('stops', 'sharp_corners')
_CACHE = {}


def _limits():
    if 'limits' not in _CACHE:
        _CACHE['limits'] = load_robot_limits()
        _CACHE['noise'] = load_odometry_noise()
        _CACHE['trajectories'] = {name: builtin_trajectory(name) for name in NOMINAL}
    return _CACHE['limits']


def make_variant(index):
    _, overrides, attributes = VARIANTS[index]
    tracker = make_hinf_tracker(_limits(), **overrides)
    for key, value in attributes.items():
        setattr(tracker, key, value)
    return tracker


def run_task(task):
    """(variant index, plant draw or None, trajectory name) -> figures of one run."""
    index, draw, name = task
    limits = _limits()
    trajectory = _CACHE['trajectories'][name]
    tracker = make_variant(index)
    if draw is None:
        run = run_closed_loop(tracker, trajectory, limits)
        noise_free = True
    else:
        run = run_closed_loop(tracker, trajectory, limits, seed=draw.seed,
                              odom_noise=_CACHE['noise'] if draw.noise else None,
                              variation=draw.variation)
        noise_free = draw.noise_free
    metrics = run_metrics(run, trajectory)
    return {'variant': index, 'family': draw is not None, 'trajectory': name,
            'noise_free': noise_free, 'rms': metrics['rms_position_error_m'],
            'max_cross': metrics['max_cross_track_error_m'],
            'final': metrics['final_position_error_m'],
            'declared': math.isfinite(metrics['controller_goal_time_s'])}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help="the robustness config's quick: draws")
    parser.add_argument('--processes', type=int, default=None)
    parser.add_argument('--draws', type=int, default=None,
                        help="family draws: a Latin hypercube of N (default: the config's; 0: "
                             'the one-factor sweep corners alone)')
    parser.add_argument('--nominal-only', action='store_true',
                        help='the nominal runs alone (with --draws 0: no off-nominal plant)')
    options = parser.parse_args(argv)
    config = load_robustness_config(quick=options.quick)
    family = list(family_draws(config, options.draws)) if options.draws != 0 else []
    plants = family + ([corner[2] for corner in sweep_corners(config)]
                       if not options.nominal_only else [])
    tasks = []
    for index in range(len(VARIANTS)):
        tasks += [(index, None, name) for name in NOMINAL]
        tasks += [(index, draw, name) for draw in plants for name in BUILTIN_TRAJECTORIES]
    started = time.perf_counter()
    processes = options.processes or os.cpu_count() or 1
    results = []
    with multiprocessing.Pool(processes) as pool:
        for record in pool.imap(run_task, tasks, chunksize=8):
            results.append(record)
            if len(results) % 500 == 0:
                print('bench_ablation: %d/%d runs, %.0f s' % (
                    len(results), len(tasks), time.perf_counter() - started), file=sys.stderr,
                    flush=True)
    print('Ablation of the H-infinity tracker (each row: the default with one change)')
    print('nominal: mean RMS over the %d built-in trajectories (stops, sharp_corners: ours, not in '
          'the mean); abrupt: max cross-track / final '
          'error; family: %d plants (%s) x %d trajectories' % (
              len(BUILTIN_TRAJECTORIES), len(plants), 'quick' if options.quick else 'full',
              len(BUILTIN_TRAJECTORIES)))
    print('| variant | nominal RMS [mm] | ' + ' | '.join(NOMINAL) +
          ' | abrupt max xtrk / final [mm] | family mean / worst [mm] | goals not declared |')
    print('|---|' + '---|' * (len(NOMINAL) + 4))
    for index, (name, _, _) in enumerate(VARIANTS):
        nominal = {r['trajectory']: r for r in results if r['variant'] == index and not r['family']}
        family = [r for r in results if r['variant'] == index and r['family']]
        free = [r for r in family if r['noise_free']] + list(nominal.values())
        missed = sum(1 for r in free if not r['declared'])
        print('| %s | %.1f | %s | %.1f / %.1f | %.1f / %.1f | %d of %d |' % (
            name, 1000 * np.mean([nominal[t]['rms'] for t in BUILTIN_TRAJECTORIES]),
            ' | '.join('%.1f' % (1000 * nominal[t]['rms']) for t in NOMINAL),
            1000 * nominal['abrupt']['max_cross'], 1000 * nominal['abrupt']['final'],
            1000 * np.mean([r['rms'] for r in family]) if family else math.nan,
            1000 * max(r['rms'] for r in family) if family else math.nan,
            missed, len(free)), flush=True)
    print('%d runs in %.0f s on %d processes' % (len(results), time.perf_counter() - started,
                                                   processes))
    return 0


if __name__ == '__main__':
    sys.exit(main())
