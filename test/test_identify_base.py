"""identify_base: the velocity-lag identification from bags (robust_tracker.sim.identification and
robust_tracker.bags.identify_base), on the real Neato bag, on synthetic bags of known bases, and
the refusals."""
import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from robust_tracker.bags.identify_base import main as identify_main
from robust_tracker.bags.identify_base import write_recording_bag
from robust_tracker.processes import EXECUTABLE_MODULES
from robust_tracker.sim import identification as ident
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import velocity_lag_response

PIONEER = load_robot_limits()
SETTINGS = ident.load_identification_settings()
PLAN = ident.load_recording_plan()
# The repo's earlier fit of drive_square (config/pioneer2dx.yaml): delay held at 0, V and W.
NEATO_LAG = 0.46
# A shorter plan of the recording plan's kind (steps and turns up and down, from rest): fewer
# samples, so the tests stay fast.
SHORT_PLAN = ([0.2, 0.4, 0.6, 0.4, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2],
              [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7, 1.4, 0.7, -0.7, 0.7])


def base(tau, delay, linear_acceleration=None, angular_acceleration=None):
    """The Pioneer with another velocity lag and delay (and acceleration limits)."""
    return dataclasses.replace(
        PIONEER, velocity_time_constant=tau, command_delay=delay,
        max_linear_acceleration=linear_acceleration or PIONEER.max_linear_acceleration,
        max_angular_acceleration=angular_acceleration or PIONEER.max_angular_acceleration)


def recording(limits, gains=(1.0, 1.0), plan_steps=None, odom_rate=None, seed=3):
    """(cmd_t, cmd_v, cmd_w, odometry dict) of the recording plan driven on ``limits``."""
    cmd_t, cmd_v, cmd_w = PLAN.schedule() if plan_steps is None else ident.step_schedule(
        *plan_steps, hold=PLAN.hold, rate=PLAN.command_rate)
    cmd_t = cmd_t + 1.7e9
    odometry = ident.simulate_recording(limits, cmd_t, cmd_v, cmd_w,
                                        odom_rate or PLAN.odometry_rate, gains=gains,
                                        noise=PLAN.odometry_noise, seed=seed)
    return cmd_t, cmd_v, cmd_w, odometry


def run_cli(capsys, *args):
    """identify_base in this process: (exit status, stdout, stderr)."""
    status = identify_main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err


def read_yaml(path):
    with open(path, encoding='utf-8') as handle:
        return yaml.safe_load(handle)


# -- the real Neato bag --------------------------------------------------------------------------

@pytest.fixture(scope='module')
def neato_robot(tmp_path_factory):
    """identify_base on drive_square, as a user runs it (its own process): (robot file, stdout)."""
    from conftest import NEATO
    bag = os.path.join(NEATO, 'drive_square')
    if not os.path.isdir(bag):
        pytest.skip('real robot data %s not present' % bag)
    output = tmp_path_factory.mktemp('neato') / 'neato.yaml'
    completed = subprocess.run([sys.executable, '-m', EXECUTABLE_MODULES['identify_base'], bag,
                                '--output', str(output), '--name', 'neato'],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    return output, completed.stdout


def test_neato_lag_within_10_percent_of_the_earlier_fit(neato_robot):
    output, stdout = neato_robot
    print('\n' + stdout)
    limits = load_robot_limits(str(output))       # the robot loader reads what was written
    assert limits.name == 'neato'
    # the robot file folds the delay into the lag, as config/pioneer2dx.yaml does: the joint
    # lag-only fit of both channels, like the 0.46 s there
    assert limits.command_delay == 0.0
    assert limits.velocity_time_constant == pytest.approx(NEATO_LAG, rel=0.10)
    fit = read_yaml(output)['identification']
    assert fit['fold_delay'] is True
    for channel in ('linear', 'angular'):
        assert fit[channel]['lag_only_time_constant'] == pytest.approx(NEATO_LAG, rel=0.10)
        # the free fit is a dead time plus a short lag, and it explains the odometry better
        assert 0.25 < fit[channel]['delay'] < 0.5
        assert fit[channel]['time_constant'] < 0.2
        assert fit[channel]['rms'] < 0.8 * fit[channel]['lag_only_rms']
        assert fit[channel]['gain'] == pytest.approx(1.0, abs=0.1)
        assert fit[channel]['segments'] >= 6
        low, high = fit[channel]['lag_only_time_constant_range']
        assert low <= fit[channel]['lag_only_time_constant'] <= high
    # the earlier fit's figure: RMS 0.036 m/s with the lag only
    assert fit['linear']['lag_only_rms'] == pytest.approx(0.036, rel=0.15)
    assert fit['joint']['time_constant'] + fit['joint']['delay'] == pytest.approx(
        NEATO_LAG, rel=0.15)
    # observed limits: the 0.3 m/s and 0.3 rad/s the square was driven at, not a noisy sample
    assert 0.29 < limits.max_linear_velocity < 0.35
    assert 0.28 < limits.max_angular_velocity < 0.35
    figure = str(output)[:-len('.yaml')] + '_fit.png'
    with open(figure, 'rb') as handle:
        assert handle.read(8) == b'\x89PNG\r\n\x1a\n'


# -- synthetic bags of known bases -----------------------------------------------------------------

@pytest.mark.parametrize('tau, delay, gains, stamped, storage_id, fold', [
    (0.3, 0.15, (0.9, 1.1), False, 'mcap', False),
    (0.8, 0.2, (1.05, 0.85), True, 'sqlite3', True),
])
def test_synthetic_base_recovered_within_10_percent(tmp_path, capsys, tau, delay, gains, stamped,
                                                    storage_id, fold):
    """tau, delay and both gains of a simulated base come back within 10 %. The base's
    acceleration limits are set high enough for the plan's steps: the fitted model has no rate
    limit (at the Pioneer's limits the plan stays in the linear band for tau = 0.8 s only)."""
    limits = base(tau, delay, linear_acceleration=3.0, angular_acceleration=10.0)
    cmd_t, cmd_v, cmd_w, odometry = recording(limits, gains, SHORT_PLAN)
    bag = tmp_path / 'bag'
    topics = ('/robot/cmd_vel', '/robot/odom')
    write_recording_bag(bag, cmd_t, cmd_v, cmd_w, odometry, cmd_topic=topics[0],
                        odom_topic=topics[1], stamped=stamped, storage_id=storage_id)
    output = tmp_path / 'robot.yaml'
    status, out, err = run_cli(capsys, bag, '--cmd-topic', 'robot/cmd_vel', '--odom-topic',
                               topics[1], '--output', output,
                               '--fold-delay' if fold else '--keep-delay')
    assert status == 0, err
    print('\n' + out)
    fit = read_yaml(output)['identification']
    for channel, gain in zip(('linear', 'angular'), gains):
        assert fit[channel]['time_constant'] == pytest.approx(tau, rel=0.10), channel
        assert fit[channel]['delay'] == pytest.approx(delay, rel=0.10), channel
        assert fit[channel]['gain'] == pytest.approx(gain, rel=0.10), channel
        low, high = fit[channel]['time_constant_range']
        assert low <= fit[channel]['time_constant'] <= high
    assert fit['joint']['time_constant'] == pytest.approx(tau, rel=0.10)
    assert fit['joint']['delay'] == pytest.approx(delay, rel=0.10)
    written = load_robot_limits(str(output))
    if fold:
        # tau alone absorbs the dead time: the lag-only fit, longer than the lag, no delay
        assert written.command_delay == 0.0
        assert written.velocity_time_constant == pytest.approx(
            fit['joint']['lag_only_time_constant'], abs=1e-3)
        assert tau < written.velocity_time_constant < tau + 1.5 * delay
    else:
        assert written.velocity_time_constant == pytest.approx(tau, rel=0.10)
        assert written.command_delay == pytest.approx(delay, rel=0.10)
    # the limits seen: the plan's top speeds (times the gains) and no more
    assert written.max_linear_velocity == pytest.approx(max(SHORT_PLAN[0]) * gains[0], rel=0.05)
    assert written.max_angular_velocity == pytest.approx(max(SHORT_PLAN[1]) * gains[1], rel=0.05)
    # progress lines went to stderr
    assert 'fitting gain, lag and delay' in err


def test_pose_only_odometry_is_differentiated(tmp_path, capsys):
    """A driver that publishes no twist (zeros): the velocity comes from the poses."""
    limits = base(0.5, 0.1, linear_acceleration=3.0, angular_acceleration=10.0)
    cmd_t, cmd_v, cmd_w, odometry = recording(limits, plan_steps=SHORT_PLAN)
    odometry = dict(odometry, v=np.zeros_like(odometry['v']), w=np.zeros_like(odometry['w']))
    bag = tmp_path / 'bag'
    write_recording_bag(bag, cmd_t, cmd_v, cmd_w, odometry)
    output = tmp_path / 'robot.yaml'
    status, out, err = run_cli(capsys, bag, '--output', output, '--keep-delay')
    assert status == 0, err
    assert 'pose differences' in err
    fit = read_yaml(output)['identification']
    assert fit['velocity_source'] == 'pose'
    for channel in ('linear', 'angular'):
        assert fit[channel]['time_constant'] == pytest.approx(0.5, rel=0.10)
        assert fit[channel]['delay'] == pytest.approx(0.1, rel=0.15)


# -- refusals --------------------------------------------------------------------------------------

def _refused(capsys, bag, tmp_path, *extra):
    output = tmp_path / 'robot.yaml'
    output.write_text('old\n')
    status, out, err = run_cli(capsys, bag, '--output', output, *extra)
    assert status == 2
    lines = [line for line in err.splitlines() if line.startswith('identify_base: error:')]
    assert len(lines) == 1, err
    assert output.read_text() == 'old\n', 'a refused bag must not touch the output'
    assert not (tmp_path / 'robot_fit.png').exists()
    return lines[0]


def _synthetic(tmp_path, name, linear, angular, odom_rate=None, gains=(1.0, 1.0), **kwargs):
    cmd_t, cmd_v, cmd_w, odometry = recording(base(0.5, 0.0), gains, (linear, angular),
                                              odom_rate)
    bag = tmp_path / name
    write_recording_bag(bag, cmd_t, cmd_v, cmd_w, odometry, **kwargs)
    return bag


def test_refuses_a_bag_without_excitation(tmp_path, capsys):
    bag = _synthetic(tmp_path, 'still', [0.0] * 6, [0.0] * 6)
    assert 'no excitation on V' in _refused(capsys, bag, tmp_path)


def test_refuses_a_bag_without_turns(tmp_path, capsys):
    bag = _synthetic(tmp_path, 'straight', [0.2, 0.4, 0.2, 0.0, 0.2], [0.0] * 5)
    assert 'no excitation on W' in _refused(capsys, bag, tmp_path)


def test_refuses_sparse_odometry(tmp_path, capsys):
    bag = _synthetic(tmp_path, 'sparse', [0.2, 0.4, 0.0], [0.5, 0.0, -0.5], odom_rate=2.0)
    assert 'odometry too sparse: 2.00 Hz' in _refused(capsys, bag, tmp_path)


def test_refuses_a_base_that_does_not_move(tmp_path, capsys):
    bag = _synthetic(tmp_path, 'blocked', [0.2, 0.4, 0.0], [0.5, 0.0, -0.5], gains=(0.01, 1.0))
    assert 'did not follow cmd_vel on V' in _refused(capsys, bag, tmp_path)


def test_refuses_missing_or_mistyped_topics(tmp_path, capsys):
    bag = _synthetic(tmp_path, 'plain', [0.2, 0.4, 0.0], [0.5, 0.0, -0.5])
    assert 'no topic /nothing' in _refused(capsys, bag, tmp_path, '--cmd-topic', '/nothing')
    line = _refused(capsys, bag, tmp_path, '--cmd-topic', '/odom')
    assert '/odom is nav_msgs/msg/Odometry, not geometry_msgs/msg/Twist' in line
    renamed = _synthetic(tmp_path, 'renamed', [0.2, 0.4, 0.0], [0.5, 0.0, -0.5],
                         cmd_topic='/drive')
    # a Twist topic of another name is found by type; with none at all, the bag is refused
    from robust_tracker.bags.storage import BagWriter
    only_odom = tmp_path / 'only_odom'
    with BagWriter(only_odom) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    assert 'no cmd_vel' in _refused(capsys, only_odom, tmp_path)
    status, _, err = run_cli(capsys, renamed, '--output', tmp_path / 'renamed.yaml', '--quiet')
    assert status == 0, err


def test_refuses_a_missing_bag_and_a_bad_config(tmp_path, capsys):
    assert 'no such bag' in _refused(capsys, tmp_path / 'nope', tmp_path)
    with pytest.raises(SystemExit) as stopped:
        identify_main([str(tmp_path / 'nope'), '--bogus'])
    assert stopped.value.code == 2
    assert capsys.readouterr().err == 'identify_base: error: unrecognized arguments: --bogus\n'
    bag = _synthetic(tmp_path, 'plain', [0.2, 0.4, 0.0], [0.5, 0.0, -0.5])
    config = tmp_path / 'bad.yaml'
    config.write_text(open(SETTINGS.source).read().replace('min_rate: 4.0', 'min_rate: -1'))
    assert 'odometry.min_rate must be > 0' in _refused(capsys, bag, tmp_path, '--config', config)


# -- the fitting core ------------------------------------------------------------------------------

def test_segments_merge_ramps_and_split_steps():
    t = np.arange(0.0, 30.0, 0.1)
    ramp = np.clip((t - 2.0) * 0.1, 0.0, 0.3)            # 0 -> 0.3 over 3 s in 0.01 steps
    step = np.where(t >= 12.0, 0.0, ramp)                 # back to 0 in one step
    small = np.where(t >= 20.0, 0.02, step)               # below min_step: no excitation
    odom_t = np.arange(0.0, 30.0, 0.05)
    segments = ident.find_segments('linear', t, small, odom_t, SETTINGS)
    assert [s.kind for s in segments] == ['ramp', 'step']
    assert segments[0].start == pytest.approx(2.1) and segments[0].amplitude == pytest.approx(0.3)
    # the step's segment is cut at max_segment: the command stays steady after it
    assert segments[1].start == pytest.approx(12.0)
    assert segments[1].end == pytest.approx(12.0 + SETTINGS.max_segment)


def test_chunked_model_response_equals_the_simulator_function():
    rng = np.random.default_rng(0)
    cmd_t = np.sort(rng.uniform(0.0, 60.0, 300))
    cmd_u = rng.uniform(-0.5, 0.5, 300)
    samples = np.arange(0.5, 60.0, 0.05)
    whole = velocity_lag_response(cmd_t, cmd_u, samples, 0.4, 0.12)
    chunked = ident.model_response(cmd_t, cmd_u, samples, 1.0, 0.4, 0.12, history=8.0, chunk=97)
    np.testing.assert_allclose(chunked, whole, atol=1e-7)


def test_velocities_from_poses_on_an_arc():
    t = np.linspace(0.0, 2.0, 41)
    v, w = 0.3, 0.8
    theta = w * t
    x, y = v / w * np.sin(theta), v / w * (1.0 - np.cos(theta))
    times, speed, rate = ident.velocities_from_poses(t, x, y, theta)
    np.testing.assert_allclose(rate, w, rtol=1e-12)
    np.testing.assert_allclose(speed, v, rtol=1e-3)     # the chord of each arc
    assert times[0] == t[1]
