"""``python -m robust_tracker.evaluate``: the plant-variation flags, the JSON's ``diverged`` and
echo of the plant, and bad values (one line on stderr, exit code 2, nothing on stdout)."""
import json
import os
import subprocess
import sys

import pytest

from robust_tracker.evaluate.closed_loop import evaluate, main
from robust_tracker.evaluate.variation import PlantVariation
from robust_tracker.reference.trajectories import builtin_trajectory
from robust_tracker.sim.robot import load_robot_limits

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LIMITS = load_robot_limits()


def _json(capsys, *flags):
    assert main(['--controller', 'kanayama', '--trajectory', 'circle', '--json', *flags]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def test_json_has_diverged_and_echoes_the_nominal_plant(capsys):
    result = _json(capsys)
    assert result['diverged'] is False
    assert result['plant_variation'] == {
        'lag_s': LIMITS.velocity_time_constant, 'delay_s': LIMITS.command_delay, 'v_scale': 1.0,
        'w_scale': 1.0, 'slip': 0.0, 'start_offset': [0.0, 0.0, 0.0], 'odometry_noise': False}
    _, direct = evaluate('kanayama', builtin_trajectory('circle'), LIMITS)
    assert result['rms_position_error_m'] == direct['rms_position_error_m']


def test_flags_reach_the_plant_and_are_echoed(capsys):
    flags = ['--lag', '0.7', '--delay', '0.13', '--v-scale', '0.9', '--w-scale', '1.15',
             '--slip', '0.05', '--seed', '3', '--start-offset=-0.2,0.1,0.3']
    result = _json(capsys, *flags)
    assert result['plant_variation'] == {'lag_s': 0.7, 'delay_s': 0.13, 'v_scale': 0.9,
                                         'w_scale': 1.15, 'slip': 0.05,
                                         'start_offset': [-0.2, 0.1, 0.3],
                                         'odometry_noise': True}   # --seed turns it on
    variation = PlantVariation(lag=0.7, delay=0.13, v_scale=0.9, w_scale=1.15, slip=0.05,
                               start_offset=(-0.2, 0.1, 0.3))
    _, direct = evaluate('kanayama', builtin_trajectory('circle'), LIMITS, seed=3, noise=True,
                         variation=variation)
    assert result['rms_position_error_m'] == direct['rms_position_error_m']
    nominal = _json(capsys)
    assert result['rms_position_error_m'] != nominal['rms_position_error_m']
    # each flag alone changes the run
    for flag in (['--lag', '0.7'], ['--delay', '0.13'], ['--v-scale', '0.9'], ['--w-scale', '1.15'],
                 ['--start-offset', '0,0.3,0']):
        assert _json(capsys, *flag)['rms_position_error_m'] != nominal['rms_position_error_m'], flag


def test_text_output_lists_the_plant(capsys):
    assert main(['--controller', 'kanayama', '--trajectory', 'circle', '--delay', '0.1']) == 0
    out = capsys.readouterr().out
    assert 'diverged' in out and 'plant_delay_s                0.1000' in out


@pytest.mark.parametrize('flags', [
    ['--lag', '-0.1'], ['--delay', '-0.01'], ['--lag', 'nan'], ['--delay', 'inf'],
    ['--v-scale', '0'], ['--w-scale', '-1'], ['--v-scale', 'nan'], ['--slip', '-0.1'],
    ['--slip', 'inf'], ['--delay', 'soon'], ['--start-offset', '1,2'],
    ['--start-offset', '1,nan,0'], ['--start-offset', 'a,b,c'], ['--start-offset', '1,2,3,4'],
    ['--start-offset=0,0,inf']])
def test_bad_values_give_one_line_and_exit_2(capsys, flags):
    try:
        code = main(['--controller', 'kanayama', '--trajectory', 'circle', '--json', *flags])
    except SystemExit as stop:       # argparse's own conversions exit through the parser
        code = stop.code
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ''
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('evaluate: error: '), captured.err


def test_bad_value_from_the_command_line_has_no_traceback(ros_env):
    result = subprocess.run(
        [sys.executable, '-m', 'robust_tracker.evaluate', '--trajectory', 'circle', '--lag', '-1'],
        cwd=REPO, env=ros_env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stdout == ''
    assert result.stderr.strip() == 'evaluate: error: lag must be >= 0 s, got -1.0'


# issue 25, item 2: a trajectory file the tracker would refuse as a path
@pytest.mark.parametrize('cell, fragment', [
    ('1e300', 'lies beyond max_path_coordinate = 100000 m'),
    ('-100000.5', 'lies beyond max_path_coordinate = 100000 m'),
    ('nan', "'nan' is not finite"), ('-inf', "'-inf' is not finite"),
    ('1e400', "'1e400' is not finite")])          # a float beyond double's range is inf
@pytest.mark.parametrize('column', ['x', 'y'])
def test_trajectory_file_beyond_the_trackers_bound_or_not_finite_exits_2(tmp_path, capsys, cell,
                                                                          fragment, column):
    path = tmp_path / 'far.csv'
    far = ('3,%s,0' if column == 'x' else '3,0,%s') % cell
    path.write_text('t,x,y\n# a comment line\n0,0,0\n1,0.3,0\n%s\n4,1.2,0\n' % far)
    code = main(['--controller', 'kanayama', '--trajectory-file', str(path), '--json'])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ''
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('evaluate: error: %s:5: ' % path), captured.err
    assert fragment in lines[0], lines[0]


def test_the_evaluators_bound_is_the_tracker_nodes(tmp_path, ros_env):
    """The bound is tracker_node's max_path_coordinate (its default and its shipped parameter
    file agree); at the bound the file is taken. Over the command line: one line, no numpy
    overflow warnings."""
    from robust_tracker.evaluate.closed_loop import tracker_max_path_coordinate
    from robust_tracker.nodes.tracker_node import PARAMETERS
    bound = tracker_max_path_coordinate()
    assert bound == PARAMETERS['max_path_coordinate'][0] == 1e5
    path = tmp_path / 'far.csv'
    path.write_text('t,x,y\n0,%r,0\n50,%r,1\n' % (bound - 10.0, bound))
    assert main(['--controller', 'kanayama', '--trajectory-file', str(path), '--json']) == 0
    path.write_text('t,x,y\n0,0,0\n1,1e300,0\n2,2,0\n')
    result = subprocess.run(
        [sys.executable, '-m', 'robust_tracker.evaluate', '--trajectory-file', str(path)],
        cwd=REPO, env=ros_env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and result.stdout == ''
    assert result.stderr.strip() == ('evaluate: error: %s:3: point at (1e+300, 0) lies beyond '
                                     'max_path_coordinate = 100000 m' % path)
