"""Fault injection on the controller file (issue 12, items 1, 3, 4): every field NaN, inf, a
string or null, malformed and non-mapping YAML, absurd sample times. Each must be refused with
one ControllerFileError line (never a TypeError / AttributeError / a controller holding NaN)."""
import copy
import math

import numpy as np
import pytest
import yaml

from robust_tracker.config import config_path, load_controller_limits
from robust_tracker.control.controller_file import (ControllerFileError, controller_from_parameters,
                                                    load_controller)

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
