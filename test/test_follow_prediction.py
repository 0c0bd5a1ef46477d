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


# -- the convoy: the predecessor's data, the gap, the modes (issue 21) ---------------------------
from robust_tracker.perception.follow_reference import (ConvoyFollower, FollowGap,  # noqa: E402
                                                         PredecessorLink, gap_profile,
                                                         spacing_target)


def link(**changes):
    values = dict(timeout=0.3, max_offset=0.3, window=5.0, lag=0.46, max_acceleration=0.3,
                  acceleration_window=0.5)
    values.update(changes)
    return PredecessorLink(**values)


def drive(predecessor, until, speed=0.3, start=0.0, frame=(0.0, 0.0, 0.0), rate=20.0,
          laser=lambda t, x: (x + 2.0, 0.5)):
    """The predecessor drives along its own x axis at ``speed``: odometry at ``rate`` Hz in a
    frame turned by ``frame`` (x, y, yaw) against the follower's, and the laser's view of it
    (``laser(t, x)`` in the follower's frame) checked at 10 Hz. Returns the last motion."""
    ox, oy, yaw = frame
    c, s = math.cos(yaw), math.sin(yaw)
    result = None
    for k in range(int(round((until - start) * rate)) + 1):
        t = start + k / rate
        x = speed * t
        assert predecessor.add_odometry(t, (ox + c * x, oy + s * x, yaw), speed) is None
        if k % int(rate / 10.0) == 0:
            result = predecessor.motion(t + 0.01, laser(t + 0.01, speed * (t + 0.01)))
    return result


def test_link_takes_fresh_consistent_odometry_in_any_frame():
    for frame in ((0.0, 0.0, 0.0), (5.0, -3.0, 2.0)):       # the predecessor's own odometry frame
        motion, reason = drive(link(), 6.0, frame=frame)
        assert reason == 'fresh' and motion is not None
        assert motion.speed == pytest.approx(0.3) and motion.acceleration == pytest.approx(0.0)
        assert motion.offset < 1e-9 and motion.age == pytest.approx(0.01)


def test_link_refuses_nan_and_out_of_order_messages():
    predecessor = link()
    assert predecessor.add_odometry(1.0, (0.0, 0.0, 0.0), 0.2) is None
    assert 'NaN' in predecessor.add_odometry(1.1, (math.nan, 0.0, 0.0), 0.2)
    assert 'NaN' in predecessor.add_odometry(1.1, (0.0, 0.0, 0.0), math.inf)
    assert 'out of order' in predecessor.add_odometry(0.9, (0.0, 0.0, 0.0), 0.2)
    assert 'out of order' in predecessor.add_odometry(1.0, (0.0, 0.0, 0.0), 0.2)
    assert predecessor.add_command(1.0, 0.3) is None
    assert 'out of order' in predecessor.add_command(0.95, 0.3)
    assert 'NaN' in predecessor.add_command(1.2, math.nan)
    assert predecessor.latest_stamp == 1.0          # nothing refused was taken


def test_link_down_or_clocks_apart_is_stale():
    predecessor = link()
    assert predecessor.motion(0.0, (1.0, 0.0)) == (None, 'no odometry from the predecessor yet')
    drive(predecessor, 2.0)
    motion, reason = predecessor.motion(2.0 + 0.35, (2.7, 0.5))
    assert motion is None and 'older than the scan' in reason and 'predecessor_timeout' in reason
    motion, reason = predecessor.motion(2.0 - 0.5, (2.45, 0.5))
    assert motion is None and 'ahead of the scan' in reason


def test_link_disagreeing_with_the_laser_is_not_used_then_starts_over():
    predecessor = link()
    drive(predecessor, 4.0)
    # the laser jumps to another robot 0.8 m to the side: the distances no longer match
    motion, reason = drive(predecessor, 4.5, start=4.05, laser=lambda t, x: (x + 2.0, 1.3))
    assert motion is None and 'disagrees with the laser by 0.8' in reason
    # odometry that claims twice the travel the laser sees drifts out within the window
    slipping = link()
    motion, reason = drive(slipping, 8.0, laser=lambda t, x: (x / 2.0 + 2.0, 0.5))
    assert motion is None and 'disagrees' in reason
    # after a window of disagreement the check starts over (the odometry may have been reset)
    predecessor = link(window=1.0)
    drive(predecessor, 2.0)
    shifted = lambda t, x: (x + 2.0, 1.3)                                    # noqa: E731
    drive(predecessor, 3.2, start=2.05, laser=shifted)
    motion, reason = drive(predecessor, 3.6, start=3.25, laser=shifted)
    assert reason == 'fresh' and motion is not None


def test_link_acceleration_from_the_command_through_the_base_lag_else_from_the_odometry():
    predecessor = link()
    motion, _ = drive(predecessor, 3.0, speed=0.2)
    assert predecessor.add_command(3.0, 0.25) is None
    motion, _ = predecessor.motion(3.02, (2.6, 0.5))
    assert motion.acceleration == pytest.approx((0.25 - 0.2) / 0.46)
    assert predecessor.add_command(3.05, 1.0) is None                         # beyond the limit
    assert predecessor.motion(3.06, (2.61, 0.5))[0].acceleration == pytest.approx(0.3)
    # no fresh command: the slope of the odometry's speeds over acceleration_window
    ramp = link()
    for k in range(41):
        t = 0.05 * k
        assert ramp.add_odometry(t, (0.2 * t + 0.05 * t * t, 0.0, 0.0), 0.2 + 0.1 * t) is None
    motion, _ = ramp.motion(2.0, (2.6, 0.0))
    assert motion.acceleration == pytest.approx(0.1) and motion.speed == pytest.approx(0.4)


def test_gap_profile_and_spacing_target():
    t = np.array([0.0, 1.0, 2.0, 4.0])
    assert gap_profile(1.0, 1.1, 0.05, t) == pytest.approx([1.0, 1.05, 1.1, 1.1])
    assert gap_profile(1.2, 1.0, 0.05, t) == pytest.approx([1.2, 1.15, 1.1, 1.0])
    assert spacing_target(1.0, 0.5, 0.3) == pytest.approx(1.15)
    assert spacing_target(1.0, 0.5, -0.1) == 1.0           # reversing: the standstill gap


def test_follow_gap_is_continuous_across_policy_changes_and_ramps_back():
    gap = FollowGap(1.0, 0.05)
    assert gap.update(0.0, 0.0, 0.2) == 1.0                 # constant spacing
    # the link drops at 0.2 m/s: the time headway starts from the gap there is
    assert gap.update(0.1, 0.5, 0.2, hold=True) == pytest.approx(1.0)
    assert gap.update(0.2, 0.5, 0.3, hold=True) == pytest.approx(1.05)   # then d = d0 + h v
    assert gap.update(5.0, 0.5, 0.3, hold=True) == pytest.approx(1.05)   # held while falling back
    # the link returns: no jump, then back to follow_distance at the ramp rate
    assert gap.update(5.1, 0.0, 0.3) == pytest.approx(1.05 - 0.005)
    values = [gap.update(5.1 + 0.1 * k, 0.0, 0.3) for k in range(1, 20)]
    assert np.all(np.diff(values) <= 1e-12) and values[-1] == pytest.approx(1.0)
    assert max(abs(b - a) for a, b in zip(values, values[1:])) <= 0.005 + 1e-12
    with pytest.raises(DetectionInputError):
        gap.update(math.nan, 0.0, 0.3)


def test_convoy_follower_modes():
    config = load_leader_follower_config()
    follower = ConvoyFollower(config, cooperative=True, timeout=0.3, max_offset=0.3, lag=0.46,
                              max_acceleration=0.3)
    plan = follower.plan(0.0, (1.0, 0.0), 0.0)
    assert plan.mode == 'fallback' and 'no odometry' in plan.reason and plan.motion is None
    assert plan.time_headway == config.reference.fallback_time_headway
    drive(follower.link, 3.0, speed=0.2)
    plan = follower.plan(3.01, (2.6, 0.5), 0.2)
    assert plan.mode == 'cooperative' and plan.motion.speed == pytest.approx(0.2)
    assert plan.time_headway == 0.0 and plan.gap == pytest.approx(1.0)
    plan = follower.plan(3.5, (2.7, 0.5), 0.3)             # no odometry since 3.0 s
    assert plan.mode == 'fallback' and 'older than the scan' in plan.reason
    assert plan.gap == pytest.approx(1.0)                   # the headway starts where the gap was
    plan = follower.plan(3.6, (2.73, 0.5), 0.35)            # ... then grows with the speed
    assert plan.gap == pytest.approx(1.0 + plan.time_headway * 0.05)
    with pytest.raises(DetectionInputError):
        ConvoyFollower(config, policy='cruise')
    headway = ConvoyFollower(config, policy='time_headway', time_headway=0.4)
    assert headway.plan(0.0, (1.0, 0.0), 0.25).gap == pytest.approx(1.1)  # d0 + h v from the start
