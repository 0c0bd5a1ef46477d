"""Tuning searches: the bounded, written-down search every controller gets (the baselines':
``docs/baseline_tuning.md``; the H-infinity tracker's: ``docs/hinf_tuning.md``).

Same harness, score and budget for all: every built-in trajectory through the closed-loop
evaluator, score = mean RMS position error, a configuration that misses any goal ranks last, a
grid larger than the budget (``baselines.tuning.budget``) refused.

    python -m robust_tracker.evaluate.tuning {hinf,kanayama,mppi,pure_pursuit}   # ranked table
"""
import argparse
import dataclasses
import itertools
import math
import sys

from ..config import ConfigError, config_path, load_yaml, require
from ..control.baselines import load_baseline_config
from ..control.hinf import make_hinf_tracker
from ..control.kanayama import KanayamaController
from ..control.mppi import MppiController
from ..control.pure_pursuit import PurePursuitController
from ..reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory
from ..sim.robot import load_robot_limits
from .closed_loop import run_closed_loop, run_metrics

BASELINE_CLASSES = {'kanayama': KanayamaController, 'pure_pursuit': PurePursuitController,
                    'mppi': MppiController}


@dataclasses.dataclass
class TuningRow:
    """One evaluated configuration."""

    overrides: dict        # parameter values that differ from the base configuration
    score: float           # mean over trajectories of the tuning metric [m] (inf: a run failed)
    failures: int          # trajectories whose goal the controller did not reach
    per_trajectory: dict   # trajectory name -> metrics dict of robust_tracker.evaluate.closed_loop.run_metrics


def tuning_grid(controller_name, config=None):
    """The search space of ``controller_name`` from ``baselines.tuning`` in the config: a list
    of override dicts, the Cartesian product of the ``axes`` (each axis a list of values or of
    dicts of values that vary together)."""
    config = config or load_baseline_config()
    section = config['tuning'].get(controller_name)
    if not isinstance(section, dict) or not isinstance(section.get('axes'), dict):
        raise ConfigError('%s: missing baselines.tuning.%s.axes' % (config['path'], controller_name))
    return grid_from_axes(section['axes'], config['path'])


def grid_from_axes(axes_section, path):
    """The Cartesian product of tuning axes as a list of override dicts; each axis is a list of
    values, or of dicts of values that vary together (the H-infinity tracker's search too)."""
    axes = []
    for name, values in axes_section.items():
        if not isinstance(values, list) or not values:
            raise ConfigError('%s: tuning axis %s must be a non-empty list' % (path, name))
        axes.append([dict(value) if isinstance(value, dict) else {name: value} for value in values])
    grid = []
    for combination in itertools.product(*axes):
        overrides = {}
        for part in combination:
            overrides.update(part)
        grid.append(overrides)
    return grid


def tuning_budget(config=None):
    """``baselines.tuning.budget``: the most configurations :func:`tune` may evaluate."""
    config = config or load_baseline_config()
    return require(config['tuning'], 'budget', config['path'], kind=int, minimum=1)


def tune(controller_cls, grid, trajectories=None, budget=24, limits=None,
         metric='rms_position_error_m', base_params=None, odom_noise=None, seed=0):
    """Evaluate at most ``budget`` parameter configurations of ``controller_cls`` in closed loop.

    Each configuration (a dict of overrides of ``base_params``, default the config file) runs on
    every trajectory (default: all built-ins) through
    :func:`robust_tracker.evaluate.closed_loop.run_closed_loop` - the real :class:`PioneerSimulator`, the
    controller stepped every ``sample_time`` (0.1 s) - and is scored by the mean over the
    trajectories of ``metric`` (default the RMS position error against the time-indexed
    reference, the comparison's headline figure). A configuration that misses the goal of any
    trajectory ranks after all that reach every goal. Returns the :class:`TuningRow` list,
    best first. A grid larger than ``budget`` is refused, never silently cut.
    """
    grid = list(grid)
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError('budget must be a positive integer, got %r' % (budget,))
    if not grid:
        raise ConfigError('empty tuning grid')
    if len(grid) > budget:
        raise ConfigError('tuning grid has %d configurations, more than the budget of %d'
                          % (len(grid), budget))
    limits = limits if limits is not None else load_robot_limits()
    if trajectories is None:
        trajectories = [builtin_trajectory(name) for name in BUILTIN_TRAJECTORIES]
    rows = []
    for overrides in grid:
        per_trajectory = {}
        for trajectory in trajectories:
            controller = controller_cls(limits, params=base_params, **overrides)
            run = run_closed_loop(controller, trajectory, limits, seed=seed, odom_noise=odom_noise)
            per_trajectory[trajectory.name] = run_metrics(run, trajectory)
        failures = sum(1 for m in per_trajectory.values()
                       if not (m['goal_reached'] and math.isfinite(m['controller_goal_time_s'])))
        score = sum(m[metric] for m in per_trajectory.values()) / len(per_trajectory)
        rows.append(TuningRow(dict(overrides), float(score), failures, per_trajectory))
    rows.sort(key=lambda row: (row.failures, row.score))
    return rows


def tuning_table(rows, metric='rms_position_error_m'):
    """Markdown table of :func:`tune` rows (mm), best first."""
    names = list(rows[0].per_trajectory)
    keys = sorted({key for row in rows for key in row.overrides})
    head = ['#'] + keys + ['mean %s [mm]' % metric.replace('_m', ''), 'mean cross-track [mm]',
                           'goals missed'] + names
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for rank, row in enumerate(rows, start=1):
        cross = sum(m['rms_cross_track_error_m'] for m in row.per_trajectory.values()) / len(names)
        cells = [str(rank)] + [_fmt(row.overrides.get(key, '')) for key in keys]
        cells += ['%.1f' % (1000 * row.score), '%.1f' % (1000 * cross), str(row.failures)]
        cells += ['%.1f' % (1000 * row.per_trajectory[name][metric]) for name in names]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def _fmt(value):
    if isinstance(value, float):
        return '%g' % value
    return str(value)


def hinf_tuning_grid(path=None):
    """The H-infinity tracker's search space, ``tuning.axes`` of config/tracker.yaml, expanded
    as :func:`tuning_grid` expands the baselines'."""
    path = path or config_path('tracker.yaml')
    section = load_yaml(path).get('tuning')
    if not isinstance(section, dict) or not isinstance(section.get('axes'), dict):
        raise ConfigError('%s: missing tuning.axes' % path)
    return grid_from_axes(section['axes'], path)


def tune_hinf(grid=None, budget=None, limits=None):
    """Rank the H-infinity tracker's settings exactly as the baselines are ranked (:func:`tune`
    on :func:`hinf_tuning_grid` with the baselines' budget). Returns the rows, best first."""
    grid = hinf_tuning_grid() if grid is None else grid
    budget = tuning_budget() if budget is None else budget

    def factory(limits, params=None, **overrides):
        return make_hinf_tracker(limits, **overrides)

    return tune(factory, grid, budget=budget,
                limits=limits if limits is not None else load_robot_limits())


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m robust_tracker.evaluate.tuning',
                                     description='Run one controller\'s tuning search (the '
                                                 'tuning sections of config/baselines.yaml and '
                                                 'config/tracker.yaml) and print the ranked table.')
    parser.add_argument('controller', choices=['hinf'] + sorted(BASELINE_CLASSES))
    args = parser.parse_args(argv)
    budget = tuning_budget()
    if args.controller == 'hinf':
        grid = hinf_tuning_grid()
        rows = tune_hinf(grid, budget=budget)
    else:
        grid = tuning_grid(args.controller)
        rows = tune(BASELINE_CLASSES[args.controller], grid, budget=budget)
    print('%s: %d configurations (budget %d), best %s, score %.1f mm'
          % (args.controller, len(grid), budget, rows[0].overrides, 1000 * rows[0].score))
    print(tuning_table(rows))
    return 0


if __name__ == '__main__':
    sys.exit(main())
