"""Tracking-quality figures of a recorded or simulated run against a reference trajectory.

The paper judges its controller by the position error against the time-indexed reference
(Figs. 10-11: "a maximum error of about 100 mm", smaller than half the 330 mm axle distance) and
by arriving at the end "in a precise way" and staying there. :func:`tracking_metrics` computes
those figures, plus the cross-track error against the path geometry (via
:func:`robust_tracker.reference.trajectories.project_onto_polyline`) and the command extremes. Pure numpy.
"""
import math

import numpy as np

from ..config import config_path, load_yaml, require
from ..reference.trajectories import Trajectory


class MetricsError(ValueError):
    """The samples handed to :func:`tracking_metrics` are unusable (the message says why)."""


def default_goal_tolerance(config_file=None):
    """``metrics.goal_tolerance`` [m] from ``config/trajectories.yaml`` (or ``config_file``)."""
    path = config_file or config_path('trajectories.yaml')
    return require(load_yaml(path), 'metrics.goal_tolerance', path, positive=True)


def default_divergence(config_file=None):
    """``(divergence.cross_track_m [m], divergence.after_s [s])`` of ``config/robustness.yaml``
    (or ``config_file``): the thresholds of ``tracking_metrics(..., divergence=...)``."""
    path = config_file or config_path('robustness.yaml')
    data = load_yaml(path)
    return (require(data, 'divergence.cross_track_m', path, positive=True),
            require(data, 'divergence.after_s', path, minimum=0.0))


def _vector(value, what):
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MetricsError('%s must be numeric' % what) from None
    if array.ndim != 1:
        raise MetricsError('%s must be a 1-D array, got shape %s' % (what, array.shape))
    if array.size == 0:
        raise MetricsError('%s is empty' % what)
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise MetricsError('%s[%d] is %r (NaN/inf not allowed)' % (what, bad[0], float(array[bad[0]])))
    return array


def _rms(values):
    return float(np.sqrt(np.mean(values * values)))


def position_samples(times, xs, ys):
    """``times`` [s], ``xs``, ``ys`` [m] as finite 1-D float arrays of one length, or
    :class:`MetricsError` naming the bad one (the check of every metric over sampled positions)."""
    times = _vector(times, 'times')
    xs = _vector(xs, 'xs')
    ys = _vector(ys, 'ys')
    if not times.size == xs.size == ys.size:
        raise MetricsError('times, xs and ys must have the same length, got %d, %d and %d'
                           % (times.size, xs.size, ys.size))
    return times, xs, ys


def tracking_metrics(times, xs, ys, trajectory, v_cmd=None, w_cmd=None, goal_tolerance=None,
                     config_file=None, divergence=None):
    """Figures of merit of the robot positions (xs, ys) [m] at ``times`` [s].

    ``times`` are on the trajectory's clock (the time-indexed reference is
    ``trajectory.sample(times)``) and must be non-decreasing. Averages are over the samples, so
    sample at a constant rate. Returns a dict:

    - ``rms_position_error_m``, ``max_position_error_m``: distance to the time-indexed reference
      point (for an untimed path, which has none, to the closest path point: the cross-track
      error);
    - ``rms_cross_track_error_m``, ``max_cross_track_error_m``: distance to the closest point of
      the path polyline (:func:`~robust_tracker.reference.trajectories.project_onto_polyline`);
    - ``final_position_error_m``: distance of the last sample to the final reference point;
    - ``time_to_goal_s``: time from ``times[0]`` until the robot is within ``goal_tolerance``
      [m] of the final point and stays within it to the last sample; ``float('inf')`` if it never
      settles there (``goal_reached`` is then False);
    - ``goal_tolerance_m``, ``goal_reached``, ``duration_s``, ``samples``, ``timed``;
    - ``max_abs_v`` [m/s] / ``max_abs_w`` [rad/s] when the command arrays ``v_cmd`` / ``w_cmd``
      are given (any length);
    - ``diverged`` when ``divergence = (cross_track_m, after_s)`` is given (see
      :func:`default_divergence`): True when the cross-track error exceeds ``cross_track_m`` at a
      sample more than ``after_s`` seconds after ``times[0]``.

    ``goal_tolerance`` defaults to ``metrics.goal_tolerance`` of ``config/trajectories.yaml``.
    Invalid input raises :class:`MetricsError`; no NaN is ever returned.
    """
    if not isinstance(trajectory, Trajectory):
        raise MetricsError('trajectory must be a Trajectory, got %r' % (type(trajectory).__name__,))
    times, xs, ys = position_samples(times, xs, ys)
    if np.any(np.diff(times) < 0.0):
        bad = int(np.flatnonzero(np.diff(times) < 0.0)[0])
        raise MetricsError('times must be non-decreasing, but times[%d] = %r > times[%d] = %r'
                           % (bad, float(times[bad]), bad + 1, float(times[bad + 1])))
    if goal_tolerance is None:
        goal_tolerance = default_goal_tolerance(config_file)
    if isinstance(goal_tolerance, bool) or not isinstance(goal_tolerance, (int, float)) \
            or not math.isfinite(goal_tolerance) or goal_tolerance <= 0.0:
        raise MetricsError('goal_tolerance must be a finite number > 0 m, got %r' % (goal_tolerance,))
    if divergence is not None:
        try:
            limit, after = (float(value) for value in divergence)
        except (TypeError, ValueError):
            raise MetricsError('divergence must be (cross_track_m, after_s), got %r'
                               % (divergence,)) from None
        if not (math.isfinite(limit) and limit > 0.0 and math.isfinite(after) and after >= 0.0):
            raise MetricsError('divergence needs cross_track_m > 0 and after_s >= 0, both finite, '
                               'got %r' % (divergence,))

    _, cross_track, _, _, _ = trajectory.project(xs, ys)
    if trajectory.timed:
        ref_x, ref_y, _, _, _ = trajectory.sample(times)
        position_error = np.hypot(xs - ref_x, ys - ref_y)
    else:
        position_error = cross_track
    goal_x, goal_y, _ = trajectory.final_pose()
    to_goal = np.hypot(xs - goal_x, ys - goal_y)
    outside = np.flatnonzero(to_goal > goal_tolerance)
    if outside.size == 0:
        time_to_goal = 0.0
    elif outside[-1] == to_goal.size - 1:
        time_to_goal = math.inf
    else:
        time_to_goal = float(times[outside[-1] + 1] - times[0])
    result = {
        'rms_position_error_m': _rms(position_error),
        'max_position_error_m': float(position_error.max()),
        'rms_cross_track_error_m': _rms(cross_track),
        'max_cross_track_error_m': float(cross_track.max()),
        'final_position_error_m': float(to_goal[-1]),
        'time_to_goal_s': time_to_goal,
        'goal_reached': bool(math.isfinite(time_to_goal)),
        'goal_tolerance_m': float(goal_tolerance),
        'duration_s': float(times[-1] - times[0]),
        'samples': int(times.size),
        'timed': bool(trajectory.timed),
    }
    if divergence is not None:
        late = times - times[0] > after
        result['diverged'] = bool(np.any(cross_track[late] > limit))
    if v_cmd is not None:
        result['max_abs_v'] = float(np.max(np.abs(_vector(v_cmd, 'v_cmd'))))
    if w_cmd is not None:
        result['max_abs_w'] = float(np.max(np.abs(_vector(w_cmd, 'w_cmd'))))
    return result


def json_ready(value):
    """``value`` for strict JSON: non-finite floats become None, through nested dicts, lists and
    tuples (every ``--json`` output of the package goes through this)."""
    if isinstance(value, dict):
        return {key: json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
