#!/usr/bin/env python3
"""Robustness benchmark: every controller on every built-in trajectory over a family of varied plants.

    python bench/bench_robustness.py [--quick] [--json PATH] [--processes N] [--controllers A,B]

The controllers keep their nominal model and settings; only the simulated plant varies
(robust_tracker.evaluate.variation.PlantVariation: velocity lag, pure command delay, V and W gain
errors, slip, odometry noise, start offset). Two parts, both from config/robustness.yaml (ranges,
counts, seed):

- a fixed-seed Latin-hypercube family of joint draws over the ranges. Per controller: mean, median,
  p90 and worst RMS position error over all (draw, trajectory) runs, the head-to-head win rate
  against each other controller on the same runs (a tie counts half), runs diverged (cross-track
  above divergence.cross_track_m after divergence.after_s), goals missed on noise-free draws (the
  controller never declared the goal; also: of those, how many ended within goal.near_m), and
  hinf / best peer for the mean and the worst;
- one-factor sweeps around nominal (each value alone): per plant corner, each controller's mean
  RMS over the trajectories, its divergences and hinf / best peer.

--quick uses the file's quick: section (fewer draws, the sweeps' extremes); --controllers runs only
the listed controllers (default: all of robust_tracker.evaluate.closed_loop.CONTROLLERS; MPPI is
by far the slowest). Runs are spread over
a multiprocessing Pool of os.cpu_count() processes; progress goes to stderr. --json PATH writes
the summary and every run's figures.
"""
import argparse
import json
import math
import multiprocessing
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.config import ConfigError  # noqa: E402
from robust_tracker.evaluate.closed_loop import CONTROLLERS, evaluate, limit_metrics  # noqa: E402
from robust_tracker.evaluate.metrics import default_divergence, json_ready  # noqa: E402
from robust_tracker.evaluate.variation import (family_draws, load_robustness_config,  # noqa: E402
                                               sweep_corners)
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402

REFERENCE = 'hinf'   # the controller whose ratio to the best peer is reported

_CACHE = {}


def _trajectory(name):
    if name not in _CACHE:
        _CACHE[name] = builtin_trajectory(name)
    return _CACHE[name]


def run_task(task):
    """One closed-loop run: ``task = (part, key, draw, controller, trajectory name)``; returns
    the figures the tables need."""
    part, key, draw, controller, name = task
    if 'limits' not in _CACHE:
        _CACHE['limits'] = load_robot_limits()
    _, metrics = evaluate(controller, _trajectory(name), _CACHE['limits'], seed=draw.seed,
                          noise=draw.noise, variation=draw.variation)
    return {'part': part, 'key': key, 'plant': draw.label, 'controller': controller,
            'trajectory': name, 'noise_free': draw.noise_free,
            'rms_position_error_m': metrics['rms_position_error_m'],
            'max_cross_track_error_m': metrics['max_cross_track_error_m'],
            'final_position_error_m': metrics['final_position_error_m'],
            'diverged': metrics['diverged'],
            'goal_declared': math.isfinite(metrics['controller_goal_time_s'])}


def make_tasks(draws, corners, controllers, trajectories):
    """Every (plant, controller, trajectory) run of the family and of the sweeps."""
    tasks = []
    for index, draw in enumerate(draws):
        for name in trajectories:
            for controller in controllers:
                tasks.append(('family', index, draw, controller, name))
    for index, (_, _, draw) in enumerate(corners):
        for name in trajectories:
            for controller in controllers:
                tasks.append(('sweep', index, draw, controller, name))
    return tasks


def run_tasks(tasks, processes=None, progress=None):
    """Run ``tasks`` (in order of the result) on a Pool of ``processes`` (default
    ``os.cpu_count()``; 1: in this process); ``progress(done, total)`` after each completion."""
    processes = processes or os.cpu_count() or 1
    results = []
    if processes == 1:
        for task in tasks:
            results.append(run_task(task))
            if progress:
                progress(len(results), len(tasks))
        return results
    chunk = max(1, len(tasks) // (processes * 16))
    with multiprocessing.Pool(processes) as pool:
        for record in pool.imap(run_task, tasks, chunksize=chunk):
            results.append(record)
            if progress:
                progress(len(results), len(tasks))
    return results


def _ratio(value, peers):
    best = min(peers) if peers else math.nan
    return value / best if best > 0.0 else math.nan


def summarize_family(records, controllers, goal_near_m):
    """Per-controller statistics of the family runs (see the module docstring)."""
    family = [r for r in records if r['part'] == 'family']
    by = {c: {(r['key'], r['trajectory']): r for r in family if r['controller'] == c}
          for c in controllers}
    summary = {}
    for controller in controllers:
        runs = list(by[controller].values())
        rms = np.array([r['rms_position_error_m'] for r in runs])
        noise_free = [r for r in runs if r['noise_free']]
        missed = [r for r in noise_free if not r['goal_declared']]
        wins = {}
        for other in controllers:
            if other == controller:
                continue
            common = set(by[controller]) & set(by[other])
            score = sum(1.0 if by[controller][k]['rms_position_error_m']
                        < by[other][k]['rms_position_error_m'] else
                        0.5 if by[controller][k]['rms_position_error_m']
                        == by[other][k]['rms_position_error_m'] else 0.0 for k in common)
            wins[other] = score / len(common) if common else math.nan
        summary[controller] = {
            'runs': len(runs),
            'mean_rms_m': float(np.mean(rms)) if rms.size else math.nan,
            'median_rms_m': float(np.median(rms)) if rms.size else math.nan,
            'p90_rms_m': float(np.percentile(rms, 90)) if rms.size else math.nan,
            'worst_rms_m': float(np.max(rms)) if rms.size else math.nan,
            'win_rate': wins,
            'diverged': sum(1 for r in runs if r['diverged']),
            'noise_free_runs': len(noise_free),
            'goals_missed': len(missed),
            'goals_missed_ending_near': sum(1 for r in missed
                                            if r['final_position_error_m'] <= goal_near_m),
        }
    if REFERENCE in summary and len(controllers) > 1:
        peers = [summary[c] for c in controllers if c != REFERENCE]
        summary[REFERENCE]['mean_over_best_peer'] = _ratio(
            summary[REFERENCE]['mean_rms_m'], [p['mean_rms_m'] for p in peers])
        summary[REFERENCE]['worst_over_best_peer'] = _ratio(
            summary[REFERENCE]['worst_rms_m'], [p['worst_rms_m'] for p in peers])
    return summary


def summarize_sweeps(records, corners, controllers):
    """Per plant corner: each controller's mean RMS over the trajectories and divergences, and
    hinf / best peer of the means."""
    rows = []
    for index, (factor, value, draw) in enumerate(corners):
        runs = [r for r in records if r['part'] == 'sweep' and r['key'] == index]
        row = {'corner': draw.label, 'factor': factor,
               'value': list(value) if isinstance(value, tuple) else value, 'controllers': {}}
        for controller in controllers:
            mine = [r for r in runs if r['controller'] == controller]
            row['controllers'][controller] = {
                'mean_rms_m': float(np.mean([r['rms_position_error_m'] for r in mine]))
                if mine else math.nan,
                'diverged': sum(1 for r in mine if r['diverged'])}
        if REFERENCE in controllers and len(controllers) > 1:
            row['hinf_over_best_peer'] = _ratio(
                row['controllers'][REFERENCE]['mean_rms_m'],
                [row['controllers'][c]['mean_rms_m'] for c in controllers if c != REFERENCE])
        rows.append(row)
    return rows


def run_benchmark(config, controllers=CONTROLLERS, trajectories=BUILTIN_TRAJECTORIES, draws=None,
                  processes=None, progress=None):
    """Run the family (``draws`` joint draws, default the config's) and the sweeps; returns
    ``{'family': ..., 'sweeps': ..., 'runs': [...]}``."""
    family = family_draws(config, draws)
    corners = sweep_corners(config)
    records = run_tasks(make_tasks(family, corners, controllers, trajectories), processes,
                        progress)
    return {'draws': len(family), 'trajectories': list(trajectories),
            'controllers': list(controllers), 'seed': config.seed, 'goal_near_m': config.goal_near_m,
            'divergence': list(default_divergence()),
            'family': summarize_family(records, controllers, config.goal_near_m),
            'sweeps': summarize_sweeps(records, corners, controllers),
            'plants': {'family': [dict(label=d.label, noise=d.noise, seed=d.seed,
                                       **_plant(d.variation)) for d in family]},
            'runs': records}


def _plant(variation):
    return {'lag_s': variation.lag, 'delay_s': variation.delay, 'v_scale': variation.v_scale,
            'w_scale': variation.w_scale, 'slip': variation.slip,
            'start_offset': list(variation.start_offset)}


def _mm(value):
    return '%7.0f' % (1e3 * value) if math.isfinite(value) else '      -'


def format_tables(result):
    """The printed tables of :func:`run_benchmark`'s result."""
    controllers = result['controllers']
    family = result['family']
    lines = ['Family: %d Latin-hypercube draws x %d trajectories (seed %d); RMS position error [mm]'
             % (result['draws'], len(result['trajectories']), result['seed'])]
    header = '%-13s %7s %7s %7s %7s  %-34s %8s %13s' % (
        'controller', 'mean', 'median', 'p90', 'worst', 'win rate (same draw)', 'diverged',
        'goals missed')
    lines += [header, '-' * len(header)]
    for controller in controllers:
        s = family[controller]
        wins = ', '.join('%s %.0f%%' % (other, 100 * rate) for other, rate in s['win_rate'].items())
        lines.append('%-13s %s %s %s %s  %-34s %4d/%-3d %5d/%-3d (%d near)' % (
            controller, _mm(s['mean_rms_m']), _mm(s['median_rms_m']), _mm(s['p90_rms_m']),
            _mm(s['worst_rms_m']), 'vs ' + wins if wins else '-', s['diverged'], s['runs'],
            s['goals_missed'], s['noise_free_runs'], s['goals_missed_ending_near']))
    limit, after = result['divergence']
    lines.append('diverged: cross-track above %.0f mm later than %.0f s after the start; goals missed: '
                 'noise-free runs in' % (1e3 * limit, after))
    lines.append('which the controller never declared the goal (near: of those, ending within '
                 '%.0f mm of it)' % (1e3 * result['goal_near_m']))
    if 'mean_over_best_peer' in family.get(REFERENCE, {}):
        lines.append('%s / best peer: mean %.2f, worst %.2f' % (
            REFERENCE, family[REFERENCE]['mean_over_best_peer'],
            family[REFERENCE]['worst_over_best_peer']))
    lines.append('')
    lines.append('One-factor sweeps: mean RMS position error over the trajectories [mm] '
                 '(diverged runs in brackets)')
    header = '%-26s' % 'plant corner' + ''.join(' %16s' % c for c in controllers) + \
        ('  %s/best peer' % REFERENCE if REFERENCE in controllers else '')
    lines += [header, '-' * len(header)]
    for row in result['sweeps']:
        cells = ''.join(' %11s %4s' % (_mm(row['controllers'][c]['mean_rms_m']).strip(),
                                       '(%d)' % row['controllers'][c]['diverged'])
                        for c in controllers)
        ratio = row.get('hinf_over_best_peer')
        lines.append('%-26s%s%s' % (row['corner'], cells,
                                    '  %.2f' % ratio if ratio is not None else ''))
    return '\n'.join(lines)


def _limit_task(task):
    """(corner index, trajectory name, limit metrics) for one noise-free sweep corner."""
    index, draw, name = task
    if 'limits' not in _CACHE:
        _CACHE['limits'] = load_robot_limits()
    _, metrics = limit_metrics(_trajectory(name), _CACHE['limits'], draw.variation)
    return index, name, metrics


def sweep_limits(config, controllers, trajectories=BUILTIN_TRAJECTORIES, processes=None):
    """The physical limit (``evaluate --controller limit``) at every deterministic sweep corner
    (no slip, no odometry noise): per corner the mean limit over the trajectories and each
    controller's mean RMS over the same window divided by it."""
    corners = sweep_corners(config)
    tasks = [(index, draw, name) for index, (_, _, draw) in enumerate(corners)
             if not draw.noise and not draw.variation.slip for name in trajectories]
    with multiprocessing.Pool(processes or os.cpu_count() or 1) as pool:
        results = pool.map(_limit_task, tasks, chunksize=1)
    rows = []
    for index, (_, _, draw) in enumerate(corners):
        mine = [m for i, _, m in results if i == index]
        if not mine:
            continue
        limit = float(np.mean([m['rms_position_error_m'] for m in mine]))
        rows.append({'corner': draw.label, 'limit_m': limit, 'over_limit': {
            c: float(np.mean([m['%s_window_rms_m' % c] for m in mine])) / limit
            for c in controllers}})
    return rows


def format_limits(rows, controllers):
    lines = ['', 'Physical limit at the deterministic sweep corners (mean over the trajectories of '
             'the best RMS any controller could reach; each controller\'s mean over the same '
             'window / the limit)']
    header = '%-26s %9s' % ('plant corner', 'limit') + ''.join(' %13s' % c for c in controllers)
    lines += [header, '-' * len(header)]
    for row in rows:
        lines.append('%-26s %7.0fmm' % (row['corner'], 1e3 * row['limit_m']) +
                     ''.join(' %13.2f' % row['over_limit'][c] for c in controllers))
    return '\n'.join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help="the config's quick: section (fewer draws, the sweeps' extremes)")
    parser.add_argument('--json', metavar='PATH', help='write the summary and every run here')
    parser.add_argument('--processes', type=int, default=None,
                        help='worker processes (default: os.cpu_count())')
    parser.add_argument('--config', metavar='YAML', help='default: config/robustness.yaml')
    parser.add_argument('--limit', action='store_true',
                        help='also the physical limit at the deterministic sweep corners '
                             '(minutes: one optimisation per corner and trajectory)')
    parser.add_argument('--controllers', metavar='A,B', default=','.join(CONTROLLERS),
                        help='comma-separated controllers to run (default: %(default)s)')
    options = parser.parse_args(argv)
    controllers = tuple(name.strip() for name in options.controllers.split(',') if name.strip())
    unknown = [name for name in controllers if name not in CONTROLLERS]
    if not controllers or unknown or len(set(controllers)) != len(controllers):
        print('bench_robustness: error: --controllers must list distinct names from %s, got %r'
              % (', '.join(CONTROLLERS), options.controllers), file=sys.stderr)
        return 2
    try:
        config = load_robustness_config(options.config, quick=options.quick)
    except ConfigError as error:
        print('bench_robustness: error: %s' % error, file=sys.stderr)
        return 2
    if options.processes is not None and options.processes < 1:
        print('bench_robustness: error: --processes must be >= 1, got %d' % options.processes,
              file=sys.stderr)
        return 2
    started = time.perf_counter()
    step = [0]

    def progress(done, total):
        if done == total or done >= step[0]:
            print('bench_robustness: %d/%d runs, %.0f s' % (done, total, time.perf_counter() - started),
                  file=sys.stderr, flush=True)
            step[0] = done + max(1, total // 10)

    result = run_benchmark(config, controllers=controllers, processes=options.processes,
                           progress=progress)
    elapsed = time.perf_counter() - started
    if options.limit:
        result['sweep_limits'] = sweep_limits(config, controllers, processes=options.processes)
    print(format_tables(result))
    if options.limit:
        print(format_limits(result['sweep_limits'], controllers))
    print('\n%d runs in %.1f s wall on %d processes%s' % (
        len(result['runs']), elapsed, options.processes or os.cpu_count() or 1,
        ' (--quick)' if options.quick else ''))
    if options.json:
        result['wall_time_s'] = elapsed
        with open(options.json, 'w', encoding='utf-8') as handle:
            json.dump(json_ready(result), handle, indent=1, sort_keys=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
