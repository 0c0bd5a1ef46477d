"""Fault injection on the controller file (issue 12, items 1, 3, 4): every field NaN, inf, a
string or null, malformed and non-mapping YAML, absurd sample times. Each must be refused with
one ControllerFileError line (never a TypeError / AttributeError / a controller holding NaN).
And (issue 25) the loop check tracker_node applies: each kind of K_rd whose sampled loop with
the robot's plant is unstable or without the gain margin is refused with one line."""
import copy
import dataclasses
import math

import numpy as np
import pytest
import yaml

from robust_tracker.config import ConfigError, config_path, load_controller_limits
from robust_tracker.control.controller_file import (ControllerFileError, ControllerSchedule,
                                                    controller_from_parameters, load_controller)
from robust_tracker.design.loop import check_controller_loop
from robust_tracker.sim.robot import load_robot_limits

SHIPPED = ('controller.yaml', 'controller_lagaware.yaml')


def _shipped(name='controller.yaml'):
    with open(config_path(name), encoding='utf-8') as handle:
        return yaml.safe_load(handle)


def _write(tmp_path, data, name='controller.yaml'):
    path = tmp_path / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    elif isinstance(data, str):
        path.write_text(data, encoding='utf-8')
    else:
        path.write_text(yaml.safe_dump(data), encoding='utf-8')
    return str(path)


def _with(field, value):
    """The shipped controller file with ``field`` (``controller.X``, ``controller.A[i]``,
    ``design.Y``) set to ``value``."""
    data = copy.deepcopy(_shipped())
    params = data['/**']['ros__parameters']
    section, _, key = field.partition('.')
    if key.endswith(']'):
        key, index = key[:-1].split('[')
        params[section][key][int(index)] = value
    else:
        params[section][key] = value
    return data


def _refused(path, match=None):
    """load_controller(path) raises ControllerFileError with a one-line message (and ``match``)."""
    with pytest.raises(ControllerFileError) as caught:
        load_controller(path)
    message = str(caught.value)
    assert '\n' not in message and message.startswith(path)
    if match is not None:
        assert match in message, message
    return message


@pytest.mark.parametrize('name', SHIPPED)
def test_shipped_controllers_load(name):
    controller = load_controller(config_path(name))
    assert controller.sample_time == 0.1
    assert controller.operating_heading == pytest.approx(math.pi / 4)
    assert np.all(np.isfinite(controller.a))


SCALAR_FIELDS = ['controller.states', 'controller.inputs', 'controller.outputs',
                 'controller.sample_time', 'design.operating_point_heading']
MATRIX_ENTRIES = ['controller.A[0]', 'controller.A[8]', 'controller.B[4]', 'controller.C[5]',
                  'controller.D[0]']
BAD_VALUES = [float('nan'), float('inf'), -float('inf'), 'abc', None]


@pytest.mark.parametrize('value', BAD_VALUES, ids=['nan', 'inf', '-inf', 'string', 'null'])
@pytest.mark.parametrize('field', SCALAR_FIELDS + MATRIX_ENTRIES)
def test_bad_value_in_every_field_is_refused(tmp_path, field, value):
    key = field.split('.')[1].split('[')[0]
    _refused(_write(tmp_path, _with(field, value)), key if key.islower() else 'controller.' + key)


@pytest.mark.parametrize('field', ['controller.A', 'controller.B', 'controller.C', 'controller.D'])
@pytest.mark.parametrize('value', [None, 'abc', 1.0, {'x': 1}, [], [[0.1, 0.2]]])
def test_malformed_matrix_is_refused(tmp_path, field, value):
    _refused(_write(tmp_path, _with(field, value)), 'controller.' + field[-1])


@pytest.mark.parametrize('value', [None, 'abc', 3, [1, 2], True])
def test_design_section_not_a_mapping_is_refused(tmp_path, value):
    data = _shipped()
    data['/**']['ros__parameters']['design'] = value
    _refused(_write(tmp_path, data), 'design')


@pytest.mark.parametrize('value', [math.pi + 1e-6, -math.pi, 7.0, -100.0, True])
def test_heading_out_of_range_is_refused(tmp_path, value):
    _refused(_write(tmp_path, _with('design.operating_point_heading', value)),
             'operating_point_heading')


def test_heading_pi_is_accepted(tmp_path):
    controller = load_controller(_write(tmp_path, _with('design.operating_point_heading', math.pi)))
    assert controller.operating_heading == math.pi


@pytest.mark.parametrize('value', [1000.0, 1.0001, 1e-4, 0.0099, -0.1, 0, 10])
def test_absurd_sample_time_is_refused(tmp_path, value):
    _refused(_write(tmp_path, _with('controller.sample_time', value)), 'sample_time')


@pytest.mark.parametrize('value', [0.01, 0.05, 1.0])
def test_sample_time_within_the_configured_range_is_accepted(tmp_path, value):
    limits = load_controller_limits()
    assert limits.sample_time_min == 0.01 and limits.sample_time_max == 1.0
    assert load_controller(_write(tmp_path, _with('controller.sample_time', value))).sample_time \
        == value


@pytest.mark.parametrize('content, match', [
    (bytes(range(256)) * 4, 'not a text file'),
    (b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR' + b'\xff' * 50, 'not a text file'),
    (b'\x00\x01\x02/**:\n', 'malformed YAML'),
    (b'', 'empty file'),
    (b'# only a comment\n', 'empty file'),
    (b'null\n', 'empty file'),
    (b'- 1\n- 2\n', 'expected a mapping'),
    (b'just a string\n', 'expected a mapping'),
    (b'/**:\n  ros__parameters: [1, 2]\n', 'not a ROS 2 parameter file'),
    (b'/**:\n  ros__parameters:\n    controller: null\n', 'no controller: section'),
    (b'/**:\n  ros__parameters:\n    controller: [1, 2]\n', 'no controller: section'),
    (b'/**:\n  ros__parameters:\n    controller: {sample_time: !!float abc}\n', 'malformed YAML'),
    (b'[' * 5000, None),
    (b'/**:\n  ros__parameters: {controller: {states: 3\n', 'malformed YAML'),
], ids=['binary', 'png', 'control-bytes', 'empty', 'comment-only', 'null', 'list', 'scalar',
        'parameters-list', 'controller-null', 'controller-list', 'bad-float-tag', 'deep-nesting',
        'unclosed'])
def test_malformed_files_are_one_line_errors(tmp_path, content, match):
    _refused(_write(tmp_path, content), match)


def test_directory_instead_of_a_file_is_refused(tmp_path):
    _refused(str(tmp_path), 'directory')


@pytest.mark.parametrize('params', [None, [], 'text', 3.0, {'controller': None},
                                    {'controller': {'states': '3'}}])
def test_controller_from_parameters_refuses_non_mappings(params):
    with pytest.raises(ControllerFileError):
        controller_from_parameters(params, '<test>')


def test_unstable_a_is_refused(tmp_path):
    data = _shipped()
    data['/**']['ros__parameters']['controller']['A'][4] = 1.0001
    _refused(_write(tmp_path, data), 'unstable')


def test_refused_file_changes_nothing_already_loaded(tmp_path):
    """A refused file leaves a controller loaded before it untouched (nothing is cached)."""
    good = load_controller()
    before = good.a.copy()
    _refused(_write(tmp_path, _with('controller.A[0]', float('nan'))))
    np.testing.assert_array_equal(good.a, before)
    np.testing.assert_array_equal(load_controller().a, before)


# ---------------------------------------------------------------------------------------------
# issue 25, item 1: the file's K_rd checked as a loop with the robot's plant, not as a matrix
# ---------------------------------------------------------------------------------------------
PIONEER = load_robot_limits()


def _loop_refused(controller, match, lag=PIONEER.velocity_time_constant,
                  delay=PIONEER.command_delay):
    """check_controller_loop refuses ``controller`` with one line holding ``match``."""
    with pytest.raises(ConfigError) as caught:
        check_controller_loop(controller, lag, delay, 'k.yaml')
    message = str(caught.value)
    assert '\n' not in message and message.startswith('k.yaml: ') and match in message, message
    return message


def _params(name='controller_robust.yaml'):
    return copy.deepcopy(_shipped(name)['/**']['ros__parameters'])


@pytest.mark.parametrize('names', [['controller_lagaware.yaml'], ['controller_robust.yaml'],
                                   ['controller_robust_fast.yaml'],
                                   ['controller_robust.yaml', 'controller_robust_fast.yaml']])
def test_shipped_lag_aware_controllers_pass_the_loop_check_with_the_pioneer(names):
    controller = load_controller([config_path(name) for name in names] if len(names) > 1
                                 else config_path(names[0]))
    worst = check_controller_loop(controller, PIONEER.velocity_time_constant,
                                  PIONEER.command_delay)
    assert 0.9 < worst < 1.0


@pytest.mark.parametrize('entry', range(6))
def test_absurd_feedthrough_is_refused_as_an_unstable_loop(entry):
    """The campaign's file: one D entry 1e6, every other field valid: it loads (A is stable)
    and makes the robot chatter; the loop check refuses it."""
    params = _params()
    params['controller']['D'][entry] = 1e6
    controller = controller_from_parameters(params, 'k.yaml')
    _loop_refused(controller, 'is unstable: spectral radius')


def test_sign_flipped_controller_is_refused_as_an_unstable_loop():
    """Positive feedback (C and D negated): A alone is as stable as before."""
    params = _params()
    for key in ('C', 'D'):
        params['controller'][key] = [-value for value in params['controller'][key]]
    _loop_refused(controller_from_parameters(params, 'k.yaml'), 'is unstable')


def test_stable_loop_without_the_gain_margin_is_refused():
    """controller_lagaware stays stable up to x2.0 on both gains: scaled by 1.6 its nominal
    loop is stable, but a gain error of x1.5 on top of that is not."""
    params = _params('controller_lagaware.yaml')
    for key in ('C', 'D'):
        params['controller'][key] = [1.6 * value for value in params['controller'][key]]
    controller = controller_from_parameters(params, 'k.yaml')
    margin = load_controller_limits().loop_gain_margin
    message = _loop_refused(controller, 'stable but without the gain margin x%g' % margin)
    assert 'gain x%.3g' % margin in message


def test_the_robot_files_plant_decides():
    """The paper's K_rd (designed without a lag) passes with a base whose velocity lag is
    0.05 s and is refused with the Pioneer's 0.46 s, unstable from 0.65 m/s of the 0.1-0.9 m/s
    it declares; the lag-aware one is refused with the Neato's 0.39 s dead time."""
    paper = load_controller(config_path('controller.yaml'))
    assert check_controller_loop(paper, 0.05, 0.0) < 1.0
    message = _loop_refused(paper, 'is unstable')
    assert 'velocity lag 0.46 s' in message and 'V = 0.9 m/s' in message
    assert '0.1-0.9 m/s' in message
    _loop_refused(load_controller(config_path('controller_lagaware.yaml')), 'is unstable',
                  lag=0.04, delay=0.39)


def test_each_scheduled_controller_is_checked_over_its_own_speeds():
    """The paper's K_rd keeps the margin with the Pioneer's lag up to 0.45 m/s: scheduled for
    0.1-0.45 m/s (the fast robust design above) it passes; scheduled for 0.5-0.9 m/s it fails
    there, even though the slow member passes over its own 0.1-0.5 m/s."""
    paper = load_controller(config_path('controller.yaml'))
    robust = load_controller(config_path('controller_robust.yaml'))
    fast = load_controller(config_path('controller_robust_fast.yaml'))
    low = ControllerSchedule((dataclasses.replace(paper, speed_range=(0.1, 0.45)),
                              dataclasses.replace(fast, speed_range=(0.45, 0.9))))
    assert check_controller_loop(low, 0.46, 0.0) < 1.0
    high = ControllerSchedule((robust, dataclasses.replace(paper, speed_range=(0.5, 0.9))))
    message = _loop_refused(high, 'declared speeds 0.5-0.9 m/s')
    assert 'V = 0.9 m/s' in message


def test_a_file_without_a_speed_range_is_refused_by_the_loop_check():
    params = _params('controller.yaml')
    del params['design']['robust_stability_velocity_range']
    controller = controller_from_parameters(params, 'k.yaml')
    assert controller.speed_range is None and controller.design_speed_range is None
    _loop_refused(controller, 'declares no speed range', lag=0.05)
