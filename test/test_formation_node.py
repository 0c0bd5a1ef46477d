"""formation_node over real DDS: one slot path per robot namespace (transient-local), an
infeasible formation reported and not published (both policies), a formation path from the
topic, parameter validation, and the one-line error exit."""
import os
import selectors
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from robust_tracker.config import config_path
from robust_tracker.processes import stop_process
from robust_tracker.reference.formation import load_formation, slot_trajectories
from robust_tracker.reference.trajectories import builtin_trajectory

import robust_tracker.nodes.formation_node as fn
from ros_probe import ProbeNode  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FORMATION_PATHS = config_path('formation_trajectories.yaml')
ROBOTS = ('robot_0', 'robot_1', 'robot_2', 'robot_3')
START_TIMEOUT = 20.0    # s, process start + DDS discovery on a loaded machine


# ---------------------------------------------------------------------------------------------
# pure parts
# ---------------------------------------------------------------------------------------------
def test_parameter_file_mirrors_the_code_defaults():
    with open(os.path.join(REPO, 'config', 'formation_node.yaml'), encoding='utf-8') as handle:
        params = yaml.safe_load(handle)['/**']['ros__parameters']
    assert set(params) == set(fn.PARAMETERS)
    for name, value in params.items():
        default = fn.PARAMETERS[name][0]
        assert value == default and type(value) is type(default), name
        assert fn.PARAMETERS[name][1].description, name
    setup = fn.build_setup(params)
    assert setup.namespaces == ROBOTS and setup.reference is None
    assert setup.policy == 'refuse_formation'


@pytest.mark.parametrize('changes, words', [
    ({'on_infeasible': 'clip'}, 'on_infeasible must be one of'),
    ({'robot_namespaces': ['a', 'b']}, 'has 2 entries'),
    ({'robot_namespaces': ['a', 'b', 'a', 'c']}, 'duplicates'),
    ({'robot_namespaces': ['a', 'b', 'c', '9d']}, 'not a ROS namespace'),
    ({'formation': 'pentagon'}, 'unknown formation'),
    ({'trajectory': 'spiral'}, 'unknown trajectory'),
    ({'trajectory_file': '/nonexistent/path.csv'}, 'file not found'),
    ({'robot_file': '/nonexistent/robot.yaml'}, 'file not found'),
    ({'frame_id': ''}, 'frame_id'),
])
def test_build_setup_gives_the_reason(changes, words):
    values = {name: default for name, (default, _) in fn.PARAMETERS.items()}
    values.update(changes)
    with pytest.raises(ValueError) as error:
        fn.build_setup(values)
    assert words in str(error.value)


# ---------------------------------------------------------------------------------------------
# over DDS
# ---------------------------------------------------------------------------------------------
class Log:
    """The child's output, read without blocking."""

    def __init__(self, proc):
        self.proc = proc
        self.text = ''
        self.selector = selectors.DefaultSelector()
        self.selector.register(proc.stdout, selectors.EVENT_READ)

    def wait_for(self, text, timeout):
        """Read until ``text`` appears (True) or ``timeout`` s pass / the child closes (False).
        Raw reads of the pipe: a buffered readline would keep lines the selector cannot see."""
        end = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while text not in self.text and time.monotonic() < end:
            if self.selector.select(timeout=0.1):
                chunk = os.read(fd, 65536)
                if not chunk:
                    break
                self.text += chunk.decode('utf-8', 'replace')
        return text in self.text


@pytest.fixture
def start_node(ros_env):
    started = []

    def _start(*ros_args):
        proc = subprocess.Popen([sys.executable, '-m', 'robust_tracker.nodes.formation_node',
                                 '--ros-args', *ros_args], env=ros_env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT)
        started.append(proc)
        return proc, Log(proc)

    yield _start
    for proc in started:
        stop_process(proc, timeout=5.0)
        proc.stdout.close()


class Robots(ProbeNode):
    """A test node standing in for the four trackers: subscribes /robot_k/path."""

    def __init__(self, context, robots=ROBOTS):
        import rclpy
        from nav_msgs.msg import Path
        super().__init__(context, 'formation_robots')
        self.paths = {robot: [] for robot in robots}
        for robot in robots:
            self.node.create_subscription(Path, '/%s/path' % robot, self.paths[robot].append,
                                          fn.PATH_QOS)
        self.formation_pub = self.node.create_publisher(Path, '/formation/path', fn.PATH_QOS)


@pytest.fixture
def robots(ros_context):
    world = Robots(ros_context)
    yield world
    world.close()


def test_slot_paths_reach_every_robot_namespace(start_node, robots):
    from robust_tracker.nodes.conversions import path_to_trajectory, stamp_to_seconds
    proc, log = start_node('-p', 'trajectory:=circle', '-p', 'trajectories_file:=%s' % FORMATION_PATHS,
                           '-p', 'start_delay:=3.0')
    assert robots.spin_until(lambda: all(robots.paths.values()), START_TIMEOUT), log.text
    expected = slot_trajectories(builtin_trajectory('circle', FORMATION_PATHS),
                                 load_formation('diamond_1m'))
    published = robots.node.get_clock().now().nanoseconds * 1e-9
    starts = []
    for robot in ROBOTS:
        [message] = robots.paths[robot]
        assert message.header.frame_id == 'odom'
        received = path_to_trajectory(message, name=robot)
        assert received.timed and len(received) == len(expected[robot])
        assert np.allclose(received.x, expected[robot].x, atol=1e-9)
        assert np.allclose(received.y, expected[robot].y, atol=1e-9)
        assert np.allclose(received.headings, expected[robot].headings, atol=1e-6)
        starts.append(stamp_to_seconds(message.poses[0].header.stamp))
    assert np.ptp(starts) < 1e-6
    # stamped start_delay after the publication (which lies before this probe's clock reading)
    assert published - 1.0 < starts[0] - 3.0 <= published
    assert log.wait_for('4 slot paths published', 5.0), log.text
    assert proc.poll() is None


def test_infeasible_formation_is_reported_and_not_published(start_node, robots):
    proc, log = start_node('-p', 'trajectory:=sinusoid')      # the package's sinusoid: too tight
    assert log.wait_for('no slot path published', START_TIMEOUT), log.text
    robots.spin_until(lambda: any(robots.paths.values()), 1.5)
    assert not any(robots.paths.values())
    for robot in ('robot_1', 'robot_3'):
        assert 'slot %s infeasible: forward speed' % robot in log.text
    assert 'inner side of a turn of radius 0.46 m' in log.text
    assert 'slot robot_0 infeasible' not in log.text and 'slot robot_2 infeasible' not in log.text
    assert proc.poll() is None


def test_refuse_slot_publishes_the_feasible_slots_only(start_node, robots):
    proc, log = start_node('-p', 'trajectory:=sinusoid', '-p', 'on_infeasible:=refuse_slot',
                           '-p', 'wait_for_robots:=0.0')
    assert robots.spin_until(lambda: robots.paths['robot_0'] and robots.paths['robot_2'], START_TIMEOUT), \
        log.text
    robots.spin_until(lambda: False, 1.0)
    assert not robots.paths['robot_1'] and not robots.paths['robot_3']
    assert log.wait_for('refused: robot_1, robot_3', 5.0), log.text


def test_formation_path_from_the_topic(start_node, robots):
    from nav_msgs.msg import Path
    from robust_tracker.nodes.conversions import path_to_trajectory, trajectory_to_path
    proc, log = start_node()                       # trajectory '' : waits for formation/path
    assert log.wait_for('waiting for a timed path on /formation/path', START_TIMEOUT), log.text
    reference = builtin_trajectory('sinusoid', FORMATION_PATHS)
    start = robots.node.get_clock().now().nanoseconds * 1e-9 + 5.0
    robots.formation_pub.publish(trajectory_to_path(reference, 'odom', start))
    assert robots.spin_until(lambda: all(robots.paths.values()), START_TIMEOUT), log.text
    expected = slot_trajectories(reference, load_formation('diamond_1m'))
    for robot in ROBOTS:
        received = path_to_trajectory(robots.paths[robot][-1], name=robot)
        assert np.allclose(received.t - start, expected[robot].t, atol=1e-6)   # the sender's stamps
        assert np.allclose(received.x, expected[robot].x, atol=1e-9)
    # an untimed path is refused with the reason, nothing new goes out
    untimed = trajectory_to_path(reference, 'odom', 0.0, timed=False)
    robots.formation_pub.publish(untimed)
    assert log.wait_for('formation path refused', 10.0), log.text
    assert 'untimed' in log.text
    robots.spin_until(lambda: False, 0.5)
    assert all(len(robots.paths[robot]) == 1 for robot in ROBOTS)
    # an empty path stops every robot
    empty = Path()
    empty.header.frame_id = 'odom'
    robots.formation_pub.publish(empty)
    assert robots.spin_until(lambda: all(len(p) == 2 for p in robots.paths.values()), 10.0), log.text
    assert all(not robots.paths[robot][-1].poses for robot in ROBOTS)
    assert proc.poll() is None and 'Traceback' not in log.text


def test_parameters_are_validated_at_run_time(start_node, robots):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    proc, log = start_node()
    assert log.wait_for('waiting for a timed path', START_TIMEOUT), log.text
    client = AsyncParameterClient(robots.node, 'formation_node')
    assert client.wait_for_services(timeout_sec=10.0)

    def set_parameter(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        robots.executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done()
        return future.result().results[0]

    result = set_parameter('on_infeasible', 'clip')
    assert not result.successful and 'refuse_formation' in result.reason
    result = set_parameter('robot_namespaces', ['a', 'b'])
    assert not result.successful and 'has 2 entries' in result.reason
    result = set_parameter('start_delay', -1.0)
    assert not result.successful
    # a good change is taken and re-plans: a built-in path now goes out
    result = set_parameter('trajectory', 'circle')
    assert result.successful, result.reason
    result = set_parameter('trajectories_file', FORMATION_PATHS)
    assert result.successful, result.reason
    assert robots.spin_until(lambda: all(robots.paths.values()), START_TIMEOUT), log.text
    assert proc.poll() is None


@pytest.mark.parametrize('args, words', [
    (('-p', 'formation:=pentagon'), 'unknown formation'),
    (('-p', 'trajectory:=spiral'), 'unknown trajectory'),
    (('-p', 'start_delay:=-2.0'), 'start_delay'),
    (('-p', 'robot_namespaces:=[a, b]'), 'has 2 entries'),
])
def test_bad_start_parameters_are_one_line_and_exit_1(ros_env, args, words):
    completed = subprocess.run([sys.executable, '-m', 'robust_tracker.nodes.formation_node',
                                '--ros-args', *args], env=ros_env, capture_output=True, text=True,
                               timeout=30)
    output = completed.stdout + completed.stderr
    assert completed.returncode == 1, output
    lines = [line for line in output.splitlines() if line.strip()]
    assert len(lines) == 1 and 'cannot start' in lines[0] and words in lines[0], output
