"""design_controller --robot ROBOT.yaml: the lag-aware robust design for a given base, from a robot
file (config/pioneer2dx.yaml's format, or one identify_base wrote), and the tau = 0.8 s target:
record -> identify -> design beats the Pioneer's shipped controller on that base."""
import dataclasses

import numpy as np
import pytest
import yaml

from robust_tracker.bags.identify_base import main as identify_main
from robust_tracker.bags.identify_base import write_recording_bag
from robust_tracker.config import ConfigError, config_path
from robust_tracker.control.controller_file import load_controller
from robust_tracker.design import synthesis as design
from robust_tracker.design.cli import main as design_main
from robust_tracker.design.cli import reduction_order
from robust_tracker.evaluate.closed_loop import make_controller, run_closed_loop, run_metrics
from robust_tracker.evaluate.variation import PlantVariation
from robust_tracker.reference.trajectories import builtin_trajectory
from robust_tracker.sim.identification import load_recording_plan, simulate_recording
from robust_tracker.sim.robot import load_robot_limits

from design_compare import assert_same_controller

PIONEER = load_robot_limits()
SETTINGS = design.load_robot_design_settings()


def params(path):
    with open(path, encoding='utf-8') as handle:
        return yaml.safe_load(handle)['/**']['ros__parameters']


def identified_robot_file(path, tau=0.46, delay=0.0, free=(0.07, 0.37), fold=True,
                          max_linear_velocity=0.33, ranges=None):
    """A robot file shaped as identify_base writes it (robot: + identification:)."""
    ranges = ranges or {'gain_range': [0.95, 1.2], 'time_constant_range': [0.3, 0.6],
                        'delay_range': [0.25, 0.5]}
    channel = {}
    for key, value in ranges.items():
        channel[key] = value
        channel['lag_only_' + key] = value
    data = {
        'robot': {'name': 'test_base', 'max_linear_velocity': max_linear_velocity,
                  'max_angular_velocity': 1.0, 'max_linear_acceleration': 1.0,
                  'max_angular_acceleration': 2.0, 'velocity_time_constant': tau,
                  'command_delay': delay, 'command_timeout': 0.5, 'wheel_base': 0.33,
                  'footprint_radius': 0.25},
        'identification': {
            'fold_delay': fold,
            'joint': {'time_constant': free[0], 'delay': free[1], 'gains': [1.0, 0.97],
                      'lag_only_time_constant': tau, 'lag_only_gains': [1.05, 0.99]},
            'linear': channel, 'angular': channel}}
    path.write_text(yaml.safe_dump(data))
    return path


def test_pioneer_robot_file_gives_the_shipped_robust_controller(tmp_path, capsys):
    output = tmp_path / 'pioneer.yaml'
    assert design_main(['--robot', config_path('pioneer2dx.yaml'), '--output', str(output)]) == 0
    out = capsys.readouterr().out
    assert 'robot pioneer2dx' in out and 'wrote' in out
    ours, shipped = params(output), params(config_path('controller_robust.yaml'))
    assert_same_controller(shipped['controller'], ours['controller'])   # the same K_rd
    figures = ours['design']
    assert figures['robot_name'] == 'pioneer2dx' and figures['robot_identified'] is False
    assert figures['robot_velocity_time_constant'] == 0.46
    # the family around the robot's own model: lag 0.46 (1 -/+ 0.3), delay up to 0.1 s
    assert figures['plant_family_velocity_time_constant_range'] == pytest.approx([0.322, 0.598])
    assert figures['plant_family_command_delay_range'] == [0.0, 0.1]
    assert figures['plant_family_velocity_range'] == [0.1, 0.5]
    assert figures['plant_family_spectral_radius_max'] < 1.0
    controller = load_controller(str(output))          # the tracker's loader takes it
    assert controller.speed_range == (0.1, 0.5)


def test_identified_file_widens_the_family_and_checks_the_free_fit(tmp_path):
    robot = design.load_robot_model(str(identified_robot_file(tmp_path / 'robot.yaml')))
    config = design.robot_design_config(robot, SETTINGS)
    family = config.plant_family
    assert config.actuator_time_constant == 0.46 and config.command_delay == 0.0
    # lag: 0.46 (1 -/+ 0.3) = [0.322, 0.598], widened to the segments' [0.3, 0.6]
    assert family['velocity_time_constant'] == pytest.approx([0.3, 0.6])
    # folded delay: [0, margin]; the segments' delay range is the free fit's, checked apart
    assert family['command_delay'] == pytest.approx([0.0, 0.1])
    # gains around the lag-only gains, widened to the segments' range
    assert family['linear_gain'] == pytest.approx([min(1.05 * 0.9, 0.95), 1.2])
    assert family['angular_gain'] == pytest.approx([min(0.99 * 0.85, 0.95), 1.2])
    assert family['velocity'] == pytest.approx([0.1, 0.33])      # capped at the robot's speed
    members = design.free_fit_members(config, robot)
    assert {(m['lag'], m['delay']) for m in members} == {(0.07, 0.37)}
    assert len({m['velocity'] for m in members}) == family['points']
    assert {m['linear_gain'] for m in members} >= {1.0, family['linear_gain'][0],
                                                  family['linear_gain'][1]}


def test_identified_file_design_writes_a_loadable_controller(tmp_path, capsys):
    robot = identified_robot_file(tmp_path / 'robot.yaml')
    output = tmp_path / 'controller.yaml'
    assert design_main(['--robot', str(robot), '--output', str(output)]) == 0
    out = capsys.readouterr().out
    assert 'sampled loop on the free fit (tau 0.07 s + delay 0.37 s' in out
    figures = params(output)['design']
    assert figures['robot_fold_delay'] is True
    assert figures['robot_free_fit_delay'] == 0.37
    assert 0.9 < figures['robot_free_fit_spectral_radius_max'] < 1.0
    assert figures['plant_family_velocity_range'] == [0.1, 0.33]
    tracker = make_controller('hinf', load_robot_limits(str(robot)), controller_file=str(output))
    assert tracker.controller.states == params(output)['controller']['states']


def test_a_free_fit_the_controller_cannot_hold_is_refused(tmp_path, capsys):
    robot = identified_robot_file(tmp_path / 'robot.yaml', free=(0.5, 0.9))
    output = tmp_path / 'controller.yaml'
    output.write_text('old\n')
    assert design_main(['--robot', str(robot), '--output', str(output), '--quiet']) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'not stable on the identified free fit' in err[0]
    assert output.read_text() == 'old\n'


@pytest.mark.parametrize('change, message', [
    ({'max_linear_velocity': 0.05}, 'not above the lowest speed'),
    ({'velocity_time_constant': -0.1}, 'velocity_time_constant must be > 0'),
    ({'command_delay': 2.0}, 'command_delay must be <= 1.0'),
])
def test_unusable_robot_files_exit_2_with_one_line(tmp_path, capsys, change, message):
    robot = tmp_path / 'robot.yaml'
    data = yaml.safe_load(open(config_path('pioneer2dx.yaml')))
    data['robot'].update(change)
    robot.write_text(yaml.safe_dump(data))
    assert design_main(['--robot', str(robot), '--output', str(tmp_path / 'c.yaml')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / 'c.yaml').exists()
    assert design_main(['--robot', str(tmp_path / 'missing.yaml'), '--output',
                        str(tmp_path / 'c.yaml')]) == 2
    assert 'file not found' in capsys.readouterr().err


def test_reduction_order_is_the_fewest_states_within_the_bound():
    hsv = np.array([5.0, 4.0, 1.0, 0.5, 0.4, 0.2, 0.05, 0.01])
    # bounds 2 sum(sigma_i>r): r=5 -> 0.52, r=6 -> 0.12
    assert reduction_order(hsv, 5, 0.62, 10) == 5
    assert reduction_order(hsv, 5, 0.3, 10) == 6
    assert reduction_order(hsv, 5, 1e-6, 7) == 7        # capped at the loader's max_states
    assert reduction_order(hsv, 3, 10.0, 10) == 3       # never below the base design's order


def test_robot_design_settings_are_validated(tmp_path):
    bad = tmp_path / 'design_robot.yaml'
    bad.write_text(open(SETTINGS.source).read().replace('velocity: [0.1, 0.5]',
                                                        'velocity: [0.5, 0.1]'))
    with pytest.raises(ConfigError, match='velocity must be \\[low, high\\]'):
        design.load_robot_design_settings(str(bad))


# -- the target: a base with tau = 0.8 s -----------------------------------------------------------

def test_designed_for_a_slow_base_beats_the_shipped_controller_there(tmp_path):
    """Record the recording plan on the Pioneer with a 0.8 s lag, identify it, design for it, and
    track the abrupt path on that base: lower RMS than the Pioneer's shipped lag-aware K_rd (with
    the Pioneer's robot file, and with the identified one). bench/bench_identify.py prints it."""
    lag = 0.8
    plan = load_recording_plan()
    cmd_t, cmd_v, cmd_w = plan.schedule()
    slow = dataclasses.replace(PIONEER, velocity_time_constant=lag)
    odometry = simulate_recording(slow, cmd_t, cmd_v, cmd_w, plan.odometry_rate,
                                  noise=plan.odometry_noise, seed=1)
    bag = write_recording_bag(tmp_path / 'recording', cmd_t, cmd_v, cmd_w, odometry)
    robot, controller = tmp_path / 'robot.yaml', tmp_path / 'controller.yaml'
    assert identify_main([str(bag), '--output', str(robot), '--quiet']) == 0
    identified = load_robot_limits(str(robot))
    assert identified.velocity_time_constant == pytest.approx(lag, rel=0.05)
    assert design_main(['--robot', str(robot), '--output', str(controller), '--quiet']) == 0
    trajectory = builtin_trajectory('abrupt')
    plant = PlantVariation(lag=lag)

    def rms(limits, **overrides):
        tracker = make_controller('hinf', limits, **overrides)
        run = run_closed_loop(tracker, trajectory, PIONEER, variation=plant)
        assert np.isfinite(run.goal_time), 'goal not reached'
        return run_metrics(run, trajectory)['rms_position_error_m']

    designed = rms(identified, controller_file=str(controller))
    shipped = rms(PIONEER)                          # config/tracker.yaml's controller_file
    shipped_identified_file = rms(identified)
    print('\ntau 0.8 s base, abrupt: designed %.1f mm, shipped %.1f mm, shipped K_rd with the '
          'identified robot file %.1f mm' % (1e3 * designed, 1e3 * shipped,
                                             1e3 * shipped_identified_file))
    assert designed < shipped
    assert designed < shipped_identified_file
