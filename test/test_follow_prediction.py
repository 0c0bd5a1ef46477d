"""The leader's predicted motion in the follower's timed reference: its speed trend
(LeaderSpeedTrend), the travel it implies (predicted_travel) and both reference builders of
leader_follower_node taking it (no rclpy: the node module's pure functions)."""
import dataclasses
import math

import numpy as np
import pytest

from robust_tracker.perception.config import DetectionInputError, load_leader_follower_config
from robust_tracker.perception.follow_reference import LeaderSpeedTrend, predicted_travel
from robust_tracker.perception.leader_tracker import LeaderTracker
from robust_tracker.sim.laser import load_laser_config, simulate_scan

lfn = pytest.importorskip('robust_tracker.nodes.leader_follower_node')

CONFIG = load_leader_follower_config()
REF = CONFIG.reference


def trend_config(**changes):
    return dataclasses.replace(REF, **changes)


# -- predicted_travel ---------------------------------------------------------------------------
def test_travel_at_constant_speed_is_speed_times_time():
    t = np.linspace(0.0, 2.0, 21)
    assert predicted_travel(0.3, 0.0, t, 1.5) == pytest.approx(0.3 * t)


def test_travel_accelerates_then_holds_the_speed_bound():
    t = np.array([0.0, 1.0, 2.0, 4.0])
    # 0.2 m/s + 0.2 m/s^2 reaches 0.5 m/s at 1.5 s, then holds it
    travel = predicted_travel(0.2, 0.2, t, 0.5)
    assert travel[:3] == pytest.approx([0.0, 0.3, 0.2 * 1.5 + 0.1 * 1.5 ** 2 + 0.5 * 0.5])
    assert travel[3] - travel[2] == pytest.approx(2 * 0.5)


def test_decelerating_leader_stops_and_stays():
    t = np.array([0.0, 0.5, 1.0, 3.0])
    travel = predicted_travel(0.3, -0.3, t, 1.5)       # stops after 1 s, 0.15 m on
    assert travel == pytest.approx([0.0, 0.15 - 0.0375, 0.15, 0.15])


def test_unbounded_speed_is_a_parabola():
    t = np.array([0.0, 1.0, 2.0])
    assert predicted_travel(0.1, 0.2, t, math.inf) == pytest.approx(0.1 * t + 0.1 * t * t)


# -- LeaderSpeedTrend ---------------------------------------------------------------------------
def feed(trend, speeds, rate=10.0, heading=0.4):
    """Feed speeds at ``rate`` Hz along ``heading``; return (stamps, accelerations)."""
    out = []
    for k, v in enumerate(speeds):
        out.append(trend.update(k / rate, (v * math.cos(heading), v * math.sin(heading))))
    return np.arange(len(speeds)) / rate, np.array(out)


def test_trend_is_the_slope_of_the_speed_after_the_settling_time():
    trend = LeaderSpeedTrend(trend_config(acceleration_settle=1.0, max_acceleration=1.0))
    t, a = feed(trend, [0.1 + 0.2 * k / 10.0 for k in range(40)])
    assert np.all(a[t < 1.0 - 1e-9] == 0.0)
    assert a[t >= 1.0] == pytest.approx(0.2)


def test_trend_is_bounded_by_max_acceleration():
    trend = LeaderSpeedTrend(trend_config(acceleration_settle=0.0, max_acceleration=0.3))
    _, up = feed(trend, [0.1 * k for k in range(15)])          # 1 m/s^2
    trend.reset()
    _, down = feed(trend, [1.5 - 0.1 * k for k in range(15)])
    assert up[-1] == pytest.approx(0.3) and down[-1] == pytest.approx(-0.3)


def test_trend_off_with_a_zero_window_and_restarts_when_time_jumps_back():
    off = LeaderSpeedTrend(trend_config(acceleration_window=0.0, acceleration_settle=0.0))
    _, a = feed(off, [0.1 * k for k in range(20)])
    assert np.all(a == 0.0)
    trend = LeaderSpeedTrend(trend_config(acceleration_settle=0.5, max_acceleration=1.0))
    feed(trend, [0.02 * k for k in range(20)])
    assert trend.update(0.3, (0.1, 0.0)) == 0.0        # history restarted: settling again
    with pytest.raises(DetectionInputError):
        trend.update(5.0, (math.nan, 0.0))


def scan_of_a_box_leader(leader_x, laser):
    return simulate_scan(laser.sensor_pose((0.0, 0.0, 0.0)), laser,
                         boxes=[(leader_x, 0.0, 0.0, CONFIG.leader_length, CONFIG.leader_width)])


@pytest.mark.parametrize('acceleration', [0.0, 0.15])
def test_trend_of_a_tracked_leader_box_measures_its_acceleration(acceleration):
    """The whole chain on simulated scans: a Pioneer-sized box driving away from a static laser
    at 0.2 m/s, accelerating at ``acceleration`` from 3 s; the trend after its settling time
    reads that acceleration (a steady leader: none), within what the velocity filter's noise
    leaves."""
    laser = load_laser_config()
    tracker = LeaderTracker(CONFIG, laser_mount=laser.mount)
    trend = LeaderSpeedTrend(CONFIG)
    rng = np.random.default_rng(3)
    stamp, readings = 0.0, []
    for _ in range(68):                 # ends 4.3 m away: inside track_max_range
        stamp += 0.1 + rng.normal(0.0, 0.003)
        moving = max(0.0, stamp - 0.5)
        late = max(0.0, stamp - 3.0)
        x = 1.5 + 0.2 * moving + 0.5 * acceleration * late * late
        estimate = tracker.update(stamp, (0.0, 0.0, 0.0), scan_of_a_box_leader(x, laser),
                                  laser.angle_min, laser.angle_increment, laser.range_min,
                                  laser.range_max, laser.angle_max)
        if estimate.valid:
            readings.append((stamp, trend.update(stamp, estimate.velocity)))
        else:
            trend.reset()
    late = np.array([a for t, a in readings if t > 5.0])
    assert late.size > 15
    assert np.median(late) == pytest.approx(acceleration, abs=0.04)
    assert np.max(np.abs(late - acceleration)) < 0.12


# -- the references ------------------------------------------------------------------------------
def test_euclidean_reference_predicts_an_accelerating_leader():
    track = np.array([[0.0, 0.0], [1.0, 0.0], [2.4, 0.0]])
    args = (track, (2.4, 0.0), (0.2, 0.0), 1.0, 2.0)
    t, x, _, _ = lfn.distance_keeping_reference(*args)
    ta, xa, _, _ = lfn.distance_keeping_reference(*args, acceleration=0.2, max_speed=1.5)
    assert x[-1] == pytest.approx(2.4 + 0.2 * 2.0 - 1.0)
    assert xa[-1] == pytest.approx(2.4 + 0.2 * 2.0 + 0.1 * 4.0 - 1.0)
    assert xa[0] == pytest.approx(x[0])                 # the point now is where it was
    assert np.all(np.diff(xa) > 0.0)


def test_along_track_reference_predicts_a_decelerating_leader():
    track = np.array([[0.0, 0.0], [3.0, 0.0]])
    t, x, _, _ = lfn.timed_reference(track, 1.0, 0.3, 2.0, acceleration=-0.3, max_speed=1.5)
    # starts 1 m behind the leader, stops after 1 s and 0.15 m
    assert x[0] == pytest.approx(2.0)
    assert x[-1] == pytest.approx(2.15)
    assert np.all(np.diff(x) >= -1e-12)
