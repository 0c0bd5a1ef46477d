"""Tests of robust_tracker.control.mppi: Nav2's MPPI as a baseline - its critics on hand-made
rollouts, the softmax update, the motion model's limits, determinism, goal stop, bad input."""
import math

import numpy as np
import pytest

from robust_tracker.config import ConfigError
from robust_tracker.control.interface import TrackingInputError
from robust_tracker.control.mppi import (CRITICS, MppiController, Rollouts, bound_velocities, closest_path_points, critic_costs, default_critics, integrate, load_mppi_params, savitzky_golay, softmax_update)
from robust_tracker.evaluate.closed_loop import CONTROLLERS, make_controller, run_closed_loop, run_metrics
from robust_tracker.evaluate.tuning import BASELINE_CLASSES, tuning_budget, tuning_grid
from robust_tracker.reference.trajectories import Trajectory, TrajectoryError
from robust_tracker.sim.robot import load_robot_limits

DT = 0.1
T = 20
B = 3


@pytest.fixture(scope='module')
def limits():
    return load_robot_limits()


@pytest.fixture(scope='module')
def small(limits):
    """Overrides for a fast controller (the algorithm is the same at any batch size)."""
    return {'batch_size': 200, 'time_steps': 28}


def line(speed=0.3, length=1.5, dt=0.05, name='line'):
    t = np.arange(0.0, length / speed + 1e-9, dt)
    return Trajectory(name, t, speed * t, np.zeros(t.size), np.zeros(t.size))


def only(name, **settings):
    """Critic settings with only ``name`` enabled (Nav2 defaults otherwise)."""
    critics = default_critics()
    for critic in critics:
        critics[critic]['enabled'] = critic == name
    critics[name].update(settings)
    return critics


def straight(x0=0.0, y=0.0, step=0.05, vx=0.5, yaw=0.0, batch=B, steps=T):
    """Rollouts moving along +x from (x0, y), ``step`` metres apart, constant yaw."""
    xs = np.tile(x0 + step * np.arange(steps), (batch, 1))
    return Rollouts(np.full((batch, steps), vx), np.zeros((batch, steps)), xs,
                    np.full((batch, steps), y), np.full((batch, steps), yaw))


def x_axis_plan(length=3.0, resolution=0.05):
    xs = np.arange(0.0, length + 1e-9, resolution)
    return xs, np.zeros(xs.size)


def costs(rollouts, critics, remaining=5.0, pose=(0.0, 0.0, 0.0), goal=(2.0, 0.0, 0.0),
          reference=None, plan=None):
    px, py = plan if plan is not None else x_axis_plan()
    return critic_costs(rollouts, critics, pose, px, py, goal, remaining, DT, -0.35, 0.5,
                        reference)


# ----------------------------------------------------------------------------------------------
# Critics on hand-made rollouts
# ----------------------------------------------------------------------------------------------

def test_constraint_critic_charges_speed_outside_bounds():
    rollouts = straight(vx=0.6)
    total, parts = costs(rollouts, only('ConstraintCritic'))
    assert np.allclose(total, 4.0 * 0.1 * T * DT)          # 0.1 m/s over vx_max 0.5, T steps
    rollouts.vx[1] = -0.45                                  # 0.1 m/s under vx_min -0.35
    rollouts.vx[2] = 0.2                                    # inside: free
    total, _ = costs(rollouts, only('ConstraintCritic'))
    assert np.allclose(total, [4.0 * 0.1 * T * DT, 4.0 * 0.1 * T * DT, 0.0])


def test_goal_critics_only_near_the_end():
    rollouts = straight(x0=1.0, y=0.3, yaw=0.4)            # points 1.0 .. 1.95 m, 0.3 m off
    far, _ = costs(rollouts, only('GoalCritic'), remaining=2.0)
    assert np.all(far == 0.0)                               # 2.0 m > threshold 1.4 m
    near, _ = costs(rollouts, only('GoalCritic'), remaining=1.0)
    expected = 5.0 * np.mean(np.hypot(2.0 - rollouts.x[0], 0.3))
    assert np.allclose(near, expected)
    angle, _ = costs(rollouts, only('GoalAngleCritic'), remaining=0.4, goal=(2.0, 0.0, -0.2))
    assert np.allclose(angle, 3.0 * 0.6)
    angle, _ = costs(rollouts, only('GoalAngleCritic'), remaining=0.6)
    assert np.all(angle == 0.0)                             # threshold 0.5 m


def test_goal_angle_critic_wraps_angles():
    rollouts = straight(yaw=math.pi - 0.1)
    angle, _ = costs(rollouts, only('GoalAngleCritic'), remaining=0.1, goal=(2.0, 0.0, -math.pi + 0.1))
    assert np.allclose(angle, 3.0 * 0.2)


def test_path_align_critic_measures_offset_from_path():
    on_path = straight(steps=56)                            # 2.75 m along the plan
    total, _ = costs(on_path, only('PathAlignCritic'))
    assert np.allclose(total, 0.0)
    beside = straight(y=0.1, steps=56)
    total, _ = costs(beside, only('PathAlignCritic'))
    assert np.allclose(total, 10.0 * 0.1)
    # not applied once the furthest reached point is fewer than offset_from_furthest = 20 points
    # (1 m) along the plan: the robot is still getting its bearing
    short = straight(step=0.01, steps=56)
    total, _ = costs(short, only('PathAlignCritic'))
    assert np.all(total == 0.0)
    # nor close to the goal
    total, _ = costs(beside, only('PathAlignCritic'), remaining=0.4)
    assert np.all(total == 0.0)


def test_path_follow_critic_pulls_the_end_point_ahead():
    rollouts = straight(y=0.2, step=1.0 / (T - 1))          # last point at (1.0, 0.2)
    total, _ = costs(rollouts, only('PathFollowCritic'))
    # furthest reached plan point: index 20 (x = 1.0); target 6 further: x = 1.3
    assert np.allclose(total, 5.0 * math.hypot(0.3, 0.2))
    total, _ = costs(rollouts, only('PathFollowCritic'), remaining=1.0)
    assert np.all(total == 0.0)


def test_path_angle_critic_only_when_facing_away():
    still = Rollouts(np.zeros((B, T)), np.zeros((B, T)), np.zeros((B, T)), np.zeros((B, T)),
                     np.full((B, T), math.pi / 2))
    facing_away, _ = costs(still, only('PathAngleCritic'), pose=(0.0, 0.0, math.pi / 2))
    assert np.allclose(facing_away, 2.2 * math.pi / 2)      # target point straight ahead on +x
    facing, _ = costs(still, only('PathAngleCritic'), pose=(0.0, 0.0, 0.5))
    assert np.all(facing == 0.0)                            # 0.5 rad < max_angle_to_furthest


def test_prefer_forward_critic_and_power():
    backwards = straight(vx=-0.2)
    total, _ = costs(backwards, only('PreferForwardCritic'))
    assert np.allclose(total, 5.0 * 0.2 * T * DT)
    total, _ = costs(backwards, only('PreferForwardCritic', cost_power=2))
    assert np.allclose(total, (5.0 * 0.2 * T * DT) ** 2)
    forwards, _ = costs(straight(vx=0.2), only('PreferForwardCritic'))
    assert np.all(forwards == 0.0)


def test_tracking_critic_uses_each_steps_own_reference_time():
    rollouts = straight()
    reference = np.column_stack((rollouts.x[0], np.full(T, 0.3)))
    total, _ = costs(rollouts, only('TrackingCritic'), reference=reference)
    assert np.allclose(total, 10.0 * 0.3)
    # a reference one step ahead in time costs its spacing at every step
    ahead = np.column_stack((rollouts.x[0] + 0.05, np.zeros(T)))
    total, _ = costs(rollouts, only('TrackingCritic'), reference=ahead)
    assert np.allclose(total, 10.0 * 0.05)
    untimed, parts = costs(rollouts, only('TrackingCritic'), reference=None)
    assert np.all(untimed == 0.0) and 'TrackingCritic' not in parts


def test_critic_costs_add_up():
    rollouts = straight(y=0.1, vx=-0.1, steps=56)
    total, parts = costs(rollouts, default_critics(), remaining=5.0,
                         reference=np.zeros((56, 2)))
    assert set(parts) >= {'ConstraintCritic', 'PathAlignCritic', 'PathFollowCritic',
                          'PreferForwardCritic', 'TrackingCritic'}
    assert np.allclose(total, sum(parts.values()))


def test_closest_path_points_is_nav2_find_closest_path_pt():
    distances = np.array([0.0, 1.0, 2.0, 3.0])
    query = np.array([0.2, 0.5, 0.7, 1.4, 2.9, 7.0])
    assert closest_path_points(distances, query).tolist() == [0, 1, 1, 1, 3, 3]


# ----------------------------------------------------------------------------------------------
# Motion model, softmax update, smoothing
# ----------------------------------------------------------------------------------------------

def test_bound_velocities_respects_speed_and_acceleration():
    rng = np.random.default_rng(1)
    controls = rng.normal(0.0, 1.0, (50, 30))
    bounded = bound_velocities(controls, 0.2, -0.35, 0.5, -0.03, 0.03)
    assert bounded.min() >= -0.35 and bounded.max() <= 0.5
    steps = np.diff(np.column_stack((np.full(50, 0.2), bounded)), axis=1)
    assert np.all(np.abs(steps) <= 0.03 + 1e-12)
    assert controls.shape == bounded.shape and not np.shares_memory(controls, bounded)


def test_integrate_is_euler_unicycle():
    vx = np.full((1, 3), 1.0)
    wz = np.full((1, 3), math.pi / 2)
    x, y, yaw = integrate(vx, wz, (1.0, 2.0, 0.0), 1.0)
    # each step moves along the heading reached after the previous step
    assert np.allclose(yaw[0], [math.pi / 2, math.pi, 3 * math.pi / 2])
    assert np.allclose(x[0], [2.0, 2.0, 1.0])
    assert np.allclose(y[0], [2.0, 3.0, 3.0])


def test_softmax_update_weights_by_cost():
    sampled_vx = np.array([[1.0, 1.0], [0.0, 0.0]])
    sampled_wz = np.array([[0.0, 0.0], [2.0, 2.0]])
    zero = np.zeros(2)
    temperature = 0.3
    # cost difference temperature * ln 3: weights 3/4, 1/4
    new_vx, new_wz, weights = softmax_update(np.array([0.0, temperature * math.log(3.0)]),
                                             sampled_vx, sampled_wz, zero, zero, temperature,
                                             0.0, 0.2, 0.4)
    assert np.allclose(weights, [0.75, 0.25])
    assert np.allclose(new_vx, [0.75, 0.75]) and np.allclose(new_wz, [0.5, 0.5])
    # Nav2's control cost gamma / std^2 * sum u (c - u) shifts the costs
    u = np.array([0.5, 0.5])
    gamma = 0.015
    _, _, weights = softmax_update(np.zeros(2), sampled_vx, sampled_wz, u, zero, temperature,
                                   gamma, 0.2, 0.4)
    extra = gamma / 0.04 * np.array([0.5, -0.5])
    expected = np.exp(-(extra - extra.min()) / temperature)
    assert np.allclose(weights, expected / expected.sum())


def test_savitzky_golay_keeps_lines_and_smooths_noise():
    ramp = np.linspace(0.0, 1.0, 40)
    history = ramp[0] - (ramp[1] - ramp[0]) * np.arange(4, 0, -1)
    smoothed = savitzky_golay(ramp, history)
    assert np.allclose(smoothed[:-4], ramp[:-4])            # quadratic filter: exact on a line
    noisy = ramp + np.random.default_rng(2).normal(0.0, 0.1, 40)
    assert np.std(savitzky_golay(noisy, history) - ramp) < np.std(noisy - ramp)
    short = np.arange(10.0)
    assert savitzky_golay(short, np.zeros(4)) is short      # Nav2 skips short sequences


# ----------------------------------------------------------------------------------------------
# The controller
# ----------------------------------------------------------------------------------------------

def test_configured_defaults_are_nav2s(limits):
    params = load_mppi_params()
    assert params.batch_size == 1000
    assert params.iteration_count == 1 and params.vx_std == 0.2 and params.wz_std == 0.4
    assert params.model_dt == 0.1                           # = sample_time (Nav2 needs equal)
    assert set(params.critics) == set(CRITICS)
    for critic in CRITICS:
        assert params.critics[critic]['cost_power'] >= 1


def test_registered_in_evaluator_and_tuning(limits, small):
    assert 'mppi' in CONTROLLERS and BASELINE_CLASSES['mppi'] is MppiController
    controller = make_controller('mppi', limits, **small)
    assert isinstance(controller, MppiController) and controller.params.batch_size == 200
    assert len(tuning_grid('mppi')) <= tuning_budget()


def run_commands(controller, trajectory, steps, dt=DT):
    """Commands of ``controller`` on the exact unicycle (no lag)."""
    pose = trajectory.initial_pose()
    controller.reset(trajectory, pose, 0.0)
    x, y, th = pose
    out = []
    for k in range(steps):
        v, w = controller.step(k * dt, (x, y, th))
        out.append((v, w))
        th += w * dt
        x += v * dt * math.cos(th)
        y += v * dt * math.sin(th)
    return np.array(out)


def test_deterministic_for_a_seed(limits, small):
    trajectory = line()
    first = run_commands(MppiController(limits, seed=7, **small), trajectory, 15)
    again = run_commands(MppiController(limits, seed=7, **small), trajectory, 15)
    other = run_commands(MppiController(limits, seed=8, **small), trajectory, 15)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)
    # a reset re-seeds: the same controller repeats itself
    controller = MppiController(limits, seed=7, **small)
    run_commands(controller, trajectory, 5)
    assert np.array_equal(run_commands(controller, trajectory, 15), first)


def test_regenerated_noise_is_seeded_too(limits, small):
    trajectory = line()
    a = run_commands(MppiController(limits, seed=3, regenerate_noises=True, **small), trajectory, 10)
    b = run_commands(MppiController(limits, seed=3, regenerate_noises=True, **small), trajectory, 10)
    assert np.array_equal(a, b)


def test_limits_respected_on_the_simulator(limits, small):
    controller = MppiController(limits, open_loop=True, **small)
    trajectory = line(speed=0.4, length=2.0)
    run = run_closed_loop(controller, trajectory, limits, settle_time=5.0, hold_time=1.0)
    v, w = run.commands[:, 0], run.commands[:, 1]
    assert v.max() <= limits.max_linear_velocity and v.min() >= -0.35
    assert np.abs(w).max() <= limits.max_angular_velocity
    moving = run.times < run.goal_time   # open_loop: each command one acceleration step from the last
    dv = np.abs(np.diff(np.concatenate(([0.0], v[moving]))))
    dw = np.abs(np.diff(np.concatenate(([0.0], w[moving]))))
    assert dv.max() <= limits.max_linear_acceleration * DT + 1e-9
    assert dw.max() <= limits.max_angular_acceleration * DT + 1e-9
    assert v.max() > 0.3                                   # it did drive
    r = controller.rollouts                                # the last batch obeys the model
    assert r.vx.shape == (200, 28)
    assert r.vx.max() <= limits.max_linear_velocity and np.abs(r.wz).max() <= limits.max_angular_velocity


def test_reaches_goal_and_stops(limits, small):
    trajectory = line()
    controller = MppiController(limits, open_loop=True, **small)
    run = run_closed_loop(controller, trajectory, limits, hold_time=2.0)
    metrics = run_metrics(run, trajectory)
    assert controller.goal_reached and math.isfinite(run.goal_time)
    assert metrics['goal_reached'] and metrics['final_position_error_m'] <= 0.05
    after = run.times >= run.goal_time
    assert np.all(run.commands[after] == 0.0)
    assert controller.step(run.times[-1] + DT, tuple(run.odom[-1])) == (0.0, 0.0)
    assert metrics['rms_position_error_m'] < 0.25             # standing still: about 1.3 m


def test_gives_up_after_goal_timeout(limits, small):
    controller = MppiController(limits, goal_timeout=0.5, **small)
    trajectory = line()
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    end = trajectory.duration
    for k in range(12):   # robot held 1 m from the goal after the reference ended
        v, w = controller.step(end + 0.1 * k, (0.5, 0.0, 0.0))
    assert controller.stopped and not controller.goal_reached and (v, w) == (0.0, 0.0)


BAD_POSES = [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf), (0.0, 0.0),
             None, 'abc', (1.0, 2.0, 3.0, 4.0)]


@pytest.mark.parametrize('pose', BAD_POSES)
def test_bad_pose_raises(limits, small, pose):
    controller = MppiController(limits, **small)
    with pytest.raises(TrackingInputError):
        controller.reset(line(), pose, 0.0)
    controller.reset(line(), (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(TrackingInputError):
        controller.step(0.1, pose)


def test_bad_time_empty_path_and_order(limits, small):
    controller = MppiController(limits, **small)
    with pytest.raises(TrackingInputError, match='reset'):
        controller.step(0.0, (0.0, 0.0, 0.0))
    for bad in ([], None, {'x': [0, 1], 'y': [0, 0]}):
        with pytest.raises(TrackingInputError):
            controller.reset(bad, (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(TrajectoryError):
        Trajectory('empty', [], [], [])
    with pytest.raises(TrackingInputError):
        controller.reset(line(), (0.0, 0.0, 0.0), math.nan)
    controller.reset(line(), (0.0, 0.0, 0.0), 0.0)
    for bad in (math.nan, math.inf, 'soon', None):
        with pytest.raises(TrackingInputError):
            controller.step(bad, (0.0, 0.0, 0.0))


def test_tiny_path_is_handled(limits, small):
    with pytest.raises(TrajectoryError, match='zero total length'):  # no path cannot reach us
        Trajectory('still', [0.0, 1.0], [1.0, 1.0], [2.0, 2.0], [0.0, 0.0])
    still = Trajectory('tiny', [0.0, 1.0], [1.0, 1.01], [2.0, 2.0], [0.0, 0.0])  # 1 cm
    controller = MppiController(limits, **small)
    controller.reset(still, (1.0, 2.0, 0.0), 0.0)
    for k in range(15):
        v, w = controller.step(0.1 * k, (1.0, 2.0, 0.0))
        assert math.isfinite(v) and math.isfinite(w)
    assert controller.goal_reached and (v, w) == (0.0, 0.0)


def test_commands_finite_and_limited_for_wild_poses(limits, small):
    rng = np.random.default_rng(3)
    controller = MppiController(limits, **small)
    trajectory = line()
    controller.reset(trajectory, trajectory.initial_pose(), 0.0)
    for k in range(40):
        v, w = controller.step(0.1 * k, (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-10, 10)))
        assert math.isfinite(v) and math.isfinite(w)
        assert abs(v) <= limits.max_linear_velocity and abs(w) <= limits.max_angular_velocity


def test_bad_parameters_raise(limits, tmp_path):
    with pytest.raises(ConfigError, match='model_dt'):
        MppiController(limits, model_dt=0.05)
    with pytest.raises(ConfigError, match='temperature'):
        MppiController(limits, temperature=0.0)
    with pytest.raises(ConfigError, match='batch_size'):
        MppiController(limits, batch_size=2.5)
    with pytest.raises(ConfigError, match='unknown'):
        MppiController(limits, horizon=3.0)
    with pytest.raises(ConfigError, match='unknown critic setting'):
        MppiController(limits, **{'GoalCritic.weight': 3.0})
    with pytest.raises(ConfigError, match='cost_power'):
        MppiController(limits, **{'GoalCritic.cost_power': 0})
    with pytest.raises(ConfigError, match='mode'):
        MppiController(limits, **{'PathAngleCritic.mode': 1})
    with pytest.raises(ConfigError, match='ax_min'):
        MppiController(limits, ax_min=0.5)
    broken = tmp_path / 'baselines.yaml'
    broken.write_text('baselines:\n  sample_time: 0.1\n  goal_tolerance: 0.05\n  goal_speed: 0.01\n'
                      '  mppi:\n    batch_size: 10\n')
    with pytest.raises(ConfigError, match='missing parameter'):
        load_mppi_params(str(broken))


def test_configured_parameters_are_a_point_of_the_search(limits):
    """config/baselines.yaml's MPPI settings are one configuration of its own search space (the
    winner of ``python -m robust_tracker.evaluate.tuning mppi``, docs/baseline_tuning.md; the
    full search takes minutes, too long for the test suite)."""
    params = load_mppi_params()
    grid = tuning_grid('mppi')
    assert len(grid) == tuning_budget()
    matches = [overrides for overrides in grid
               if MppiController(limits, params=params, **overrides).params == params]
    assert len(matches) == 1
