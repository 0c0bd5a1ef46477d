"""Tests of robust_tracker.evaluate.metrics on synthetic runs with known answers."""
import math

import numpy as np
import pytest

from robust_tracker.config import config_path, load_yaml
from robust_tracker.evaluate.metrics import MetricsError, default_goal_tolerance, tracking_metrics
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory

SPEED = 0.5
LINE = Trajectory('line', [0.0, 10.0], [0.0, 5.0], [0.0, 0.0])   # 0.5 m/s along +x for 10 s


def run_times(end=14.0, dt=0.01):
    return np.arange(0.0, end + 1e-9, dt)


def test_goal_tolerance_default_from_config():
    expected = load_yaml(config_path('trajectories.yaml'))['metrics']['goal_tolerance']
    assert default_goal_tolerance() == expected
    t = run_times()
    ref_x, ref_y, _, _, _ = LINE.sample(t)
    assert tracking_metrics(t, ref_x, ref_y, LINE)['goal_tolerance_m'] == expected


def test_perfect_tracking():
    t = run_times()
    x, y, _, _, _ = LINE.sample(t)
    m = tracking_metrics(t, x, y, LINE, goal_tolerance=0.1)
    for key in ('rms_position_error_m', 'max_position_error_m', 'rms_cross_track_error_m',
                'max_cross_track_error_m', 'final_position_error_m'):
        assert m[key] == pytest.approx(0.0, abs=1e-12)
    # within 0.1 m of the end from t = 10 - 0.1 / 0.5 = 9.8 s on, and it stays
    assert m['time_to_goal_s'] == pytest.approx(9.8, abs=0.011)
    assert m['goal_reached'] is True
    assert m['samples'] == t.size and m['duration_s'] == pytest.approx(14.0) and m['timed'] is True
    assert 'max_abs_v' not in m and 'max_abs_w' not in m


def test_lateral_offset_and_time_lag():
    t = run_times()
    x, y, _, _, _ = LINE.sample(t)
    offset = tracking_metrics(t, x, y + 0.2, LINE, goal_tolerance=0.05)
    assert offset['rms_position_error_m'] == pytest.approx(0.2)
    assert offset['max_cross_track_error_m'] == pytest.approx(0.2)
    assert offset['rms_cross_track_error_m'] == pytest.approx(0.2)
    assert offset['final_position_error_m'] == pytest.approx(0.2)
    assert offset['time_to_goal_s'] == math.inf and offset['goal_reached'] is False
    # a robot 1 s behind the reference: 0.5 m of position error, no cross-track error
    lag_x, lag_y, _, _, _ = LINE.sample(t - 1.0)
    lag = tracking_metrics(t, lag_x, lag_y, LINE, goal_tolerance=0.05)
    moving = (t >= 1.0) & (t <= 10.0)
    assert lag['max_position_error_m'] == pytest.approx(SPEED * 1.0, abs=1e-9)
    expected_rms = math.sqrt(np.mean(np.where(moving, 0.5, np.where(t < 1.0, SPEED * t, np.maximum(
        0.0, 5.0 - SPEED * (t - 1.0)))) ** 2))
    assert lag['rms_position_error_m'] == pytest.approx(expected_rms, rel=1e-9)
    assert lag['max_cross_track_error_m'] == pytest.approx(0.0, abs=1e-12)
    assert lag['time_to_goal_s'] == pytest.approx(11.0 - 0.05 / SPEED, abs=0.011)


def test_time_to_goal_counts_the_last_arrival():
    t = np.arange(0.0, 10.0, 1.0)
    d = np.array([3.0, 2.0, 0.01, 0.01, 0.3, 0.02, 0.0, 0.0, 0.01, 0.0])   # leaves the goal at t=4
    xs = 5.0 - d
    m = tracking_metrics(t + 2.0, xs, np.zeros_like(xs), LINE, goal_tolerance=0.05)
    assert m['time_to_goal_s'] == pytest.approx(5.0)      # from the first sample, t = 2
    assert m['final_position_error_m'] == 0.0
    m = tracking_metrics(t, np.full(10, 5.0), np.zeros(10), LINE, goal_tolerance=0.05)
    assert m['time_to_goal_s'] == 0.0                     # there from the start


def test_cross_track_uses_the_path_not_the_clock():
    circle = builtin_trajectory('circle')
    t = np.linspace(0.0, circle.duration, 500)
    # drive the circle 0.1 m outside it and half a lap late
    cx, cy = 0.0, 1.0
    angle = np.pi * 0.5 + np.linspace(0.0, 2 * np.pi, 500)
    xs, ys = cx + 1.1 * np.cos(angle), cy + 1.1 * np.sin(angle)
    m = tracking_metrics(t, xs, ys, circle)
    assert m['max_cross_track_error_m'] == pytest.approx(0.1, abs=1e-3)
    assert m['rms_cross_track_error_m'] == pytest.approx(0.1, abs=1e-3)
    assert m['max_position_error_m'] > 1.5


def test_figure_eight_crossing():
    eight = builtin_trajectory('figure_eight')
    t = np.linspace(0.0, eight.duration, 2000)
    x, y, _, _, _ = eight.sample(t)
    m = tracking_metrics(t, x, y, eight)
    assert m['max_cross_track_error_m'] < 1e-9 and m['max_position_error_m'] < 1e-9
    assert m['goal_reached']


def test_command_extremes():
    t = run_times(end=2.0)
    x, y, _, _, _ = LINE.sample(t)
    m = tracking_metrics(t, x, y, LINE, v_cmd=[0.1, -0.7, 0.3], w_cmd=np.array([0.0, 2.5, -3.0]))
    assert m['max_abs_v'] == pytest.approx(0.7) and m['max_abs_w'] == pytest.approx(3.0)


def test_untimed_path_uses_projection():
    path = Trajectory.from_path('geo', [0.0, 5.0], [0.0, 0.0])
    t = np.linspace(0.0, 10.0, 11)
    xs = np.linspace(0.0, 5.0, 11)
    m = tracking_metrics(t, xs, np.full(11, 0.3), path)
    assert m['timed'] is False
    assert m['rms_position_error_m'] == pytest.approx(0.3)
    assert m['rms_cross_track_error_m'] == pytest.approx(0.3)


def test_no_nan_for_a_single_sample():
    m = tracking_metrics([0.0], [0.0], [0.0], LINE)
    assert all(not (isinstance(value, float) and math.isnan(value)) for value in m.values())
    assert m['final_position_error_m'] == pytest.approx(5.0) and m['time_to_goal_s'] == math.inf


@pytest.mark.parametrize('args, kwargs, message', [
    (([0.0, 1.0], [0.0, math.nan], [0.0, 0.0]), {}, 'NaN/inf'),
    (([0.0, 1.0], [0.0], [0.0, 0.0]), {}, 'same length'),
    (([1.0, 0.0], [0.0, 1.0], [0.0, 0.0]), {}, 'non-decreasing'),
    (([], [], []), {}, 'empty'),
    (([[0.0]], [[0.0]], [[0.0]]), {}, '1-D'),
    ((['a', 1.0], [0.0, 1.0], [0.0, 0.0]), {}, 'numeric'),
    (([0.0, 1.0], [0.0, 1.0], [0.0, 0.0]), {'goal_tolerance': 0.0}, 'goal_tolerance'),
    (([0.0, 1.0], [0.0, 1.0], [0.0, 0.0]), {'goal_tolerance': math.nan}, 'goal_tolerance'),
    (([0.0, 1.0], [0.0, 1.0], [0.0, 0.0]), {'v_cmd': [math.inf]}, 'v_cmd'),
])
def test_bad_input(args, kwargs, message):
    with pytest.raises(MetricsError, match=message):
        tracking_metrics(*args, LINE, **kwargs)
    assert issubclass(MetricsError, ValueError)


def test_bad_trajectory():
    with pytest.raises(MetricsError, match='Trajectory'):
        tracking_metrics([0.0], [0.0], [0.0], {'x': [0, 1]})


# -- divergence -------------------------------------------------------------------------------
def test_divergence_default_from_config():
    data = load_yaml(config_path('robustness.yaml'))['divergence']
    from robust_tracker.evaluate.metrics import default_divergence
    assert default_divergence() == (data['cross_track_m'], data['after_s'])


def _excursion(t, start, end, height):
    """Along LINE on time, but ``height`` m to the left between ``start`` and ``end`` s."""
    x, y, _, _, _ = LINE.sample(t)
    return x, y + np.where((t >= start) & (t <= end), height, 0.0)


@pytest.mark.parametrize('start, end, height, diverged', [
    (3.0, 14.9, 1.2, False),    # far off, but only within the first 15 s
    (15.2, 15.5, 1.2, True),    # briefly far off after 15 s
    (16.0, 20.0, 1.0, False),   # exactly at the threshold is not above it
    (16.0, 20.0, 1.001, True),
    (0.0, 0.0, 0.0, False),     # on the path all along
])
def test_diverged_is_cross_track_above_the_limit_after_the_first_seconds(start, end, height, diverged):
    t = run_times(end=25.0)
    x, y = _excursion(t, start, end, height)
    m = tracking_metrics(t + 100.0, x, y, Trajectory('line', [100.0, 110.0], [0.0, 5.0], [0.0, 0.0]),
                         goal_tolerance=0.05, divergence=(1.0, 15.0))
    assert m['diverged'] is diverged
    assert 'diverged' not in tracking_metrics(t, x, y, LINE, goal_tolerance=0.05)


@pytest.mark.parametrize('divergence', [(0.0, 15.0), (1.0, -1.0), (math.nan, 15.0), (1.0,), 'x'])
def test_bad_divergence_rejected(divergence):
    t = run_times()
    x, y, _, _, _ = LINE.sample(t)
    with pytest.raises(MetricsError, match='divergence'):
        tracking_metrics(t, x, y, LINE, divergence=divergence)
