"""A real `colcon build` (colcon from PyPI) lays the package out the way `ros2 run` expects."""
import os
import re
import subprocess
import sys

import pytest

from design_compare import assert_same_design

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _console_scripts():
    with open(os.path.join(REPO, 'setup.py')) as handle:
        return re.findall(r"'(\w+) = robust_tracker\.", handle.read())


@pytest.fixture(scope='module')
def colcon_install(colcon_workspace):
    """The package's install prefix of the session's one colcon build (conftest)."""
    return colcon_workspace / 'install' / 'robust_tracker'


def test_every_executable_lands_in_lib_package(colcon_install):
    scripts = _console_scripts()
    assert 'design_controller' in scripts and len(scripts) >= 8
    for name in scripts:
        path = colcon_install / 'lib' / 'robust_tracker' / name
        assert path.is_file() and os.access(path, os.X_OK), path


def test_config_launch_and_index_are_installed(colcon_install):
    share = colcon_install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'robust_tracker').is_file()
    assert (share / 'robust_tracker' / 'package.xml').is_file()
    for name in os.listdir(os.path.join(REPO, 'config')):
        if name.endswith('.yaml'):
            assert (share / 'robust_tracker' / 'config' / name).is_file(), name
    launch_dir = os.path.join(REPO, 'launch')
    for name in (os.listdir(launch_dir) if os.path.isdir(launch_dir) else []):
        if name.startswith('.'):
            continue
        assert (share / 'robust_tracker' / 'launch' / name).is_file(), name


def test_installed_design_controller_runs_from_the_install_space(colcon_install, tmp_path):
    site = next(colcon_install.glob('lib/python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(colcon_install))
    where = subprocess.run([sys.executable, '-c', 'import robust_tracker; print(robust_tracker.__file__)'],
                           capture_output=True, text=True, env=env, cwd=tmp_path).stdout
    assert where.startswith(str(site)), where
    output = tmp_path / 'controller.yaml'
    completed = subprocess.run(
        [str(colcon_install / 'lib' / 'robust_tracker' / 'design_controller'), '--quiet',
         '--output', str(output)], capture_output=True, text=True, timeout=120, env=env,
        cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    with open(os.path.join(REPO, 'config', 'controller.yaml')) as handle:
        assert_same_design(handle.read(), output.read_text())
