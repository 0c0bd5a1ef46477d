"""The offline design (paper §2-5): model, assumptions, synthesis, reduction, output file."""
import copy
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from robust_tracker.design import loop
from robust_tracker.design import synthesis as design
from robust_tracker.design.cli import main as design_main
from robust_tracker.design.output import controller_yaml_text
from robust_tracker.config import config_path
from robust_tracker.design.model import controllability_matrix, linearize

from design_compare import assert_same_design

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope='module')
def default_result():
    return design.run_design(design.load_design_config(), log=lambda *_: None)


def _design_yaml():
    with open(config_path('design.yaml')) as handle:
        return yaml.safe_load(handle)


def _run_cli(tmp_path, data=None, raw_text=None, output=None):
    config_file = tmp_path / 'design.yaml'
    if raw_text is not None:
        config_file.write_text(raw_text)
    else:
        config_file.write_text(yaml.safe_dump(data))
    output = output or tmp_path / 'controller.yaml'
    return subprocess.run([sys.executable, '-m', 'robust_tracker.design', '--config',
                           str(config_file), '--output', str(output)],
                          capture_output=True, text=True, timeout=120, cwd=REPO), output


def test_eq8_jacobians_at_the_operating_point():
    a, b = linearize(0.5, math.radians(45.0))
    np.testing.assert_allclose(a, [[0, 0, -0.3536], [0, 0, 0.3536], [0, 0, 0]], atol=5e-5)
    np.testing.assert_allclose(b, [[0.7071, 0], [0.7071, 0], [0, 1]], atol=5e-5)


@pytest.mark.parametrize('velocity', [-0.9, -0.1, 0.1, 0.5, 2.0])
@pytest.mark.parametrize('heading_deg', [-170.0, 0.0, 45.0, 90.0])
def test_eq6_controllable_exactly_when_moving(velocity, heading_deg):
    a, b = linearize(velocity, math.radians(heading_deg))
    assert np.linalg.matrix_rank(controllability_matrix(a, b)) == 3
    a0, b0 = linearize(0.0, math.radians(heading_deg))
    assert np.linalg.matrix_rank(controllability_matrix(a0, b0)) == 2


def test_lm_bound_matches_the_paper_weight_at_dc_and_levels_off_at_high_frequency(default_result):
    bound = default_result.lm_family_bound
    omegas = default_result.config.omegas
    assert bound[0] == pytest.approx(0.8036, abs=5e-4)
    corner = np.argmin(np.abs(omegas - 0.5))
    weight = default_result.lm_weight
    assert weight[corner] == pytest.approx(bound[corner], rel=0.05)
    assert bound[-1] == pytest.approx(0.0109, abs=2e-4)
    assert weight[-1] < 0.0025
    assert not default_result.lm_bounds_family
    fitted = design.lm_weight_magnitude(default_result.lm_fitted,
                                        default_result.config.lm_denominator, omegas)
    assert np.all(fitted >= bound)


def test_condition1_modes_of_the_generalized_plant(default_result):
    report = default_result.assumptions
    np.testing.assert_allclose(report.uncontrollable_modes, [-0.5], atol=1e-6)
    np.testing.assert_allclose(report.observable_modes, [0.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(sorted(report.unobservable_modes),
                               [-15.0, -5.0, -5.0, -0.5, -0.5, -0.5], atol=2e-3)
    assert report.ok and all(report.holds.values())


def test_default_design_matches_the_paper(default_result):
    assert default_result.gamma < 1.0
    assert default_result.closed_loop_norm <= default_result.gamma * (1 + 1e-6)
    top = default_result.hankel_singular_values[:4]
    paper = np.array(design.PAPER_HANKEL_SINGULAR_VALUES[:4])
    assert np.all(np.abs(top - paper) / paper < 0.10), top
    assert default_result.reduction_error <= default_result.reduction_bound
    assert np.all(default_result.spectral_radii < 1.0)


def test_reduced_discrete_controller_stable_over_the_whole_family(default_result):
    a_d = default_result.controller_d[0]
    assert np.max(np.abs(np.linalg.eigvals(a_d))) < 1.0
    lambdas = np.linspace(-1, 1, 201)
    for lam in lambdas:
        plant_d = loop.zoh_discretize(default_result.family.member(lam), 0.1)
        assert loop.spectral_radius(plant_d, default_result.controller_d) < 1.0, lam


def test_without_extra_inputs_assumption4_fails_with_one_sentence(tmp_path):
    data = _design_yaml()
    data['design']['weights']['extra_input_gain'] = 0.0
    completed, output = _run_cli(tmp_path, data)
    assert completed.returncode == 3
    assert 'assumption 4 fails at omega = 0 rad/s' in completed.stderr
    assert 'Traceback' not in completed.stderr
    assert len(completed.stderr.strip().splitlines()) == 1
    assert not output.exists()


def test_zero_control_weight_is_refused_before_the_solver(tmp_path):
    data = _design_yaml()
    data['design']['weights']['control_weight'] = 0.0
    completed, _ = _run_cli(tmp_path, data)
    assert completed.returncode == 3
    assert 'assumption 2 fails' in completed.stderr
    assert 'Traceback' not in completed.stderr


def test_synthesis_time_limit_stops_a_hung_solver():
    started = __import__('time').perf_counter()
    config = design.load_design_config()
    plant = design.build_generalized_plant(config, design.UncertaintyFamily(
        config.linear_velocity, config.heading, config.velocity_spread, config.b1,
        config.c1_diagonal * np.eye(3)))
    plant.d12 = np.zeros_like(plant.d12)   # the singular problem SB10AD never returns from
    with pytest.raises(design.DesignError, match='time limit'):
        design.synthesize(plant, time_limit=2.0)
    assert __import__('time').perf_counter() - started < 10.0


def _mutate(data, path, value):
    node = data['design']
    keys = path.split('.')
    for key in keys[:-1]:
        node = node[key]
    if value is KeyError:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value


@pytest.mark.parametrize('path, value, message', [
    ('discretization.sample_time', KeyError, "missing key 'discretization.sample_time'"),
    ('discretization.sample_time', 0.0, 'sample_time must be > 0'),
    ('discretization.sample_time', -0.1, 'sample_time must be > 0'),
    ('reduction.order', 12, 'exceeds the full controller order 9'),
    ('weights.control_weight', 'abc', 'control_weight must be a number'),
    ('weights.performance.gains', [0.17, 'x', 0.17], 'gains must be a list of finite numbers'),
])
def test_bad_design_yaml_exits_2_and_keeps_the_old_file(tmp_path, path, value, message):
    data = copy.deepcopy(_design_yaml())
    _mutate(data, path, value)
    output = tmp_path / 'controller.yaml'
    output.write_text('old controller\n')
    completed, _ = _run_cli(tmp_path, data, output=output)
    assert completed.returncode == 2, completed.stderr
    assert message in completed.stderr
    assert len(completed.stderr.strip().splitlines()) == 1
    assert 'Traceback' not in completed.stderr
    assert output.read_text() == 'old controller\n'


def test_malformed_yaml_exits_2(tmp_path):
    output = tmp_path / 'controller.yaml'
    output.write_text('old controller\n')
    completed, _ = _run_cli(tmp_path, raw_text='design: [unclosed\n', output=output)
    assert completed.returncode == 2
    assert 'malformed YAML' in completed.stderr
    assert output.read_text() == 'old controller\n'


def test_committed_controller_equals_a_fresh_run_and_runs_are_byte_identical(tmp_path):
    """Two runs on one machine give the same bytes; the committed file agrees with them but for
    LAPACK's last digits, which differ between machines (design_compare)."""
    first, second = tmp_path / 'a.yaml', tmp_path / 'b.yaml'
    for output in (first, second):
        assert design_main(['--quiet', '--output', str(output)]) == 0
    assert first.read_bytes() == second.read_bytes()
    with open(config_path('controller.yaml')) as handle:
        assert_same_design(handle.read(), first.read_text(),
                           what='config/controller.yaml is stale (rerun design_controller)')


def test_controller_yaml_is_a_ros2_parameter_file(default_result):
    data = yaml.safe_load(controller_yaml_text(default_result))
    params = data['/**']['ros__parameters']
    ctrl = params['controller']
    n, m, p = ctrl['states'], ctrl['inputs'], ctrl['outputs']
    assert (n, m, p) == (3, 3, 2)
    for key, size in (('A', n * n), ('B', n * m), ('C', p * n), ('D', p * m)):
        assert len(ctrl[key]) == size and all(isinstance(v, float) for v in ctrl[key])
    assert ctrl['sample_time'] == 0.1
    for key in ('gamma', 'hankel_singular_values', 'closed_loop_hinf_norm',
                'discrete_spectral_radius_max', 'operating_point_linear_velocity',
                'weight_h_gains', 'weight_lm_numerator'):
        assert key in params['design']
    np.testing.assert_allclose(np.reshape(ctrl['A'], (3, 3)), default_result.controller_d[0],
                               rtol=1e-8, atol=1e-12)


def test_ros2_parameter_parser_reads_the_controller_file():
    pytest.importorskip('rclpy')
    from rclpy.parameter import parameter_dict_from_yaml_file
    params = parameter_dict_from_yaml_file(config_path("controller.yaml"), use_wildcard=True)
    assert len(params['controller.A'].value.double_array_value) == 9
    assert params['design.gamma'].value.double_value < 1.0


# --- fault injection (issue 12, items 3, 4, 11) ------------------------------------------------

def _one_line_exit_2(completed):
    assert completed.returncode == 2, (completed.returncode, completed.stderr)
    assert 'Traceback' not in completed.stderr
    assert len(completed.stderr.strip().splitlines()) == 1, completed.stderr
    return completed.stderr


@pytest.mark.parametrize('content', [bytes(range(256)) * 8, b'\x89PNG\r\n\x1a\n' + b'\xfe' * 99,
                                     b'', b'null\n', b'- design\n', b'design: null\n'],
                         ids=['binary', 'png', 'empty', 'null', 'list', 'design-null'])
def test_binary_or_non_mapping_design_yaml_exits_2(tmp_path, content):
    config_file = tmp_path / 'design.yaml'
    config_file.write_bytes(content)
    output = tmp_path / 'controller.yaml'
    output.write_text('old controller\n')
    completed = subprocess.run([sys.executable, '-m', 'robust_tracker.design', '--config',
                                str(config_file), '--output', str(output)],
                               capture_output=True, text=True, timeout=120, cwd=REPO)
    assert str(config_file) in _one_line_exit_2(completed)
    assert output.read_text() == 'old controller\n'


@pytest.mark.parametrize('sample_time', [1e-6, 1e-4, 1000.0, 1.5])
def test_absurd_sample_time_is_refused_before_synthesis(tmp_path, sample_time):
    data = copy.deepcopy(_design_yaml())
    _mutate(data, 'discretization.sample_time', sample_time)
    completed, output = _run_cli(tmp_path, data)
    stderr = _one_line_exit_2(completed)
    assert 'sample_time' in stderr and 'accepted range' in stderr
    assert '[1/7]' not in completed.stdout     # refused before the design's first step
    assert not output.exists()


@pytest.mark.parametrize('target', ['directory', 'under-a-file'])
def test_unusable_output_exits_2_before_the_design(tmp_path, target):
    if target == 'directory':
        output = tmp_path / 'outdir'
        output.mkdir()
    else:
        (tmp_path / 'plain').write_text('x')
        output = tmp_path / 'plain' / 'controller.yaml'
    completed, _ = _run_cli(tmp_path, _design_yaml(), output=output)
    assert str(output) in _one_line_exit_2(completed)
    assert '[1/7]' not in completed.stdout
    if target == 'directory':
        assert os.listdir(output) == []


def test_outputs_get_normal_permissions(tmp_path):
    """0644 under umask 022, 0640 under 027: a normally created file, not mkstemp's 0600."""
    for mask, expected in ((0o022, 0o644), (0o027, 0o640)):
        output = tmp_path / ('controller_%o.yaml' % mask)
        previous = os.umask(mask)
        try:
            assert design_main(['--quiet', '--output', str(output)]) == 0
        finally:
            os.umask(previous)
        assert os.stat(output).st_mode & 0o777 == expected
