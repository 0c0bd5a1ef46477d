"""Tests of robust_tracker.control.baselines: Kanayama (1990) and Nav2 Regulated Pure Pursuit, their
bad-input handling, closed-loop runs on the Pioneer simulator, and the tuning routine."""
import dataclasses
import math

import numpy as np
import pytest

from robust_tracker.control.baselines import load_baseline_config
from robust_tracker.control.kanayama import KanayamaController
from robust_tracker.control.pure_pursuit import PurePursuitController, approach_velocity_constraint, circle_segment_intersection, curvature_constraint
from robust_tracker.evaluate.tuning import tune, tuning_budget, tuning_grid
from robust_tracker.config import ConfigError
from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import arc_step
from robust_tracker.control.interface import TrackingInputError
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, Trajectory, builtin_trajectory


@pytest.fixture(scope='module')
def limits():
    return load_robot_limits()


@pytest.fixture(scope='module')
def config():
    return load_baseline_config()


def line(speed=0.3, length=3.0, dt=0.05, heading=0.0, name='line'):
    t = np.arange(0.0, length / speed + 1e-9, dt)
    return Trajectory(name, t, speed * t * math.cos(heading), speed * t * math.sin(heading),
                      np.full(t.size, heading))


def circle(radius=1.0, speed=0.3, dt=0.05, laps=1.0):
    t = np.arange(0.0, laps * 2 * math.pi * radius / speed + 1e-9, dt)
    angle = speed * t / radius
    return Trajectory('circle', t, radius * np.sin(angle), radius - radius * np.cos(angle), angle)


def path(points, name='path'):
    points = np.asarray(points, dtype=float)
    return Trajectory.from_path(name, points[:, 0], points[:, 1])


def ideal_run(controller, trajectory, pose, duration, dt):
    """Exact unicycle (eq. 1, no lag) under ``controller`` stepped every ``dt``."""
    controller.reset(trajectory, pose, 0.0)
    x, y, th = pose
    history = []
    for k in range(int(round(duration / dt))):
        v, w = controller.step(k * dt, (x, y, th))
        history.append((k * dt, x, y, th, v, w))
        x, y, th = arc_step(x, y, th, v * dt, w * dt)
    return history


# ----------------------------------------------------------------------------------------------
# Kanayama
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize('trajectory', [line(), circle()], ids=['line', 'circle'])
def test_kanayama_zero_error_gives_feedforward(limits, trajectory):
    controller = KanayamaController(limits)
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    for t in np.linspace(0.3, trajectory.duration - 0.3, 17):
        xr, yr, thr, vr, wr = trajectory.sample(float(t))
        v, w = controller.step(float(t), (xr, yr, thr))
        assert (v, w) == (vr, wr)
        assert controller.error == (0.0, 0.0, 0.0)
    # and the feed-forward is the trajectory's own: 0.3 m/s, 0.3 rad/s on the 1 m circle
    if trajectory.name == 'circle':
        assert v == pytest.approx(0.3, rel=1e-4) and w == pytest.approx(0.3, rel=1e-9)


def test_kanayama_error_in_robot_frame_and_gains(limits):
    controller = KanayamaController(limits, k_x=2.0, k_y=9.0, k_theta=6.0)
    trajectory = line(heading=0.5)
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    xr, yr, thr, vr, wr = trajectory.sample(2.0)
    # robot 0.1 m behind and 0.05 m to the right of the reference, heading 0.2 rad left of it
    th = thr + 0.2
    c, s = math.cos(thr), math.sin(thr)
    x, y = xr - 0.1 * c + 0.05 * s, yr - 0.1 * s - 0.05 * c
    v, w = controller.step(2.0, (x, y, th))
    e_x, e_y, e_theta = controller.error
    assert e_theta == pytest.approx(-0.2)
    world = (xr - x, yr - y)
    assert e_x == pytest.approx(math.cos(th) * world[0] + math.sin(th) * world[1])
    assert e_y == pytest.approx(-math.sin(th) * world[0] + math.cos(th) * world[1])
    assert v == pytest.approx(vr * math.cos(e_theta) + 2.0 * e_x)
    assert w == pytest.approx(wr + vr * (9.0 * e_y + 6.0 * math.sin(e_theta)))


def test_kanayama_converges_from_offset(limits):
    trajectory = line(speed=0.3, length=6.0)
    controller = KanayamaController(limits)
    history = ideal_run(controller, trajectory, (-0.3, 0.4, 0.6), trajectory.duration, 0.1)
    errors = [math.hypot(*(np.subtract(trajectory.sample(t)[:2], (x, y))))
              for t, x, y, *_ in history]
    assert errors[0] > 0.45
    assert max(errors[-20:]) < 0.005


def test_kanayama_converges_from_offset_on_simulator(limits):
    trajectory = line(speed=0.3, length=6.0)
    run = run_closed_loop(KanayamaController(limits), trajectory, limits,
                          start_pose=(0.0, -0.3, -0.4))
    ref = np.array(trajectory.sample(run.times)[:2]).T
    error = np.hypot(*(run.poses[:, :2] - ref).T)
    assert error[0] > 0.29
    late = (run.times > 10.0) & (run.times < trajectory.duration)
    assert error[late].max() < 0.02


def test_kanayama_lyapunov_decreases(limits):
    """Kanayama's V = (e_x^2 + e_y^2)/2 + (1 - cos e_th)/K_y never grows on a small offset."""
    trajectory = circle(radius=1.0, speed=0.3, dt=0.01)
    controller = KanayamaController(limits)
    x0, y0, th0 = trajectory.initial_pose()
    history = ideal_run(controller, trajectory, (x0 - 0.03, y0 + 0.04, th0 + 0.1), 15.0, 0.01)
    values = []
    controller.reset(trajectory, (x0, y0, th0), 0.0)
    for t, x, y, th, _, _ in history:
        controller.step(t, (x, y, th))
        values.append(controller.lyapunov())
    values = np.array(values)
    assert values[0] > 1e-3
    assert np.all(np.diff(values) <= 1e-6 * values[0])
    assert values[-1] < 0.01 * values[0]


def test_kanayama_saturates_to_limits(limits):
    controller = KanayamaController(limits)
    trajectory = line()
    controller.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
    v, w = controller.step(1.0, (-20.0, -30.0, 3.0))
    assert abs(v) <= limits.max_linear_velocity and abs(w) <= limits.max_angular_velocity
    assert abs(v) == limits.max_linear_velocity


def test_kanayama_untimed_reference_waits_for_robot(limits, config):
    trajectory = path([(0, 0), (1, 0), (2, 0), (3, 0)])
    controller = KanayamaController(limits)
    controller.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
    for k in range(1, 100):           # robot held at the start for 9.9 s
        controller.step(0.1 * k, (0.0, 0.0, 0.0))
    xr = controller.reference[0]
    assert xr == pytest.approx(config['kanayama'].max_lead)
    assert controller.reference[3] == config['kanayama'].nominal_speed
    # the reference is never behind the robot's projection, and advances at nominal speed
    controller.step(10.0, (1.0, 0.0, 0.0))
    assert controller.reference[0] == pytest.approx(1.0)
    controller.step(10.1, (1.0, 0.0, 0.0))
    assert controller.reference[0] == pytest.approx(1.0 + 0.1 * config['kanayama'].nominal_speed)


def test_kanayama_untimed_curvature_feedforward(limits, config):
    radius = 1.0
    angle = np.linspace(0.0, 1.5 * math.pi, 400)
    trajectory = Trajectory.from_path('arc', radius * np.sin(angle), radius - radius * np.cos(angle))
    controller = KanayamaController(limits)
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    controller.step(0.1, trajectory.initial_pose())
    speed = config['kanayama'].nominal_speed
    assert controller.reference[3] == speed
    assert controller.reference[4] == pytest.approx(speed / radius, rel=1e-3)


# ----------------------------------------------------------------------------------------------
# Regulated Pure Pursuit
# ----------------------------------------------------------------------------------------------

def test_circle_segment_intersection_on_segment():
    point = circle_segment_intersection((0.1, -0.2), (2.0, 0.5), 1.0)
    assert math.hypot(*point) == pytest.approx(1.0)
    # lies on the segment between the two points
    u = (point[0] - 0.1) / 1.9
    assert 0.0 < u < 1.0 and point[1] == pytest.approx(-0.2 + 0.7 * u)


def test_rpp_lookahead_point_hand_made_path(limits):
    trajectory = path([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)])
    controller = PurePursuitController(limits, lookahead_dist=0.6,
                                       use_velocity_scaled_lookahead_dist=False)
    controller.reset(trajectory, (1.0, 0.3, 0.0), 0.0)
    controller.step(0.0, (1.0, 0.3, 0.0))
    assert controller.lookahead == 0.6
    assert controller.carrot == pytest.approx((1.0 + math.sqrt(0.6 ** 2 - 0.3 ** 2), 0.0))
    # near the corner the carrot lies on the second leg, 0.6 m from the robot
    controller.step(0.1, (1.8, 0.0, 0.0))
    assert controller.carrot == pytest.approx((2.0, math.sqrt(0.6 ** 2 - 0.2 ** 2)))
    # within the lookahead of the end: the carrot is the final point
    controller.step(0.2, (2.0, 1.7, math.pi / 2))
    assert controller.carrot == pytest.approx((2.0, 2.0))
    # and the command turns towards the carrot: W = V * 2 y / d^2 in the robot frame
    controller.reset(trajectory, (0.5, 0.2, 0.1), 0.0)
    v, w = controller.step(0.0, (0.5, 0.2, 0.1))
    cx, cy = controller.carrot[0] - 0.5, controller.carrot[1] - 0.2
    local_y = -math.sin(0.1) * cx + math.cos(0.1) * cy
    assert w == pytest.approx(v * 2.0 * local_y / 0.36)
    assert w < 0.0


def test_rpp_velocity_scaled_lookahead(limits):
    controller = PurePursuitController(limits, use_velocity_scaled_lookahead_dist=True,
                                       lookahead_time=1.5, min_lookahead_dist=0.3,
                                       max_lookahead_dist=0.9)
    assert controller.lookahead_distance(0.1) == 0.3
    assert controller.lookahead_distance(0.5) == pytest.approx(0.75)
    assert controller.lookahead_distance(-0.5) == pytest.approx(0.75)
    assert controller.lookahead_distance(1.0) == 0.9


def test_rpp_curvature_slow_down_on_tight_circle(limits):
    radius = 0.4
    angle = np.linspace(0.0, 1.5 * math.pi, 300)
    tight = Trajectory.from_path('tight', radius * np.sin(angle), radius - radius * np.cos(angle))
    straight = path([(0.0, 0.0), (5.0, 0.0)])
    settings = dict(desired_linear_vel=0.5, lookahead_dist=0.3,
                    use_velocity_scaled_lookahead_dist=False,
                    use_regulated_linear_velocity_scaling=True,
                    regulated_linear_scaling_min_radius=0.9,
                    regulated_linear_scaling_min_speed=0.05, use_rotate_to_heading=False)
    commands = {}
    for name, trajectory in (('tight', tight), ('straight', straight)):
        controller = PurePursuitController(limits, **settings)
        controller.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
        commands[name] = controller.step(0.0, (0.0, 0.0, 0.0))
        carrot = controller.carrot
    assert commands['straight'][0] == 0.5
    controller = PurePursuitController(limits, **settings)
    controller.reset(tight, (0.0, 0.0, 0.0), 0.0)
    v, w = controller.step(0.0, (0.0, 0.0, 0.0))
    cx, cy = controller.carrot
    turn_radius = (cx * cx + cy * cy) / (2.0 * abs(cy))
    assert turn_radius < 0.9
    assert v == pytest.approx(0.5 * turn_radius / 0.9)
    assert v < 0.5 and w > 0.0
    # without the regulation the speed is not reduced
    plain = PurePursuitController(limits, **dict(settings, use_regulated_linear_velocity_scaling=False))
    plain.reset(tight, (0.0, 0.0, 0.0), 0.0)
    assert plain.step(0.0, (0.0, 0.0, 0.0))[0] == 0.5
    assert carrot[1] == 0.0  # (the straight line's carrot)


def test_rpp_curvature_and_approach_functions():
    assert curvature_constraint(0.5, 1.0 / 0.45, 0.9) == pytest.approx(0.25)
    assert curvature_constraint(0.5, 1.0 / 2.0, 0.9) == 0.5
    assert curvature_constraint(0.5, 0.0, 0.9) == 0.5
    assert approach_velocity_constraint(0.4, 1.0, 1.0, 0.05, 0.6) == 0.4
    assert approach_velocity_constraint(0.4, 0.3, 0.3, 0.05, 0.6) == pytest.approx(0.2)
    assert approach_velocity_constraint(0.4, 0.01, 0.01, 0.05, 0.6) == 0.05


def test_rpp_approach_slow_down_near_goal(limits):
    controller = PurePursuitController(limits, desired_linear_vel=0.4,
                                       approach_velocity_scaling_dist=0.6,
                                       min_approach_linear_velocity=0.05,
                                       regulated_linear_scaling_min_speed=0.25)
    speeds = {}
    for distance in (2.0, 0.3, 0.1):
        trajectory = path([(4.5 - distance, 0.0), (5.0 - distance, 0.0), (5.0, 0.0)])
        controller.reset(trajectory, (5.0 - distance, 0.0, 0.0), 0.0)
        speeds[distance] = controller.step(0.0, (5.0 - distance, 0.0, 0.0))[0]
    assert speeds[2.0] == 0.4
    assert speeds[0.3] == pytest.approx(0.4 * 0.3 / 0.6)
    assert speeds[0.1] == pytest.approx(0.4 * 0.1 / 0.6)
    # inside the goal tolerance the robot stops (and turns to the final heading, here 0)
    controller.reset(trajectory, (4.98, 0.0, 0.0), 0.0)
    assert controller.step(0.0, (4.98, 0.0, 0.0)) == (0.0, 0.0)
    assert controller.goal_reached


def test_rpp_rotates_to_heading_when_facing_away(limits):
    trajectory = path([(0.0, 0.0), (3.0, 0.0)])
    controller = PurePursuitController(limits, use_rotate_to_heading=True,
                                       rotate_to_heading_min_angle=0.785)
    controller.reset(trajectory, (0.0, 0.0, 2.5), 0.0)
    v, w = controller.step(0.0, (0.0, 0.0, 2.5))
    assert v == 0.0 and controller.rotating
    assert w < 0.0  # shortest way round to heading 0
    # from rest the rate is limited by the angular acceleration over one sample
    assert abs(w) == pytest.approx(limits.max_angular_acceleration * controller.sample_time)


def test_rpp_desired_speed_is_trajectory_nominal_speed(limits, config):
    controller = PurePursuitController(limits)
    trajectory = builtin_trajectory('figure_eight')
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    assert controller.desired_linear_vel == pytest.approx(trajectory.length / trajectory.duration)
    untimed = path([(0.0, 0.0), (3.0, 0.0)])
    controller.reset(untimed, (0.0, 0.0, 0.0), 0.0)
    assert controller.desired_linear_vel == config['pure_pursuit'].nominal_speed


def test_rpp_progress_does_not_short_cut_the_figure_eight_crossing(limits):
    trajectory = builtin_trajectory('figure_eight')
    controller = PurePursuitController(limits)
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    half = 0.5 * trajectory.duration
    for t in np.arange(0.0, half + 1e-9, 0.1):
        x, y, th, _, _ = trajectory.sample(float(t))
        controller.step(float(t), (x, y, th))
    # back at the crossing (the start point), progress is half the path, not zero
    assert controller._progress.arc == pytest.approx(0.5 * trajectory.length, abs=0.05)
    assert not controller.goal_reached


def test_rpp_stops_at_goal(limits):
    trajectory = line(speed=0.3, length=2.0)
    controller = PurePursuitController(limits)
    run = run_closed_loop(controller, trajectory, limits)
    assert controller.goal_reached
    after = run.times >= run.goal_time
    assert np.all(run.commands[after] == 0.0)
    assert math.hypot(*(run.poses[-1, :2] - (2.0, 0.0))) < controller.params.goal_tolerance
    assert controller.step(run.times[-1] + 0.1, tuple(run.poses[-1])) == (0.0, 0.0)


# ----------------------------------------------------------------------------------------------
# Closed loop on every built-in trajectory
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize('controller_cls', [KanayamaController, PurePursuitController])
@pytest.mark.parametrize('name', BUILTIN_TRAJECTORIES)
def test_closed_loop_reaches_goal_and_stops(limits, controller_cls, name):
    trajectory = builtin_trajectory(name)
    controller = controller_cls(limits)
    run = run_closed_loop(controller, trajectory, limits)
    metrics = run_metrics(run, trajectory)
    assert controller.goal_reached, name
    assert metrics['goal_reached'] and metrics['final_position_error_m'] < 0.05
    after = run.times >= run.goal_time
    assert after.sum() > 10 and np.all(run.commands[after] == 0.0)
    assert np.all(np.isfinite(run.commands))
    assert np.all(np.abs(run.commands[:, 0]) <= limits.max_linear_velocity)
    assert np.all(np.abs(run.commands[:, 1]) <= limits.max_angular_velocity)
    # the path itself is followed (no short-cut at the figure-eight crossing)
    if name != 'sinusoid':  # (which starts 1.4 m off the path)
        assert metrics['rms_cross_track_error_m'] < 0.2


@pytest.mark.parametrize('controller_cls', [KanayamaController, PurePursuitController])
@pytest.mark.parametrize('name', ['abrupt', 'figure_eight'])
def test_closed_loop_untimed_paths(limits, controller_cls, name):
    timed = builtin_trajectory(name)
    trajectory = Trajectory.from_path(name + '_path', timed.x[::4], timed.y[::4])
    controller = controller_cls(limits)
    run = run_closed_loop(controller, trajectory, limits, settle_time=30.0)
    metrics = run_metrics(run, trajectory)
    assert controller.goal_reached and metrics['goal_reached']
    assert metrics['max_cross_track_error_m'] < 0.5
    assert metrics['rms_cross_track_error_m'] < 0.15


# ----------------------------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------------------------

BAD_POSES = [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf), (0.0, 0.0),
             None, 'abc', (1.0, 2.0, 3.0, 4.0)]


@pytest.mark.parametrize('controller_cls', [KanayamaController, PurePursuitController])
@pytest.mark.parametrize('pose', BAD_POSES)
def test_bad_pose_raises(limits, controller_cls, pose):
    controller = controller_cls(limits)
    trajectory = line()
    with pytest.raises(TrackingInputError):
        controller.reset(trajectory, pose, 0.0)
    controller.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(TrackingInputError):
        controller.step(0.1, pose)


@pytest.mark.parametrize('controller_cls', [KanayamaController, PurePursuitController])
def test_bad_time_trajectory_and_order(limits, controller_cls):
    controller = controller_cls(limits)
    with pytest.raises(TrackingInputError, match='reset'):
        controller.step(0.0, (0.0, 0.0, 0.0))
    with pytest.raises(TrackingInputError):
        controller.reset({'x': [0, 1], 'y': [0, 0]}, (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(TrackingInputError):
        controller.reset(line(), (0.0, 0.0, 0.0), math.nan)
    controller.reset(line(), (0.0, 0.0, 0.0), 0.0)
    for bad in (math.nan, math.inf, 'soon', None):
        with pytest.raises(TrackingInputError):
            controller.step(bad, (0.0, 0.0, 0.0))


@pytest.mark.parametrize('controller_cls', [KanayamaController, PurePursuitController])
def test_commands_always_finite_and_limited(limits, controller_cls):
    rng = np.random.default_rng(3)
    for trajectory in (builtin_trajectory('figure_eight'), path([(0, 0), (1, 0), (1, 1)])):
        controller = controller_cls(limits)
        controller.reset(trajectory, trajectory.initial_pose(), 0.0)
        for k in range(300):
            pose = (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-10, 10))
            if k % 3 == 0:  # and poses right on the path / on the final point
                pose = (float(trajectory.x[-1]), float(trajectory.y[-1]), 0.0)
            v, w = controller.step(0.1 * k, pose)
            assert math.isfinite(v) and math.isfinite(w)
            assert abs(v) <= limits.max_linear_velocity and abs(w) <= limits.max_angular_velocity


def test_bad_parameters_raise(limits, tmp_path):
    with pytest.raises(ConfigError, match='k_x'):
        KanayamaController(limits, k_x=-1.0)
    with pytest.raises(ConfigError, match='k_y'):
        KanayamaController(limits, k_y=math.nan)
    with pytest.raises(ConfigError, match='unknown'):
        KanayamaController(limits, k_z=1.0)
    with pytest.raises(ConfigError, match='min_lookahead_dist'):
        PurePursuitController(limits, min_lookahead_dist=1.0, max_lookahead_dist=0.5)
    with pytest.raises(ConfigError, match='use_rotate_to_heading'):
        PurePursuitController(limits, use_rotate_to_heading=1)
    with pytest.raises(ConfigError, match='desired_linear_vel'):
        PurePursuitController(limits, desired_linear_vel=0.0)
    with pytest.raises(TrackingInputError):
        KanayamaController(limits, sample_time=0.0)
    broken = tmp_path / 'baselines.yaml'
    broken.write_text('baselines:\n  sample_time: 0.1\n')
    with pytest.raises(ConfigError, match='missing key'):
        load_baseline_config(str(broken))


# ----------------------------------------------------------------------------------------------
# Tuning
# ----------------------------------------------------------------------------------------------

def test_tuning_search_spaces_fit_the_budget(config):
    budget = tuning_budget(config)
    assert budget == 24
    for name in ('kanayama', 'pure_pursuit'):
        grid = tuning_grid(name, config)
        assert 1 < len(grid) <= budget
        assert len({tuple(sorted(g.items())) for g in grid}) == len(grid)
    for overrides in tuning_grid('kanayama', config):  # critically damped lateral loop
        assert overrides['k_y'] == pytest.approx(overrides['k_theta'] ** 2 / 4)


def test_tune_refuses_grid_over_budget(limits):
    with pytest.raises(ConfigError, match='budget'):
        tune(KanayamaController, [{'k_x': 0.1 * (i + 1)} for i in range(25)], budget=24)


def test_tune_ranks_configurations(limits):
    trajectories = [line(speed=0.3, length=2.0)]
    grid = [{'k_x': 0.05, 'k_theta': 0.5, 'k_y': 0.0625}, {'k_x': 1.0, 'k_theta': 6.0, 'k_y': 9.0}]
    rows = tune(KanayamaController, grid, trajectories=trajectories, budget=2, limits=limits)
    assert [row.overrides['k_x'] for row in rows] == [1.0, 0.05]
    assert rows[0].score <= rows[1].score
    assert set(rows[0].per_trajectory) == {'line'}


@pytest.mark.parametrize('name,controller_cls', [('kanayama', KanayamaController),
                                                 ('pure_pursuit', PurePursuitController)])
def test_configured_parameters_are_the_tuning_winner(limits, config, name, controller_cls):
    """config/baselines.yaml holds the best configuration of its own search space (re-run
    ``python -m robust_tracker.evaluate.tuning NAME`` and update it and docs/baseline_tuning.md if
    the simulator or the trajectories change)."""
    rows = tune(controller_cls, tuning_grid(name, config), budget=tuning_budget(config),
                limits=limits)
    best = rows[0]
    assert best.failures == 0
    configured = config[name]
    assert dataclasses.replace(configured, **best.overrides) == configured
