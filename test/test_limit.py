"""The physical limit (robust_tracker.evaluate.limit): sensitivities, bounds, and that it is a bound."""
import math

import numpy as np
import pytest

from robust_tracker.evaluate.closed_loop import make_controller, run_closed_loop
from robust_tracker.evaluate.limit import _Model, _replay, physical_limit, window_rms
from robust_tracker.evaluate.variation import PlantVariation
from robust_tracker.reference.trajectories import Trajectory
from robust_tracker.sim.robot import load_robot_limits

LIMITS = load_robot_limits()


def _arc(duration=6.0, speed=0.25, radius=1.0, period=0.05):
    t = np.arange(0.0, duration + 1e-9, period)
    angle = speed * t / radius
    return Trajectory('arc', t, radius * np.sin(angle), radius * (1.0 - np.cos(angle)))


@pytest.mark.parametrize('accel', [(math.inf, math.inf), (0.3, 1.75)], ids=['lag', 'rate-limited'])
@pytest.mark.parametrize('delay', [0.0, 0.04, 0.13])   # 0.13 s: 2.6 substeps (a fractional delay)
def test_forward_sensitivities_match_finite_differences(delay, accel):
    """d pose / d u and d velocity / d u against finite differences, the lag alone and rate
    limited (commands of +-0.5 ask up to 1 m/s of change: ramping part of a substep or all of it)."""
    model = _Model(0.1, 2, 0.46, delay, 0.9, 1.1, (0.1, -0.2, 0.3), accel=accel)
    rng = np.random.default_rng(1)
    commands = rng.uniform(-0.5, 0.5, (12, 2))
    poses, velocities, jac_pose, jac_vel = model.simulate(commands, sensitivities=True)
    step = 1e-6
    for column in (0, 3, 8, 17):
        bumped = commands.copy().ravel()
        bumped[column] += step
        poses2, velocities2 = model.simulate(bumped.reshape(12, 2))
        np.testing.assert_allclose((poses2 - poses) / step, jac_pose[:, :, column], atol=1e-5)
        np.testing.assert_allclose((velocities2 - velocities) / step, jac_vel[:, :, column],
                                   atol=1e-5)


def test_model_matches_the_simulator_below_the_rate_limit():
    """Commands that never ask more than a_max tau of the base: the model (5 substeps) and the
    real simulator give the same poses to within a millimetre."""
    n = 40
    commands = np.column_stack([np.linspace(0.0, 0.12, n), np.linspace(0.0, 0.5, n)])
    model = _Model(0.1, 5, LIMITS.velocity_time_constant, 0.0, 1.0, 1.0, (0.0, 0.0, 0.0))
    poses, _ = model.simulate(commands)
    times = 0.1 * np.arange(n)
    _, real = _replay(LIMITS, commands, (0.0, 0.0, 0.0), times, np.zeros(n), np.zeros(n), 0.1, 5,
                      LIMITS.velocity_time_constant, 0.0, 1.0, 1.0)
    np.testing.assert_allclose(poses, real, atol=1e-3)


def test_model_with_the_rate_limit_matches_the_simulator_beyond_it():
    """Commands that ask far more than a_max tau of the base (steps of 0.5 m/s and 1.5 rad/s):
    with the acceleration limits the model (one substep a period: the ramp is exact within it)
    gives the real simulator's poses to within a millimetre; the lag alone does not."""
    n = 40
    commands = np.zeros((n, 2))
    commands[5:20] = (0.5, 1.5)
    commands[20:30] = (-0.2, -1.5)
    times = 0.1 * np.arange(n)
    tau = LIMITS.velocity_time_constant
    _, real = _replay(LIMITS, commands, (0.0, 0.0, 0.0), times, np.zeros(n), np.zeros(n), 0.1, 5,
                      tau, 0.0, 1.0, 1.0)
    limited = _Model(0.1, 1, tau, 0.0, 1.0, 1.0, (0.0, 0.0, 0.0),
                     accel=(LIMITS.max_linear_acceleration, LIMITS.max_angular_acceleration))
    np.testing.assert_allclose(limited.simulate(commands)[0], real, atol=1e-3)
    lag_only = _Model(0.1, 1, tau, 0.0, 1.0, 1.0, (0.0, 0.0, 0.0))
    assert np.abs(lag_only.simulate(commands)[0] - real).max() > 0.05


def test_limit_is_no_worse_than_its_warm_starts_and_respects_the_speed_limits():
    trajectory = _arc()
    runs = [run_closed_loop(make_controller(name, LIMITS), trajectory, LIMITS)
            for name in ('hinf', 'kanayama')]
    result = physical_limit(trajectory, LIMITS, [run.commands for run in runs],
                            max_evaluations=60)
    for run in runs:
        assert result.rms_position_error_m <= window_rms(run, trajectory) + 1e-12
    assert np.all(np.abs(result.commands[:, 0]) <= LIMITS.max_linear_velocity + 1e-12)
    assert np.all(np.abs(result.commands[:, 1]) <= LIMITS.max_angular_velocity + 1e-12)
    # the optimiser improves on a warm start far from the limit (the preview H-infinity run is
    # close to it already)
    assert result.rms_position_error_m < 0.9 * window_rms(runs[1], trajectory)
    assert math.isfinite(result.restart_change) and result.seconds > 0.0
    # the reported figure is the replay in the real simulator of the reported commands
    times = float(trajectory.t[0]) + 0.1 * np.arange(len(result.commands))
    ref_x, ref_y, _, _, _ = trajectory.sample(times)
    rms, _ = _replay(LIMITS, result.commands, trajectory.initial_pose(), times, ref_x, ref_y,
                     0.1, 5, LIMITS.velocity_time_constant, 0.0, 1.0, 1.0)
    assert rms == pytest.approx(result.rms_position_error_m)


def test_a_delayed_plant_has_a_higher_limit():
    """A plant with a 0.3 s command delay can do nothing the nominal one cannot (its motions
    are the nominal's, 0.3 s later), and it cannot start before the delay. (A longer lag alone
    is no such ordering: with the acceleration limit both follow every velocity profile within
    a_max, and the solver finds as much.)"""
    trajectory = _arc()
    warm = [run_closed_loop(make_controller('hinf', LIMITS), trajectory, LIMITS).commands]
    nominal = physical_limit(trajectory, LIMITS, warm, max_evaluations=40)
    delayed = physical_limit(trajectory, LIMITS, warm, variation=PlantVariation(delay=0.3),
                             max_evaluations=40)
    assert delayed.rms_position_error_m > nominal.rms_position_error_m


def test_window_rms_holds_a_short_run_at_its_last_pose():
    trajectory = _arc()
    run = run_closed_loop(make_controller('hinf', LIMITS), trajectory, LIMITS)
    full = window_rms(run, trajectory)
    assert full == pytest.approx(window_rms(run, trajectory, hold_time=5.0))
    assert window_rms(run, trajectory, hold_time=30.0) < full     # more samples at the goal


def test_no_warm_start_is_an_error():
    with pytest.raises(ValueError, match='warm start'):
        physical_limit(_arc(), LIMITS, [])


def test_evaluator_limit_is_below_every_controller_on_the_same_window(tmp_path):
    import json
    import subprocess
    import sys
    csv = tmp_path / 'arc.csv'
    trajectory = _arc()
    csv.write_text('t,x,y\n' + '\n'.join('%.3f,%.6f,%.6f' % row for row in
                                          zip(trajectory.t, trajectory.x, trajectory.y)))
    result = subprocess.run([sys.executable, '-m', 'robust_tracker.evaluate', '--controller',
                             'limit', '--trajectory-file', str(csv), '--lag', '0.6', '--json'],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    assert metrics['controller'] == 'limit' and metrics['plant_variation']['lag_s'] == 0.6
    for name in ('hinf', 'kanayama', 'pure_pursuit', 'mppi'):
        assert metrics['%s_over_limit' % name] >= 1.0 - 1e-9, name
    refused = subprocess.run([sys.executable, '-m', 'robust_tracker.evaluate', '--controller',
                              'limit', '--trajectory-file', str(csv), '--slip', '0.1'],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and refused.stderr.count('\n') == 1
    assert 'deterministic' in refused.stderr
