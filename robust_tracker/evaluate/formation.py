"""Slot-error metrics of a formation run (issue 14): how far each robot is from its slot.

A robot's slot error at time t is the distance between its true position and its slot's
reference position at the same time, |p_robot(t) - p_slot(t)| [m] (the slot trajectories of
:func:`robust_tracker.reference.formation.slot_trajectories`). It is the formation's own error:
it includes being late or early on the slot's path, not only being beside it. RMS and max are
taken over the samples from ``settling_time`` after the slot path's first point to its last point
(``metrics.settling_time`` in ``config/formations.yaml``: the robots start on their slots at rest
while the path starts at speed, so the first seconds measure the velocity loop's start-up, not
the formation). :func:`formation_summary` is the JSON object of
``python -m robust_tracker.demo --scenario formation --json``; :func:`draw_formation_figure`
draws all robots in the xy-plane and their slot errors over time, in the style of
:mod:`.plotting`. numpy only, no ROS.
"""
import math

import numpy as np

from ..config import require, require_section
from ..reference.formation import formation_config
from .metrics import MetricsError, _rms, position_samples


def default_settling_time(config_file=None):
    """``metrics.settling_time`` [s] of ``config/formations.yaml`` (or ``config_file``)."""
    data = formation_config(config_file)
    path = config_file or 'config/formations.yaml'
    return require(require_section(data, 'metrics', path), 'settling_time', path, minimum=0.0)


def slot_error(times, xs, ys, slot_trajectory):
    """Slot error [m] of each sample: the distance from the robot's position (xs, ys) [m] at
    ``times`` [s] (on the slot trajectory's clock) to the slot's reference position at the same
    time (held at the first/last point outside the path's time span)."""
    times, xs, ys = position_samples(times, xs, ys)
    if not slot_trajectory.timed:
        raise MetricsError('slot trajectory %r is untimed: a slot error needs a timed slot path'
                           % slot_trajectory.name)
    if not times.size:
        return np.empty(0)
    ref_x, ref_y, _, _, _ = slot_trajectory.sample(times)
    return np.hypot(xs - np.asarray(ref_x), ys - np.asarray(ref_y))


def slot_error_metrics(times, xs, ys, slot_trajectory, settling_time=None):
    """RMS and max slot error [m] of one robot over [t0 + settling_time, t_end] of its slot
    trajectory (t0, t_end: its first and last time; ``settling_time`` [s] defaults to
    :func:`default_settling_time`).

    Returns {'slot_error_rms_m', 'slot_error_max_m', 'samples', 'settling_time_s'}; no sample in
    the window raises :class:`MetricsError` (a run that never reached its slot path's time)."""
    settling = default_settling_time() if settling_time is None else float(settling_time)
    if not (math.isfinite(settling) and settling >= 0.0):
        raise MetricsError('settling_time must be a finite number of seconds >= 0, got %r'
                           % (settling_time,))
    times, xs, ys = position_samples(times, xs, ys)
    start = float(slot_trajectory.t[0]) + settling
    end = float(slot_trajectory.t[-1])
    window = (times >= start) & (times <= end)
    if not window.any():
        raise MetricsError('no sample of %r between %.3f s and %.3f s (settling time %.1f s): '
                           'the run has %d samples from %s to %s s' % (
                               slot_trajectory.name, start, end, settling, times.size,
                               '%.3f' % times.min() if times.size else '-',
                               '%.3f' % times.max() if times.size else '-'))
    errors = slot_error(times[window], xs[window], ys[window], slot_trajectory)
    return {'slot_error_rms_m': _rms(errors), 'slot_error_max_m': float(np.max(errors)),
            'samples': int(errors.size), 'settling_time_s': settling}


def formation_summary(entries):
    """The formation scenario's JSON object {'robots': [{'name', 'slot_error_rms_m',
    'slot_error_max_m'}, ...]} from (name, :func:`slot_error_metrics` result) pairs, in order."""
    return {'robots': [{'name': str(name), 'slot_error_rms_m': float(m['slot_error_rms_m']),
                        'slot_error_max_m': float(m['slot_error_max_m'])} for name, m in entries]}


def draw_formation_figure(runs, path, title='formation', settling_time=None):
    """One PNG: the xy-plane (each slot's reference dashed, each robot's true track solid, the
    formation's shape at its start and end) and each robot's slot error [mm] over time from its
    slot path's start, with the settling time marked. ``runs``: (name, times, xs, ys,
    slot_trajectory) per robot. Returns ``path``."""
    from .plotting import _pyplot
    plt = _pyplot()
    runs = list(runs)
    if not runs:
        raise MetricsError('draw_formation_figure: no robot to draw')
    settling = default_settling_time() if settling_time is None else float(settling_time)
    figure, (xy, error) = plt.subplots(1, 2, figsize=(13, 5.5))
    corners = ([], [])
    for index, (name, times, xs, ys, slot) in enumerate(runs):
        color = 'C%d' % (index % 10)
        times, xs, ys = position_samples(times, xs, ys)
        xy.plot(slot.x, slot.y, '--', color=color, linewidth=1.0)
        xy.plot(xs, ys, '-', color=color, label=name)
        xy.plot(slot.x[0], slot.y[0], 'o', color=color)
        corners[0].append((slot.x[0], slot.y[0]))
        corners[1].append((slot.x[-1], slot.y[-1]))
        t0 = float(slot.t[0])
        error.plot(times - t0, 1e3 * slot_error(times, xs, ys, slot), color=color, label=name)
    for shape in corners:
        closed = shape + shape[:1]
        xy.plot([p[0] for p in closed], [p[1] for p in closed], ':', color='0.5', linewidth=0.8)
    xy.set_xlabel('x [m]')
    xy.set_ylabel('y [m]')
    xy.set_aspect('equal', adjustable='datalim')
    xy.grid(True)
    xy.legend(loc='best', fontsize='small')
    xy.set_title('%s: slots (dashed) and robots' % title)
    error.axvline(settling, color='0.5', linestyle=':', label='settling time')
    error.set_xlabel('t [s] from the path start')
    error.set_ylabel('slot error [mm]')
    error.grid(True)
    error.legend(loc='best', fontsize='small')
    error.set_title('slot error |robot - slot|')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
