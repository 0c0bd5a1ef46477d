"""Tests of robust_tracker.sim.simulator: exact integration of eq. (1), velocity loop, limits, timeout,
odometry noise, and the velocity-lag fit on the real Neato bag."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from robust_tracker.sim.robot import OdometryNoise, load_odometry_noise, load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator, SimulatorError, arc_step, fit_velocity_lag, velocity_lag_response


@pytest.fixture
def limits():
    return load_robot_limits()


@pytest.fixture
def fast_limits(limits):
    """The Pioneer with acceleration limits far away, so the lag alone shapes the response."""
    return dataclasses.replace(limits, max_linear_acceleration=1e3, max_angular_acceleration=1e3)


def settle(sim, v, w, seconds=40.0, dt=0.05):
    """Hold the command (v, w) until the velocity loop has converged to it."""
    for _ in range(int(seconds / dt)):
        sim.command(v, w)
        sim.step(dt)
    assert sim.velocity == pytest.approx((v, w), abs=1e-12)


def euler_reference(limits, commands, dt_cmd, pose, substeps=2000):
    """The same continuous model (rate-limited first-order lag + eq. (1)) by fine explicit Euler."""
    x, y, th = pose
    v = w = 0.0
    tau = limits.velocity_time_constant
    h = dt_cmd / substeps
    for uv, uw in commands:
        for _ in range(substeps):
            dv = max(-limits.max_linear_acceleration, min(limits.max_linear_acceleration, (uv - v) / tau))
            dw = max(-limits.max_angular_acceleration, min(limits.max_angular_acceleration, (uw - w) / tau))
            x += h * v * math.cos(th)
            y += h * v * math.sin(th)
            th += h * w
            v += h * dv
            w += h * dw
    return x, y, th, v, w


def test_exact_integration_matches_fine_euler(limits):
    rng = np.random.default_rng(3)
    dt = 0.02
    commands = [(0.3 + 0.5 * math.sin(0.05 * k), 1.5 * math.sin(0.031 * k) + 0.4 * rng.standard_normal())
                for k in range(150)]
    sim = PioneerSimulator(limits, pose=(0.5, -0.2, 0.3))
    for v, w in commands:
        sim.command(v, w)
        sim.step(dt)
    x, y, th, v, w = euler_reference(limits, commands, dt, (0.5, -0.2, 0.3))
    sx, sy, sth = sim.pose
    assert math.hypot(sx - x, sy - y) < 5e-5         # Euler's own error at h = 1e-5 s dominates
    assert abs(math.remainder(sth - th, 2 * math.pi)) < 5e-5
    assert sim.velocity == pytest.approx((v, w), abs=2e-5)
    # and the coarse step is far more accurate than Euler at the same step
    coarse = euler_reference(limits, commands, dt, (0.5, -0.2, 0.3), substeps=1)
    assert math.hypot(coarse[0] - x, coarse[1] - y) > 10 * math.hypot(sx - x, sy - y)


def test_velocity_loop_is_exact_first_order_lag(fast_limits):
    sim = PioneerSimulator(fast_limits)
    tau = fast_limits.velocity_time_constant
    for k in range(1, 101):
        sim.command(0.4, 0.0)
        sim.step(0.013)
        expected = 0.4 * (1.0 - math.exp(-k * 0.013 / tau))
        assert sim.velocity[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize('dt', [0.01, 0.02, 0.5, 2.0])
def test_settled_circle_is_exact_for_any_step(limits, dt):
    v, w = 0.5, 0.8
    sim = PioneerSimulator(limits, pose=(1.0, 2.0, 0.0))
    settle(sim, v, w)
    x0, y0, th0 = sim.pose
    radius = v / w
    cx, cy = x0 - radius * math.sin(th0), y0 + radius * math.cos(th0)
    duration = 12.0
    for _ in range(int(round(duration / dt))):
        sim.command(v, w)
        sim.step(dt)
    th = th0 + w * duration
    assert sim.pose[0] == pytest.approx(cx + radius * math.sin(th), abs=1e-9)
    assert sim.pose[1] == pytest.approx(cy - radius * math.cos(th), abs=1e-9)
    assert abs(math.remainder(sim.pose[2] - th, 2 * math.pi)) < 1e-9


def test_straight_line_limit(limits):
    sim = PioneerSimulator(limits, pose=(0.0, 0.0, math.pi / 6))
    settle(sim, 0.6, 0.0)
    x0, y0, _ = sim.pose
    for _ in range(100):
        sim.command(0.6, 0.0)
        sim.step(0.1)
    assert sim.pose[0] - x0 == pytest.approx(6.0 * math.cos(math.pi / 6), abs=1e-12)
    assert sim.pose[1] - y0 == pytest.approx(6.0 * math.sin(math.pi / 6), abs=1e-12)
    # W -> 0: no division blow-up, continuous with the straight line and with the arc formula
    for rotation in (0.0, 1e-300, 1e-12, -1e-9, 1e-5, 1.9e-4, 2.1e-4, 1e-3):
        x, y, th = arc_step(0.0, 0.0, 0.3, 1.0, rotation)
        if rotation:
            radius = 1.0 / rotation
            ex = radius * (math.sin(0.3 + rotation) - math.sin(0.3))
            ey = -radius * (math.cos(0.3 + rotation) - math.cos(0.3))
        else:
            ex, ey = math.cos(0.3), math.sin(0.3)
        if rotation:  # the textbook formula loses ~1e-16 / rotation to cancellation
            assert (x, y) == pytest.approx((ex, ey), abs=1e-12 + 1e-15 / abs(rotation))
        assert (x, y) == pytest.approx((math.cos(0.3), math.sin(0.3)), abs=abs(rotation) + 1e-15)
        assert th == 0.3 + rotation


def test_step_response_reaches_63_percent_at_tau(fast_limits):
    tau = fast_limits.velocity_time_constant
    sim = PioneerSimulator(fast_limits)
    sim.command(0.5, 1.0)
    steps = 50
    for _ in range(steps):
        sim.step(tau / steps)
    v, w = sim.velocity
    assert v / 0.5 == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    assert w / 1.0 == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)


def test_speed_and_acceleration_limits_respected(limits):
    sim = PioneerSimulator(limits)
    dt = 0.01
    previous = (0.0, 0.0)
    peak = [0.0, 0.0]
    for k in range(4000):
        sign = 1.0 if (k // 1000) % 2 == 0 else -1.0
        sim.command(sign * 5.0, -sign * 20.0)   # far beyond both speed limits
        sim.step(dt)
        v, w = sim.velocity
        assert abs(v) <= limits.max_linear_velocity + 1e-12
        assert abs(w) <= limits.max_angular_velocity + 1e-12
        assert abs(v - previous[0]) <= limits.max_linear_acceleration * dt + 1e-12
        assert abs(w - previous[1]) <= limits.max_angular_acceleration * dt + 1e-12
        peak = [max(peak[0], abs(v)), max(peak[1], abs(w))]
        previous = (v, w)
    # the limits are reached, not just respected
    assert peak[0] == pytest.approx(limits.max_linear_velocity, rel=1e-3)
    assert peak[1] == pytest.approx(limits.max_angular_velocity, rel=1e-3)
    assert sim.target == (-limits.max_linear_velocity, limits.max_angular_velocity)


def test_rate_limited_ramp_is_exact(limits):
    """A large step ramps at exactly the acceleration limit until the error is a*tau."""
    sim = PioneerSimulator(limits)
    sim.command(1.0, 0.0)
    sim.step(1.0)
    assert sim.velocity[0] == pytest.approx(limits.max_linear_acceleration * 1.0, abs=1e-12)
    assert sim.pose[0] == pytest.approx(0.5 * limits.max_linear_acceleration, abs=1e-12)


def test_command_timeout_stops_the_robot(limits):
    sim = PioneerSimulator(limits)
    sim.command(0.5, 0.5)
    dt = 0.02
    for _ in range(int(limits.command_timeout / dt) - 1):
        assert sim.target == (0.5, 0.5)
        sim.step(dt)
    assert sim.velocity[0] > 0.0
    for _ in range(int(20.0 / dt)):
        sim.step(dt)
    assert sim.target == (0.0, 0.0)
    assert sim.velocity == pytest.approx((0.0, 0.0), abs=1e-9)
    stopped = sim.pose
    sim.step(1.0)
    assert sim.pose == pytest.approx(stopped, abs=1e-9)
    # refreshing the command keeps it alive
    sim2 = PioneerSimulator(limits)
    for _ in range(int(5.0 / dt)):
        if sim2.steps % 10 == 0:
            sim2.command(0.5, 0.0)
        sim2.step(dt)
    assert sim2.velocity[0] == pytest.approx(0.5, rel=1e-3)


def test_command_delay(fast_limits):
    sim = PioneerSimulator(dataclasses.replace(fast_limits, command_delay=0.2))
    for _ in range(20):
        sim.command(0.3, 0.0)
        sim.step(0.01)
    assert sim.velocity == (0.0, 0.0)     # the first command acts at t = 0.2 s, after this step
    for _ in range(500):
        sim.command(0.3, 0.0)
        sim.step(0.01)
    assert sim.velocity[0] == pytest.approx(0.3, rel=1e-4)
    sim.run(5.0, 0.01)                    # commands stop: the last one times out 0.5 s after it acts
    assert sim.velocity[0] == pytest.approx(0.0, abs=1e-4)


def drive(sim, seconds=20.0, dt=0.02):
    for k in range(int(seconds / dt)):
        sim.command(0.5, 0.3 * math.sin(0.01 * k))
        sim.step(dt)
    return sim


def test_odometry_noise_reproducible_and_absent_without(limits):
    noise = load_odometry_noise()
    assert not noise.is_zero
    a = drive(PioneerSimulator(limits, seed=7, odom_noise=noise))
    b = drive(PioneerSimulator(limits, seed=7, odom_noise=noise))
    c = drive(PioneerSimulator(limits, seed=8, odom_noise=noise))
    clean = drive(PioneerSimulator(limits, seed=7))
    zero = drive(PioneerSimulator(limits, seed=7, odom_noise=OdometryNoise()))
    assert a.odom_pose == b.odom_pose
    assert a.odom_pose != c.odom_pose
    assert a.pose == clean.pose               # noise never touches the true pose
    assert a.odom_pose != a.pose
    assert math.dist(a.odom_pose[:2], a.pose[:2]) < 2.0
    assert clean.odom_pose == clean.pose
    assert zero.odom_pose == zero.pose


def test_odometry_noise_statistics(fast_limits):
    """Distance error std grows as distance_sigma * sqrt(distance); heading bias = drift * distance."""
    noise = OdometryNoise(distance_sigma=0.02, rotation_per_distance_sigma=0.01, heading_drift=0.01)
    instant = dataclasses.replace(fast_limits, velocity_time_constant=0.0)
    along, heading = [], []
    runs = 150
    for seed in range(runs):
        sim = PioneerSimulator(instant, seed=seed, odom_noise=noise)
        for _ in range(200):
            sim.command(0.5, 0.0)
            sim.step(0.05)
        assert sim.pose[0] == pytest.approx(5.0, abs=1e-3) and sim.pose[2] == 0.0
        along.append(sim.odom_pose[0] - sim.pose[0])
        heading.append(sim.odom_pose[2])
    distance = 5.0
    heading = np.array(heading)
    assert np.mean(heading) == pytest.approx(0.01 * distance, abs=4 * 0.01 * math.sqrt(distance / runs))
    assert np.std(heading) == pytest.approx(0.01 * math.sqrt(distance), rel=0.25)
    # the along-track error is the distance error (the heading wander shortens it by < 1e-3 m)
    assert np.std(along) == pytest.approx(0.02 * math.sqrt(distance), rel=0.25)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf, 'fast', None])
def test_bad_commands_rejected(limits, bad):
    sim = PioneerSimulator(limits)
    with pytest.raises(ValueError, match='commanded v'):
        sim.command(bad, 0.0)
    with pytest.raises(ValueError, match='commanded w'):
        sim.command(0.0, bad)
    with pytest.raises(SimulatorError):
        sim.step(bad)
    assert sim.pose == (0.0, 0.0, 0.0) and sim.time == 0.0


def test_bad_steps_and_construction(limits):
    sim = PioneerSimulator(limits)
    with pytest.raises(SimulatorError, match='dt must be > 0'):
        sim.step(-0.01)
    sim.step(0.0)
    assert sim.time == 0.0
    sim.step(now=0.5)
    assert sim.time == 0.5
    with pytest.raises(SimulatorError, match='dt must be > 0'):
        sim.step(now=0.25)
    with pytest.raises(SimulatorError, match='not both'):
        sim.step(0.1, now=1.0)
    with pytest.raises(SimulatorError, match='pose'):
        PioneerSimulator(limits, pose=(0.0, math.nan, 0.0))
    with pytest.raises(SimulatorError, match='RobotLimits'):
        PioneerSimulator({'max_linear_velocity': 1.0})
    with pytest.raises(SimulatorError, match='OdometryNoise'):
        PioneerSimulator(limits, odom_noise=0.1)
    with pytest.raises(ValueError, match='heading_drift'):
        OdometryNoise(heading_drift=math.nan)
    with pytest.raises(ValueError, match='distance_sigma'):
        OdometryNoise(distance_sigma=-1.0)


def test_pose_heading_wrapped(limits):
    sim = PioneerSimulator(limits, pose=(0.0, 0.0, 3.0))
    settle(sim, 0.0, 2.0)
    assert -math.pi < sim.pose[2] <= math.pi


# -- velocity-lag fit --------------------------------------------------------------------------
def test_fit_recovers_synthetic_lag():
    cmd_t = np.arange(0.0, 30.0, 0.1)
    cmd_v = np.where((cmd_t // 4) % 2 == 0, 0.3, 0.0) * (cmd_t > 1.0)
    odom_t = np.arange(0.0, 30.0, 0.2) + 0.013
    odom_v = velocity_lag_response(cmd_t, cmd_v, odom_t, 0.23, 0.31)
    fit = fit_velocity_lag(cmd_t, cmd_v, odom_t, odom_v)
    assert fit.time_constant_s == pytest.approx(0.23, abs=0.0015)
    assert fit.delay_s == pytest.approx(0.31, abs=0.0015)
    assert fit.rms_error < 1e-3
    lag_only = fit_velocity_lag(cmd_t, cmd_v, odom_t, odom_v, fit_delay=False)
    assert lag_only.delay_s == 0.0
    assert 0.3 < lag_only.time_constant_s < 0.8   # tau alone absorbs tau + delay
    assert lag_only.rms_error > fit.rms_error


def test_fit_rejects_bad_input():
    t = np.arange(0.0, 5.0, 0.1)
    v = (t > 1.0) * 0.3
    with pytest.raises(ValueError, match='finite'):
        fit_velocity_lag(t, np.where(t > 2, np.nan, v), t, v)
    with pytest.raises(ValueError, match='same length'):
        fit_velocity_lag(t, v[:-1], t, v)
    with pytest.raises(ValueError, match='non-decreasing'):
        fit_velocity_lag(t[::-1], v, t, v)
    with pytest.raises(ValueError, match='never changes'):
        fit_velocity_lag(t, np.zeros_like(t), t, v)
    with pytest.raises(ValueError, match='at least 3'):
        fit_velocity_lag(t, v, t[:2], v[:2])


def read_cmd_and_odom(path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    typestore = get_typestore(Stores.ROS2_JAZZY)
    cmd, odom = [], []
    with AnyReader([Path(path)], default_typestore=typestore) as reader:
        connections = [c for c in reader.connections if c.topic in ('/cmd_vel', '/odom')]
        for connection, stamp, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic == '/cmd_vel':
                cmd.append((stamp * 1e-9, msg.linear.x, msg.angular.z))
            else:
                odom.append((stamp * 1e-9, msg.twist.twist.linear.x, msg.twist.twist.angular.z))
    cmd, odom = np.array(cmd), np.array(odom)
    start = min(cmd[0, 0], odom[0, 0])
    cmd[:, 0] -= start
    odom[:, 0] -= start
    return cmd, odom


def simulate_bag(limits, cmd, odom, dt=0.01):
    """Replay the bag's commands into the simulator; mean velocity over each odometry interval."""
    sim = PioneerSimulator(limits)
    k = 0
    distance, rotation = [0.0], [0.0]
    times = [0.0]
    end = odom[-1, 0]
    while sim.time < end:
        while k < len(cmd) and cmd[k, 0] <= sim.time + 1e-9:
            sim.command(cmd[k, 1], cmd[k, 2], stamp=cmd[k, 0])
            k += 1
        sim.step(dt)
        v, w = sim.velocity
        times.append(sim.time)
        distance.append(distance[-1] + v * dt)
        rotation.append(rotation[-1] + w * dt)
    times = np.array(times)
    starts = np.concatenate(([odom[0, 0] - np.median(np.diff(odom[:, 0]))], odom[:-1, 0]))
    width = odom[:, 0] - starts
    mean_v = (np.interp(odom[:, 0], times, distance) - np.interp(starts, times, distance)) / width
    mean_w = (np.interp(odom[:, 0], times, rotation) - np.interp(starts, times, rotation)) / width
    return mean_v, mean_w


def test_fit_on_real_neato_bag(neato_bag, limits):
    cmd, odom = read_cmd_and_odom(neato_bag('drive_square'))
    assert len(cmd) > 300 and len(odom) > 150
    lag = fit_velocity_lag(cmd[:, 0], cmd[:, 1], odom[:, 0], odom[:, 1], fit_delay=False)
    joint = fit_velocity_lag(cmd[:, 0], cmd[:, 1], odom[:, 0], odom[:, 1])
    angular = fit_velocity_lag(cmd[:, 0], cmd[:, 2], odom[:, 0], odom[:, 2], fit_delay=False)
    none = np.sqrt(np.mean((velocity_lag_response(cmd[:, 0], cmd[:, 1], odom[:, 0], 0.0) - odom[:, 1]) ** 2))
    print('\nNeato drive_square: linear tau %.3f s (rms %.4f m/s); angular tau %.3f s; '
          'tau %.3f s + delay %.3f s (rms %.4f); no lag rms %.4f'
          % (lag.time_constant_s, lag.rms_error, angular.time_constant_s, joint.time_constant_s,
             joint.delay_s, joint.rms_error, none))
    # a sensible lag: a few tenths of a second, dominated by dead time when that is free
    assert 0.2 < lag.time_constant_s < 1.0
    assert 0.2 < angular.time_constant_s < 1.0
    assert 0.1 < joint.delay_s < 0.8 and joint.time_constant_s < lag.time_constant_s
    assert lag.rms_error < 0.6 * none and joint.rms_error < lag.rms_error
    # the configured stand-in is the fitted value (between the linear and angular fits)
    low, high = sorted((lag.time_constant_s, angular.time_constant_s))
    assert low - 0.02 <= limits.velocity_time_constant <= high + 0.02
    # the simulator itself, with that constant, reproduces the odometry better than with no lag
    replay = dataclasses.replace(limits, velocity_time_constant=lag.time_constant_s,
                                 max_linear_acceleration=50.0, max_angular_acceleration=50.0)
    no_lag = dataclasses.replace(replay, velocity_time_constant=0.0)
    rms = {}
    for label, model in (('lag', replay), ('none', no_lag)):
        mean_v, mean_w = simulate_bag(model, cmd, odom)
        rms[label] = (np.sqrt(np.mean((mean_v - odom[:, 1]) ** 2)),
                      np.sqrt(np.mean((mean_w - odom[:, 2]) ** 2)))
    assert rms['lag'][0] < 0.7 * rms['none'][0]
    assert rms['lag'][1] < 0.8 * rms['none'][1]
    assert rms['lag'][0] == pytest.approx(lag.rms_error, rel=0.2)


# -- plant variation: exact delay, gain errors, slip -------------------------------------------
def test_delay_acts_exactly_inside_a_step(fast_limits):
    """A 0.13 s delay with 0.02 s steps: the command acts at 0.13 s, not at 0.12 or 0.14."""
    tau = fast_limits.velocity_time_constant
    sim = PioneerSimulator(dataclasses.replace(fast_limits, command_delay=0.13))
    for k in range(1, 101):
        sim.command(0.4, 0.8, stamp=sim.time)    # refreshed, so it never times out
        sim.step(0.02)
        t = k * 0.02
        active = max(0.0, t - 0.13)
        assert sim.velocity[0] == pytest.approx(0.4 * -math.expm1(-active / tau), abs=1e-9)
        assert sim.velocity[1] == pytest.approx(0.8 * -math.expm1(-active / tau), abs=1e-9)
    # the distance too: x(t) = u (s - tau (1 - exp(-s / tau))) with s = t - 0.13
    s = 2.0 - 0.13
    assert sim.steps == 100 and sim.time == pytest.approx(2.0, abs=1e-12)
    straight = PioneerSimulator(dataclasses.replace(fast_limits, command_delay=0.13))
    for _ in range(100):
        straight.command(0.4, 0.0)
        straight.step(0.02)
    assert straight.pose[0] == pytest.approx(0.4 * (s + tau * math.expm1(-s / tau)), abs=1e-9)


def _drive_scripted(sim, seconds=6.0, period=0.1, substeps=5):
    """Commands changing every period (stamped at issue), the plant stepped in substeps."""
    trace = []
    for k in range(int(round(seconds / period))):
        sim.command(0.3 + 0.2 * math.sin(0.7 * k), 0.9 * math.cos(0.45 * k), sim.time)
        for _ in range(substeps):
            sim.step(period / substeps)
            trace.append((sim.time, sim.velocity))
    return trace


def test_delayed_response_is_the_nominal_one_shifted_by_the_delay(limits):
    """With commands every 0.1 s and 0.02 s steps, the 0.13 s delayed plant's velocity at t is
    the undelayed plant's at t - 0.13 s (the undelayed one stepped to exactly those instants)."""
    delay = 0.13
    trace = _drive_scripted(PioneerSimulator(dataclasses.replace(limits, command_delay=delay)))
    commands = [(k * 0.1, 0.3 + 0.2 * math.sin(0.7 * k), 0.9 * math.cos(0.45 * k)) for k in range(60)]

    def undelayed_at(shift):
        sim = PioneerSimulator(limits)
        queries = [t - shift for t, _ in trace if t - shift > 0.0]
        events = sorted([(t, 0, (v, w)) for t, v, w in commands] + [(q, 1, None) for q in queries])
        result = []
        for t, kind, value in events:
            if t > sim.time:
                sim.step(now=t)
            if kind == 0:
                sim.command(value[0], value[1], t)
            else:
                result.append(sim.velocity)
        return [velocity for (t, velocity) in trace if t - shift <= 0.0], result

    before, after = undelayed_at(delay)
    assert all(v == (0.0, 0.0) for v in before)
    delayed = [velocity for t, velocity in trace if t - delay > 0.0]
    assert len(delayed) == len(after) > 250
    assert np.max(np.abs(np.array(delayed) - np.array(after))) < 1e-9
    for wrong in (0.12, 0.14, 0.1, 0.2):   # one sample off (or a 10 Hz rounding) is visibly wrong
        _, shifted = undelayed_at(wrong)
        n = min(len(shifted), len(delayed))
        assert np.max(np.abs(np.array(delayed[-n:]) - np.array(shifted[-n:]))) > 1e-3


def test_v_and_w_scale_the_applied_velocities_and_the_limits(limits):
    def run(v_scale=1.0, w_scale=1.0, v=0.3, w=0.0, seconds=10.0):
        sim = PioneerSimulator(limits, v_scale=v_scale, w_scale=w_scale)
        for _ in range(int(seconds / 0.02)):
            sim.command(v, w)
            sim.step(0.02)
        return sim
    nominal, scaled = run(), run(v_scale=0.9, w_scale=1.15)
    # the whole response scales: lag and acceleration limits are the wheels' own
    assert scaled.pose[0] == pytest.approx(0.9 * nominal.pose[0], rel=1e-12)
    assert scaled.pose[1] == 0.0 and scaled.velocity[0] == pytest.approx(0.27, rel=1e-9)
    turning = run(v=0.0, w=0.3, seconds=5.0)          # heading stays below pi: no wrapping
    turning_scaled = run(v_scale=0.9, w_scale=1.15, v=0.0, w=0.3, seconds=5.0)
    assert turning_scaled.velocity[1] == pytest.approx(1.15 * turning.velocity[1], rel=1e-12)
    assert turning_scaled.pose[:2] == (0.0, 0.0)
    assert turning_scaled.pose[2] == pytest.approx(1.15 * turning.pose[2], rel=1e-12)
    # a command beyond the limit: the scaled plant applies scale x the limit
    fast = run(v_scale=0.9, w_scale=1.15, v=5.0, w=-20.0, seconds=20.0)
    assert fast.target == pytest.approx((0.9 * limits.max_linear_velocity,
                                         -1.15 * limits.max_angular_velocity), rel=1e-12)
    # and the acceleration limit scales with it: a 1 s ramp from rest covers 0.9 x 0.3 m/s
    ramp = PioneerSimulator(limits, v_scale=0.9)
    ramp.command(1.0, 0.0)
    ramp.step(1.0)
    assert ramp.velocity[0] == pytest.approx(0.9 * limits.max_linear_acceleration, rel=1e-12)


def test_slip_is_seeded_multiplicative_and_zero_slip_is_nominal(fast_limits):
    instant = dataclasses.replace(fast_limits, velocity_time_constant=0.0)
    sigma = 0.1

    def factors(seed, slip=sigma, steps=2000):
        sim = PioneerSimulator(instant, seed=seed, slip=slip)
        out = []
        for _ in range(steps):
            sim.command(0.5, 0.5)
            out.append((sim.target[0] / 0.5, sim.target[1] / 0.5))
            sim.step(0.1)
        return np.array(out), sim.pose

    a, pose_a = factors(4)
    b, pose_b = factors(4)
    c, _ = factors(5)
    assert np.array_equal(a, b) and pose_a == pose_b
    assert not np.array_equal(a, c)
    assert np.mean(a) == pytest.approx(1.0, abs=4 * sigma / math.sqrt(a.size))
    assert np.std(a[:, 0]) == pytest.approx(sigma, rel=0.1)
    assert np.std(a[:, 1]) == pytest.approx(sigma, rel=0.1)
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.1      # independent on V and W
    zero, pose_zero = factors(4, slip=0.0)
    assert np.all(zero == 1.0)
    nominal = PioneerSimulator(instant, seed=4)
    for _ in range(2000):
        nominal.command(0.5, 0.5)
        nominal.step(0.1)
    assert pose_zero == nominal.pose
    # the odometry noise's draws are the seed's own with or without slip
    noise = OdometryNoise(distance_sigma=0.02)
    plain = PioneerSimulator(instant, seed=9, odom_noise=noise)
    slipping = PioneerSimulator(instant, seed=9, odom_noise=noise, slip=sigma)
    for sim in (plain, slipping):
        sim.command(0.0, 0.0)
        sim.step(0.1)
    assert plain._rng.standard_normal() == slipping._rng.standard_normal()


@pytest.mark.parametrize('bad', [dict(v_scale=0.0), dict(w_scale=-1.0), dict(v_scale=math.nan),
                                 dict(slip=-0.1), dict(slip=math.inf)])
def test_bad_plant_variation_rejected(limits, bad):
    with pytest.raises(SimulatorError, match='v_scale|w_scale|slip'):
        PioneerSimulator(limits, **bad)
