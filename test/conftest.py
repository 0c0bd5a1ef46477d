"""Test harness settings shared by every test.

Every ROS process a test starts inherits ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
``ROS_DOMAIN_ID`` of this pytest run's own, set here once, before anything imports rclpy, so no DDS
discovery traffic leaves loopback and parallel runs cannot cross-talk.
"""
import os
import shutil
import subprocess
import sys

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
if 'ROBUST_TRACKER_TEST_DOMAIN' not in os.environ:
    os.environ['ROBUST_TRACKER_TEST_DOMAIN'] = str(10 + os.getpid() % 90)
# pytest-xdist's workers inherit the controller's domain; each takes its own, 7 apart (the
# integration modules' own domains lie 15, 30, 45 and 60 above their worker's)
_WORKER = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
_WORKER_INDEX = int(_WORKER[2:]) if _WORKER[2:].isdigit() else 0
os.environ['ROS_DOMAIN_ID'] = str(
    (int(os.environ['ROBUST_TRACKER_TEST_DOMAIN']) - 10 + 7 * _WORKER_INDEX) % 90 + 10)

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED_DATA = os.path.join(os.path.dirname(REPO), 'shared', 'data')
NEATO = os.path.join(SHARED_DATA, 'neato_comprobo24')
ROS2_TOOLS = os.path.join(os.path.dirname(REPO), 'shared', 'ros2-jazzy-tools')
_COLCON_SKIP = {'.venv', '.git', 'build', 'install', 'log', 'output', '.pytest_cache', '__pycache__'}


@pytest.fixture
def ros_env():
    """Environment for a child ROS process: loopback discovery and this run's domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = os.environ['ROS_DOMAIN_ID']
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def neato_bag():
    """Path of a real Neato bag folder in ../shared/data, or skip when the data is absent."""
    def _get(name):
        path = os.path.join(NEATO, name)
        if not os.path.isdir(path):
            pytest.skip('real robot data %s not present' % path)
        return path
    return _get


@pytest.fixture(scope='module')
def ros_context():
    """An rclpy context of the test module's own (test-side nodes over real DDS)."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture(scope='session')
def colcon_workspace(tmp_path_factory):
    """A real ``colcon build`` of a copy of the tree (colcon from PyPI), once per session: the
    workspace folder, with ``install/setup.sh`` and ``install/robust_tracker``."""
    colcon = shutil.which('colcon', path=os.path.dirname(sys.executable))
    if colcon is None:
        pytest.fail('colcon is not installed next to %s (requirements.txt pins it)' % sys.executable)
    workspace = tmp_path_factory.mktemp('ws')
    shutil.copytree(REPO, workspace / 'src' / 'robust_tracker',
                    ignore=lambda _dir, names: [n for n in names if n in _COLCON_SKIP])
    completed = subprocess.run([colcon, 'build', '--event-handlers', 'console_direct-'],
                               cwd=workspace, capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stdout[-3000:] + completed.stderr[-3000:]
    return workspace


@pytest.fixture(scope='session')
def ros2_cli():
    """Path of the ``ros2`` command next to this Python (run.py installs it from
    ../shared/ros2-jazzy-tools); skips when that folder is absent, fails when it is present but
    the tools are not installed."""
    ros2 = shutil.which('ros2', path=os.path.dirname(sys.executable))
    if ros2 is None:
        if not os.path.isdir(ROS2_TOOLS):
            pytest.skip('ROS 2 command-line tools not present (%s)' % ROS2_TOOLS)
        pytest.fail('%s exists but ros2 is not installed next to %s: python3 run.py test '
                    'installs it (%s/install.sh VENV)' % (ROS2_TOOLS, sys.executable, ROS2_TOOLS))
    return ros2


@pytest.fixture(scope='session')
def sourced_env(colcon_workspace, ros2_cli):
    """The environment after ``. install/setup.sh`` of the session's colcon workspace, with the
    ``ros2`` tools on PATH, loopback discovery and this run's domain id."""
    script = '. "%s" && env -0' % (colcon_workspace / 'install' / 'setup.sh')
    base = dict(os.environ)
    base['PATH'] = os.path.dirname(ros2_cli) + os.pathsep + base.get('PATH', '')
    out = subprocess.run(['sh', '-c', script], capture_output=True, env=base, check=True,
                         cwd=colcon_workspace, timeout=60).stdout
    env = dict(item.split('=', 1) for item in out.decode().split('\0') if '=' in item)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = os.environ['ROS_DOMAIN_ID']
    env['PYTHONUNBUFFERED'] = '1'
    env.pop('ROS_STATIC_PEERS', None)
    return env


@pytest.fixture
def procs():
    """Background processes (objects with a ``popen``) a test starts; killed if still running."""
    started = []
    yield started
    for proc in started:
        if proc.popen.poll() is None:
            proc.popen.kill()
            proc.popen.wait()


# The modules that run whole scenarios in real time over DDS (several node processes each) run
# one after another on one worker (setup.cfg: -n 2 --dist loadgroup), beside the other tests
SCENARIO_MODULES = ('test_navigation_integration', 'test_tracking_integration',
                    'test_convoy_integration', 'test_formation_integration', 'test_shipped_bags',
                    'test_ros2_cli', 'test_leader_following_integration')


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__.rsplit('.', 1)[-1] in SCENARIO_MODULES:
            item.add_marker(pytest.mark.xdist_group('dds_scenarios'))
