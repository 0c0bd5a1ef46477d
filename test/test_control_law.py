"""The control scheme of Fig. 9 / eqs. (54)-(55) in closed loop with the Pioneer simulator."""
import dataclasses
import math

import numpy as np
import pytest

from robust_tracker.control.controller_file import ControllerFileError, load_controller
from robust_tracker.control.hinf import HinfTracker, load_tracker_settings, make_hinf_tracker
from robust_tracker.config import config_path
from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics
from robust_tracker.sim.robot import load_odometry_noise, load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator
from robust_tracker.control.interface import TrackingInputError
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, Trajectory, builtin_trajectory

LIMITS = load_robot_limits()


def _tracker(**overrides):
    return make_hinf_tracker(LIMITS, **overrides)


def _line(speed, length=3.0, heading=0.0, period=0.1):
    duration = length / speed
    t = np.arange(0.0, duration + 1e-9, period)
    return Trajectory('line_%.1f' % speed, t, speed * t * math.cos(heading),
                      speed * t * math.sin(heading))


@pytest.fixture(scope='module')
def builtin_runs():
    runs = {}
    for name in BUILTIN_TRAJECTORIES:
        trajectory = builtin_trajectory(name)
        run = run_closed_loop(_tracker(), trajectory, LIMITS, hold_time=8.0)
        runs[name] = (trajectory, run, run_metrics(run, trajectory))
    return runs


@pytest.mark.parametrize('name', BUILTIN_TRAJECTORIES)
def test_arrives_within_10mm_and_stays_still(builtin_runs, name):
    trajectory, run, metrics = builtin_runs[name]
    assert math.isfinite(run.goal_time), 'goal never reached on %s' % name
    assert metrics['final_position_error_m'] <= 0.010
    xf, yf, _ = trajectory.final_pose()
    to_goal = np.hypot(run.poses[:, 0] - xf, run.poses[:, 1] - yf)
    # closed paths start on their goal: arrival is the first time within 10 mm near the end
    near_end = run.times >= trajectory.t[0] + 0.9 * trajectory.duration
    arrival = run.times[near_end][np.argmax(to_goal[near_end] <= 0.010)]
    after = run.times >= arrival + 5.0
    assert after.any()
    assert np.max(np.abs(run.commands[after, 1])) < 0.05
    assert np.max(to_goal[after]) <= 0.010


@pytest.mark.parametrize('name', BUILTIN_TRAJECTORIES)
def test_commands_finite_and_within_limits(builtin_runs, name):
    _, run, _ = builtin_runs[name]
    assert np.all(np.isfinite(run.commands))
    assert np.max(np.abs(run.commands[:, 0])) <= LIMITS.max_linear_velocity + 1e-12
    assert np.max(np.abs(run.commands[:, 1])) <= LIMITS.max_angular_velocity + 1e-12


def test_abrupt_path_within_the_papers_100mm(builtin_runs):
    _, _, metrics = builtin_runs['abrupt']
    assert metrics['max_cross_track_error_m'] <= 0.100


def test_abrupt_path_stays_within_twice_the_papers_error(builtin_runs):
    _, _, metrics = builtin_runs['abrupt']
    assert metrics['max_cross_track_error_m'] <= 0.200


def test_fig12_sinusoid_converges_to_the_path(builtin_runs):
    trajectory, run, _ = builtin_runs['sinusoid']
    start = np.hypot(run.poses[0, 0] - trajectory.x[0], run.poses[0, 1] - trajectory.y[0])
    assert start > 1.0
    cross = trajectory.project(run.poses[:, 0], run.poses[:, 1])[1]
    late = run.times > run.times[0] + 0.6 * trajectory.duration
    assert np.max(cross[late]) < 0.05
    assert np.max(cross[late]) < 0.05 * start


@pytest.mark.parametrize('feedforward', ['lag', 'preview'])
def test_feedforward_removes_the_pure_feedback_lag(feedforward):
    trajectory = _line(0.2, length=4.0)
    lags = {}
    for mode in ('none', feedforward):
        run = run_closed_loop(_tracker(feedforward=mode), trajectory, LIMITS)
        steady = (run.times > 8.0) & (run.times < trajectory.t[-1])
        ref_x = trajectory.sample(run.times[steady])[0]
        lags[mode] = float(np.mean(ref_x - run.poses[steady, 0]))
    assert lags['none'] > 0.1          # pure feedback trails the reference by over 10 cm
    assert abs(lags[feedforward]) < 0.5 * lags['none']


@pytest.mark.parametrize('speed', [0.1, 0.3, 0.5, 0.7, 0.9])
@pytest.mark.parametrize('heading_deg', [0, 90, 180, 270])
def test_monte_carlo_speeds_headings_noise_nothing_diverges(speed, heading_deg):
    trajectory = _line(speed, length=4.0, heading=math.radians(heading_deg))
    rng = np.random.default_rng(int(speed * 1000) + heading_deg)
    for start_offset_deg in (0.0, 120.0, -150.0, 180.0 * rng.uniform(-1, 1)):
        start = (0.0, 0.0, math.radians(heading_deg + start_offset_deg))
        run = run_closed_loop(_tracker(), trajectory, LIMITS, seed=int(rng.integers(1 << 30)),
                              odom_noise=load_odometry_noise(), start_pose=start)
        assert np.all(np.isfinite(run.commands))
        xf, yf, _ = trajectory.final_pose()
        # the controller regulates what odometry tells it; the true pose drifts with the noise
        final_odom = math.hypot(run.odom[-1, 0] - xf, run.odom[-1, 1] - yf)
        assert final_odom < 0.10, (speed, heading_deg, start_offset_deg, final_odom)
        ref = trajectory.sample(run.times)
        error = np.hypot(run.poses[:, 0] - ref[0], run.poses[:, 1] - ref[1])
        assert np.max(error) < trajectory.length + 0.5   # never farther than the whole path


def test_anti_windup_keeps_the_state_bounded_far_from_the_reference():
    tracker = _tracker()
    trajectory = _line(0.3, length=3.0)
    tracker.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
    states = []
    for k in range(300):                   # robot held 8 m away: the error stays large
        tracker.step(k * 0.1, (-8.0, 5.0, 2.0))
        states.append(max(abs(value) for value in tracker._runner.x))
    assert max(states) < 10.0 * max(states[:20])
    assert states[-1] <= max(states[:50]) * 1.01


def test_untimed_path_reference_waits_for_a_stuck_robot():
    path = Trajectory.from_path('l', [0.0, 1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 0.0])
    settings = load_tracker_settings()
    tracker = _tracker()
    tracker.reset(path, (0.0, 0.0, 0.0), 0.0)
    for k in range(200):
        tracker.step(k * 0.1, (0.0, 0.0, 0.0))
    # the reference the robot is held to (with the preview: the plan's nominal pose along the
    # path's timing, whose clock stops once the nominal is wait_stop ahead; it has braked
    # within a sample's travel at path_speed of that, the timing's reference another ahead)
    step = settings.path_speed * 0.1
    assert tracker._planner.pose[0] <= settings.wait_stop + step
    assert tracker._arc <= settings.wait_stop + 2.0 * step
    assert not tracker.goal_reached
    lag = _tracker(feedforward='lag')
    lag.reset(path, (0.0, 0.0, 0.0), 0.0)
    for k in range(200):
        lag.step(k * 0.1, (0.0, 0.0, 0.0))
    assert lag._arc <= settings.wait_stop + 1e-9


def test_untimed_path_is_followed_to_the_end():
    path = Trajectory.from_path('l', [0.0, 1.0, 1.0, 2.0], [0.0, 0.0, 1.0, 1.0])
    run = run_closed_loop(_tracker(), path, LIMITS)
    assert math.isfinite(run.goal_time)
    metrics = run_metrics(run, path)
    assert metrics['final_position_error_m'] <= 0.010
    assert metrics['max_cross_track_error_m'] < 0.25


@pytest.mark.parametrize('pose', [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0),
                                  (0.0, 0.0, -math.inf), (1.0, 2.0), 'abc', None])
def test_bad_pose_is_a_clear_error_never_a_nan_command(pose):
    tracker = _tracker()
    tracker.reset(_line(0.2), (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(TrackingInputError):
        tracker.step(0.1, pose)
    v, w = tracker.step(0.2, (0.0, 0.0, 0.0))
    assert math.isfinite(v) and math.isfinite(w)


def test_step_before_reset_and_nan_time_are_errors():
    tracker = _tracker()
    with pytest.raises(TrackingInputError, match='before reset'):
        tracker.step(0.0, (0.0, 0.0, 0.0))
    tracker.reset(_line(0.2), (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(TrackingInputError):
        tracker.step(math.nan, (0.0, 0.0, 0.0))


def _write_controller(tmp_path, text):
    path = tmp_path / 'controller.yaml'
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize('text, message', [
    ('/**:\n  ros__parameters: [1, 2\n', 'malformed YAML'),
    ('just: a mapping\n', 'not a ROS 2 parameter file'),
    ('/**:\n  ros__parameters:\n    other: 1\n', 'no controller: section'),
    ('/**:\n  ros__parameters:\n    controller: {states: 1, inputs: 3, outputs: 2, '
     'sample_time: 0.1, A: [0.5], B: [1.0, 1.0], C: [1.0, 1.0], D: [0, 0, 0, 0, 0, 0]}\n',
     'controller.B must be a list of 3 numbers'),
    ('/**:\n  ros__parameters:\n    controller: {states: 1, inputs: 3, outputs: 2, '
     'sample_time: 0.1, A: [1.5], B: [1.0, 1.0, 1.0], C: [1.0, 1.0], D: [0, 0, 0, 0, 0, 0]}\n',
     'unstable'),
    ('/**:\n  ros__parameters:\n    controller: {states: 1, inputs: 3, outputs: 2, '
     'sample_time: 0.1, A: [.nan], B: [1.0, 1.0, 1.0], C: [1.0, 1.0], D: [0, 0, 0, 0, 0, 0]}\n',
     'NaN or inf'),
    ('/**:\n  ros__parameters:\n    controller: {states: 1, inputs: 3, outputs: 2, '
     'sample_time: 0.0, A: [0.5], B: [1.0, 1.0, 1.0], C: [1.0, 1.0], D: [0, 0, 0, 0, 0, 0]}\n',
     'sample_time must be > 0'),
])
def test_bad_controller_file_is_a_clear_error(tmp_path, text, message):
    with pytest.raises(ControllerFileError, match=message):
        load_controller(_write_controller(tmp_path, text))


def test_missing_controller_file_is_a_clear_error(tmp_path):
    with pytest.raises(ControllerFileError, match='file not found'):
        load_controller(str(tmp_path / 'nope.yaml'))


def test_controller_runs_at_the_designed_sample_time():
    controller = load_controller()
    tracker = HinfTracker(controller, LIMITS, load_tracker_settings())
    assert tracker.sample_time == controller.sample_time == 0.1
    assert controller.operating_heading == pytest.approx(math.pi / 4)


def test_reset_with_keep_state_is_bumpless():
    trajectory = _line(0.3, length=3.0)
    tracker = _tracker()
    tracker.reset(trajectory, (0.0, -0.2, 0.0), 0.0)
    for k in range(20):
        tracker.step(0.1 * k, (0.02 * k, -0.2, 0.0))
    state, command = list(tracker._runner.x), tracker.last_command
    tracker.reset(trajectory, (0.4, -0.2, 0.0), 2.0, keep_state=True)
    assert tracker._runner.x == state and tracker.last_command == command
    tracker.reset(trajectory, (0.4, -0.2, 0.0), 2.0)
    assert tracker._runner.x == [0.0] * len(state) and tracker.last_command == (0.0, 0.0)


def test_default_meets_the_papers_100mm_and_50mm_cross_track_on_the_abrupt_path():
    trajectory = builtin_trajectory('abrupt')
    metrics = run_metrics(run_closed_loop(_tracker(), trajectory, LIMITS), trajectory)
    assert metrics['final_position_error_m'] <= 0.010
    assert metrics['max_cross_track_error_m'] <= 0.050
    assert metrics['rms_position_error_m'] <= 0.100


def _paper_tracker(**overrides):
    """The paper's own K_rd and eqs. (54)-(55) literally, no corner handling."""
    return make_hinf_tracker(LIMITS, controller_file='controller.yaml', error_frame='bearing',
                             turn_window=0.0, **overrides)


def test_lag_aware_controller_is_loaded_by_name():
    tracker = _tracker(controller_file='controller_lagaware.yaml')
    assert tracker.controller.states == 5
    np.testing.assert_array_equal(tracker.controller.a,
                                  load_controller(config_path('controller_lagaware.yaml')).a)


def test_default_beats_the_papers_own_scheme_on_mean_rms():
    ours, before = [], []
    for name in BUILTIN_TRAJECTORIES:
        trajectory = builtin_trajectory(name)
        for tracker, scores in ((_tracker(), ours), (_paper_tracker(), before)):
            run = run_closed_loop(tracker, trajectory, LIMITS)
            metrics = run_metrics(run, trajectory)
            assert metrics['final_position_error_m'] <= 0.012, (name, tracker.settings)
            scores.append(metrics['rms_position_error_m'])
    assert np.mean(ours) < 0.8 * np.mean(before), (np.mean(ours), np.mean(before))


@pytest.mark.parametrize('frame', ['robot', 'reference'])
def test_separate_limits_along_and_across_the_frame(frame):
    trajectory = _line(0.3, length=3.0)
    tracker = _tracker(max_along_error=2.0, max_cross_error=0.2, error_frame=frame)
    tracker.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
    tracker.step(0.0, (-1.0, 1.0, 0.0))        # 1 m behind, 1 m to the left of the reference
    ex, ey, _ = tracker.last_error
    c0 = s0 = math.sqrt(0.5)                    # back from the 45 deg model frame
    along, cross = c0 * ex + s0 * ey, -s0 * ex + c0 * ey
    assert along == pytest.approx(1.0) and cross == pytest.approx(-0.2)


def test_robot_frame_measures_the_error_along_the_robots_heading():
    """Facing the line at -90 deg from 0.5 m beside it, the reference 1 m ahead along the line:
    in the robot frame the lateral offset lies along the heading (V can close it); in the
    reference frame it is the cross error."""
    trajectory = _line(0.3, length=3.0)
    for frame, expected in (('robot', (0.5, 1.0)), ('reference', (1.0, -0.5))):
        # against the reference itself ('lag': the preview holds the robot to its plan)
        tracker = _tracker(error_frame=frame, max_along_error=2.0, max_cross_error=2.0,
                           feedforward='lag')
        tracker.reset(trajectory, (0.0, 0.5, -0.5 * math.pi), 0.0)
        tracker._time_origin = -1.0 / 0.3        # the reference is at x = 1 m
        tracker.step(0.0, (0.0, 0.5, -0.5 * math.pi))
        ex, ey, _ = tracker.last_error
        c0 = s0 = math.sqrt(0.5)
        assert (c0 * ex + s0 * ey, -s0 * ex + c0 * ey) == pytest.approx(expected, abs=1e-3)


def test_bearing_frame_limits_the_distance_as_eq_54():
    trajectory = _line(0.3, length=3.0)
    radial = _tracker(error_frame='bearing')
    radial.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
    radial.step(0.0, (-1.0, 1.0, 0.0))
    ex, ey, _ = radial.last_error
    assert math.hypot(ex, ey) == pytest.approx(load_tracker_settings().max_position_error)
    assert ex == pytest.approx(ey)              # along 45 deg, eq. (54)


def test_commands_stay_within_what_the_base_can_follow():
    """From rest, the first command is at most a_max T0 / (1 - e^(-T0/tau)) above the base's
    velocity (where the lag model promises a_max T0 in the sample, the most the base gains), and
    each later one at most that above the predicted base velocity; the predicted velocity is the
    simulator's rate-limited lag, and the band is reached (the start from rest binds it)."""
    trajectory = builtin_trajectory('line_offset')
    tracker = _tracker()
    run = run_closed_loop(tracker, trajectory, LIMITS)
    tau, a = LIMITS.velocity_time_constant, LIMITS.max_linear_acceleration
    band = a * 0.1 / (1.0 - math.exp(-0.1 / tau))
    assert a * tau < run.commands[0, 0] <= band + 1e-9
    simulator = PioneerSimulator(LIMITS)
    for v, w in run.commands[:40]:
        base = simulator.velocity[0]
        assert abs(v - base) <= band + 1e-9
        simulator.command(v, w, simulator.time)
        simulator.step(0.1)
    assert np.all(np.abs(run.commands[:, 0]) <= LIMITS.max_linear_velocity + 1e-12)
    assert np.all(np.abs(run.commands[:, 1]) <= LIMITS.max_angular_velocity + 1e-12)


def test_feed_forward_is_sampled_one_lag_ahead_on_smooth_curves():
    circle = builtin_trajectory('circle')
    tracker = _tracker(feedforward='lag')
    tracker.reset(circle, circle.initial_pose(), 0.0)
    for tau in (2.0, 5.0, 11.0):
        exact = circle.sample(tau + LIMITS.velocity_time_constant)[3:]
        _, _, _, _, _, vr, wr, _ = tracker._reference(tau, 0.0, 0.0)
        assert (vr, wr) == pytest.approx(exact)      # no window, no slow-down on a circle
    assert tracker._corner_times == []


def test_turn_window_spreads_a_corner_and_integrates_to_the_turn():
    path = builtin_trajectory('abrupt')
    settings = load_tracker_settings(turn_window=2.0)
    tracker = _tracker(corner_slowdown=0.0, turn_window=2.0, feedforward='lag')
    tracker.reset(path, path.initial_pose(), 0.0)
    assert len(tracker._corner_times) >= 5            # the five corners (each one or two samples)
    rates = []
    lag = LIMITS.velocity_time_constant
    for k in range(60, 140):                    # around the first +90 deg corner at t = 10 s
        rates.append(tracker._reference(0.1 * k - lag, 0.0, 0.0)[6])
    assert max(rates) < 1.1 * (0.5 * math.pi) / settings.turn_window
    assert sum(rates) * 0.1 == pytest.approx(0.5 * math.pi, rel=0.05)


def test_arc_interpolation_matches_numpy():
    trajectory = builtin_trajectory('figure_eight')
    tracker = _tracker()
    tracker.reset(trajectory, trajectory.initial_pose(), 0.0)
    for tau in np.concatenate([[-1.0, 0.0, trajectory.t[-1], trajectory.t[-1] + 3.0],
                               np.random.default_rng(0).uniform(0, trajectory.t[-1], 200)]):
        assert tracker._arc_at(float(tau)) == pytest.approx(
            float(np.interp(tau, trajectory.t, trajectory.arc_lengths)), abs=1e-12)


@pytest.mark.parametrize('key, value', [('max_along_error', -0.1), ('turn_window', -1.0),
                                        ('corner_slowdown', 1.5), ('heading_gate', 'yes'),
                                        ('error_frame', 'world'), ('corner_scope', 'all')])
def test_bad_optional_settings_are_clear_errors(key, value):
    from robust_tracker.config import ConfigError
    with pytest.raises(ConfigError, match=key):
        load_tracker_settings(**{key: value})


def test_default_controller_is_the_one_named_in_tracker_yaml():
    from robust_tracker.control.hinf import resolve_controller_file
    settings = load_tracker_settings()
    path = resolve_controller_file(settings)
    assert path == config_path(settings.controller_file or 'controller.yaml')
    np.testing.assert_array_equal(_tracker().controller.a, load_controller(path).a)
    assert resolve_controller_file(settings, 'controller_lagaware.yaml') == \
        config_path('controller_lagaware.yaml')
    assert resolve_controller_file(dataclasses.replace(settings, controller_file='')) == \
        config_path('controller.yaml')


def test_tuned_configuration_follows_an_untimed_path_to_the_end():
    path = Trajectory.from_path('l', [0.0, 1.0, 1.0, 2.0], [0.0, 0.0, 1.0, 1.0])
    run = run_closed_loop(_tracker(), path, LIMITS)
    assert math.isfinite(run.goal_time)
    metrics = run_metrics(run, path)
    assert metrics['final_position_error_m'] <= 0.010
    assert metrics['max_cross_track_error_m'] < 0.25


def test_reference_arc_is_the_untimed_progress_and_none_when_timed():
    tracker = _tracker()
    assert tracker.reference_arc is None                   # before reset
    tracker.reset(_line(0.2), (0.0, 0.0, 0.0), 0.0)
    tracker.step(0.0, (0.0, 0.0, 0.0))
    assert tracker.reference_arc is None
    path = Trajectory.from_path('l', [0.0, 1.0, 2.0], [0.0, 0.0, 0.0])
    tracker.reset(path, (0.3, 0.0, 0.0), 0.0)
    assert tracker.reference_arc == pytest.approx(0.3)
    arcs = []
    for k in range(5):
        tracker.step(0.1 * k, (0.3, 0.0, 0.0))
        arcs.append(tracker.reference_arc)
    assert arcs == sorted(arcs) and arcs[-1] > 0.3
    assert tracker.reference_arc == tracker._arc
    with pytest.raises(AttributeError):
        tracker.reference_arc = 0.0                        # read-only


def _untimed_reference_rates(tracker, path, arcs):
    """(progress speed, feed-forward w_r) of the virtual-time reference at each arc, robot on it,
    the reference already at its speed (its ramp from rest is test_virtual_time_reference_ramps_...)."""
    out = []
    for arc in arcs:
        tracker._arc = arc
        tracker._virtual_speed = tracker.settings.path_speed
        x, y, _ = path.sample_arc(arc)
        reference = tracker._reference(0.0, x, y)
        out.append((reference[5], reference[6]))
    return np.array(out)


def test_virtual_time_reference_ramps_from_rest_and_brakes_into_the_end():
    """An untimed straight path, the robot on its reference every sample: the reference speeds up
    from rest by at most what the base gains in a sample at its acceleration limit, and slows to
    0 at the end within what the base can brake; while it speeds up, the feed-forward leads it
    by its rise over the base's lag (u = v + tau dv/dt), and equals it at constant speed.
    Before, it ran at path_speed from the first sample to the last."""
    settings = load_tracker_settings()
    tau = LIMITS.velocity_time_constant
    period = 0.1
    # what the base gains in a sample on a command at the band's edge, a_max T0 / (1 - e^(-T0/tau))
    simulator = PioneerSimulator(LIMITS)
    simulator.command(LIMITS.max_linear_acceleration * period / (1.0 - math.exp(-period / tau)),
                      0.0, simulator.time)
    simulator.step(period)
    gain = simulator.velocity[0]
    path = Trajectory.from_path('line', [0.0, 1.0], [0.0, 0.0])
    tracker = _tracker()
    tracker.reset(path, (0.0, 0.0, 0.0), 0.0)
    speeds, leads, remaining = [], [], []
    for k in range(200):
        x, y, _ = path.sample_arc(tracker._arc)
        remaining.append(path.length - tracker._arc)
        reference = tracker._reference(period * k, x, y)
        speeds.append(tracker._virtual_speed)
        leads.append(reference[5])
        if reference[7]:
            break
    speeds, leads, remaining = np.array(speeds), np.array(leads), np.array(remaining)
    assert reference[7], 'the reference never reached the end'
    assert speeds[0] == pytest.approx(gain)
    assert np.diff(speeds).max() <= gain + 1e-12
    assert speeds.max() == pytest.approx(settings.path_speed)
    cruising = np.flatnonzero(speeds == settings.path_speed)
    assert cruising.size > 20
    rising = slice(0, cruising[0])
    assert np.all(leads[rising] > speeds[rising] + 0.5 * gain * tau / period)
    assert np.allclose(leads[cruising[1:]], speeds[cruising[1:]])   # the first: its last rise
    # braking: within the speed the base stops from in the distance left
    assert np.all(speeds <= np.sqrt(2.0 * gain / period * remaining) + 1e-12)
    assert speeds[-2] < 0.5 * settings.path_speed


def test_untimed_corner_is_spread_by_arc_and_the_reference_slows_into_it():
    path = Trajectory.from_path('l', [0.0, 2.0, 2.0], [0.0, 0.0, 2.0])   # one +90 deg corner
    settings = load_tracker_settings()
    tracker = _tracker()
    tracker.reset(path, (0.0, 0.0, 0.0), 0.0)
    arcs = np.arange(0.5, 3.5, 0.01)
    rates = _untimed_reference_rates(tracker, path, arcs)
    speed, w = rates[:, 0], rates[:, 1]
    # straight legs: full path speed and no turn (the node headings of the sparse polyline
    # would turn the reference 45 deg over each whole leg)
    straight = np.abs(arcs - (2.0 - settings.path_speed * LIMITS.velocity_time_constant)) > \
        0.5 * settings.path_speed * settings.turn_window + 0.02
    assert np.allclose(speed[straight], settings.path_speed)
    assert np.allclose(w[straight], 0.0)
    assert speed.min() < 0.9 * settings.path_speed
    # the spread turn integrates (over the reference's own progress) to the corner's 90 deg
    assert np.sum(w / speed) * 0.01 == pytest.approx(0.5 * math.pi, rel=0.05)
    assert w.max() < 1.1 * (0.5 * math.pi) / settings.turn_window
    # off: the old one-aim-step rate
    plain = _tracker(turn_window=0.0)
    plain.reset(path, (0.0, 0.0, 0.0), 0.0)
    assert np.any(_untimed_reference_rates(plain, path, arcs[straight])[:, 1] != 0.0)


def test_untimed_corner_handling_keeps_the_robot_near_a_90_degree_corner():
    # the corner window of the virtual-time reference's 'lag' feed-forward (feedforward: lag;
    # with the preview an untimed path is planned along a timing of its own, below)
    path = Trajectory.from_path('l', [0.0, 1.0, 1.0, 2.0], [0.0, 0.0, 1.0, 1.0])
    crosses = {}
    window = load_tracker_settings().turn_window
    for turn_window in (0.0, window):
        run = run_closed_loop(_tracker(turn_window=turn_window, feedforward='lag'), path, LIMITS)
        metrics = run_metrics(run, path)
        crosses[turn_window] = metrics['max_cross_track_error_m']
    # with the window the robot also finishes at the goal; without it, it does not (every vertex
    # of a polyline turns faster than the base can: the ablation in docs/hinf_tuning.md)
    assert metrics['final_position_error_m'] <= 0.010
    assert crosses[max(crosses)] < 0.5 * crosses[0.0], crosses


def test_an_untimed_polyline_is_planned_along_a_timing_of_its_own():
    """With the preview (the default) an untimed path is tracked along a timing of its own (the
    speed the base can drive it at, slowed into the corner by the corner window, re-timed every
    horizon) and planned like a timed one: round a 90 deg vertex within 3 cm of the path and at
    the goal sooner than the virtual-time reference with the 'lag' feed-forward (129 mm,
    28.0 s; with the preview 14.5 mm, 20.9 s)."""
    path = Trajectory.from_path('l', [0.0, 1.0, 1.0, 2.0], [0.0, 0.0, 1.0, 1.0])
    runs = {ff: run_closed_loop(_tracker(feedforward=ff), path, LIMITS) for ff in ('preview', 'lag')}
    metrics = {ff: run_metrics(run, path) for ff, run in runs.items()}
    assert metrics['preview']['max_cross_track_error_m'] < 0.03
    assert metrics['preview']['max_cross_track_error_m'] < 0.5 * metrics['lag']['max_cross_track_error_m']
    assert metrics['preview']['final_position_error_m'] <= 0.010
    assert runs['preview'].goal_time < runs['lag'].goal_time - 2.0


def test_unknown_or_retired_setting_is_refused():
    from robust_tracker.config import ConfigError
    with pytest.raises(ConfigError, match='unknown tracker setting.*feedforward_preview'):
        load_tracker_settings(feedforward_preview=0.25)


def test_configured_settings_are_the_winner_of_the_hinf_search():
    """config/tracker.yaml holds the best configuration of its own 24-point search
    (`python -m robust_tracker.evaluate.tuning hinf`, docs/hinf_tuning.md); re-run it and update
    both if this fails."""
    from robust_tracker.evaluate.tuning import hinf_tuning_grid, tune_hinf
    grid = hinf_tuning_grid()
    assert len(grid) <= 24
    rows = tune_hinf(grid, limits=LIMITS)
    assert rows[0].failures == 0
    settings = load_tracker_settings()
    # the configured point of the grid scores the best (with the preview the nominal plant
    # leaves the feedback nothing to do, so points tie to 0.1 mm: the configured one among them)
    mine = [row for row in rows if all(getattr(settings, key) == value
                                       for key, value in row.overrides.items())]
    assert len(mine) == 1, 'the configured settings are not a point of the grid'
    assert mine[0].failures == 0 and mine[0].score <= rows[0].score + 1e-4, (mine[0], rows[0])


def test_the_feedforward_previews_the_robot_files_command_delay_too():
    """A base with a transport delay in its robot file (a Neato-like free fit: 0.071 s lag,
    0.368 s delay): the tracker that previews lag + delay tracks the abrupt path better on that
    plant than one told the same lag and no delay."""
    from robust_tracker.evaluate.variation import PlantVariation
    limits = dataclasses.replace(load_robot_limits(), velocity_time_constant=0.071)
    delayed = dataclasses.replace(limits, command_delay=0.368)
    trajectory = builtin_trajectory('abrupt')
    plant = PlantVariation(delay=0.368)
    told = run_metrics(run_closed_loop(make_hinf_tracker(delayed), trajectory, delayed,
                                       variation=plant), trajectory)
    untold = run_metrics(run_closed_loop(make_hinf_tracker(limits), trajectory, limits,
                                         variation=plant), trajectory)
    assert told['rms_position_error_m'] < 0.9 * untold['rms_position_error_m'], (told, untold)
