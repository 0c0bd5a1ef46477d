"""The Jazzy user's own tools, for real: ``colcon build``, ``. install/setup.sh``, ``ros2 pkg``,
``ros2 run``, ``ros2 launch``, ``ros2 param`` over loopback Fast DDS with this run's domain id.

The tools come from ../shared/ros2-jazzy-tools (run.py installs them into .venv); without that
folder these tests skip (``ros2_cli`` fixture). No ``ros2`` daemon is started: the verbs that
could start one run with ``--no-daemon``. One colcon build per session (``colcon_workspace``).
"""
import math
import os
import re
import signal
import subprocess
import time

import pytest

from robust_tracker.config import config_path
from robust_tracker.control.controller_file import load_controller
from robust_tracker.processes import stop_process_group

from test_tracker_node import commands_within_reach_of_the_base
from ros_probe import ProbeNode  # noqa: E402

from design_compare import assert_same_design

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODES = {'tracking_sim.launch.py': ('pioneer_sim_node', 'tracker_node', 'reference_publisher'),
         'leader_follower_sim.launch.py': ('pioneer_sim_node', 'leader_follower_node',
                                           'tracker_node')}


def console_scripts():
    with open(os.path.join(REPO, 'setup.py')) as handle:
        return sorted(re.findall(r"'(\w+) = robust_tracker\.", handle.read()))


def ros2(env, *args, timeout=60):
    return subprocess.run(['ros2', *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_ros2_pkg_executables_lists_all_eight(sourced_env):
    done = ros2(sourced_env, 'pkg', 'executables', 'robust_tracker')
    assert done.returncode == 0, done.stderr
    listed = sorted(line.split()[1] for line in done.stdout.splitlines()
                    if line.startswith('robust_tracker '))
    assert listed == console_scripts() and len(listed) == 10, done.stdout


def test_ros2_run_design_controller_writes_the_packaged_controller(sourced_env, tmp_path):
    output = tmp_path / 'c.yaml'
    done = ros2(sourced_env, 'run', 'robust_tracker', 'design_controller', '--quiet',
                '--output', str(output), timeout=180)
    assert done.returncode == 0, done.stderr
    with open(config_path('controller.yaml')) as handle:
        assert_same_design(handle.read(), output.read_text())


class Listener(ProbeNode):
    """Test-side node: cmd_vel (Twist or TwistStamped) with receipt times, and leader_distance."""

    def __init__(self, context, stamped):
        from geometry_msgs.msg import Twist, TwistStamped
        from std_msgs.msg import Float64
        super().__init__(context, 'cli_test_%d' % os.getpid())
        self.cmds = []
        self.distances = []

        self.stamps = []    # header stamps [s] of TwistStamped commands: the publisher's times

        def on_cmd(msg):
            twist = msg.twist if stamped else msg
            self.cmds.append((time.monotonic(), twist.linear.x, twist.angular.z))
            if stamped:
                self.stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

        self.node.create_subscription(TwistStamped if stamped else Twist, 'cmd_vel', on_cmd, 50)
        self.node.create_subscription(Float64, 'leader_distance',
                                      lambda m: self.distances.append((time.monotonic(), m.data)), 50)

    def moving(self, since=0.0):
        return any(t > since and abs(v) > 0.02 for t, v, _ in self.cmds)


@pytest.fixture
def launch(sourced_env, ros_context):
    """launch(file, *arguments, stamped=False) -> (process, listener); SIGINT-ed and closed after."""
    started = []

    def _launch(name, *arguments, stamped=False):
        # its own process group, as a shell's foreground job: Ctrl-C reaches all of it
        proc = subprocess.Popen(['ros2', 'launch', 'robust_tracker', name, *arguments],
                                env=sourced_env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        listener = Listener(ros_context, stamped)
        started.append((proc, listener))
        return proc, listener

    yield _launch
    for proc, listener in started:
        stop_process_group(proc, signal.SIGINT, 15.0)
        listener.close()


def interrupt(proc, listener, timeout=15.0):
    """Ctrl-C: SIGINT to the process group of ``ros2 launch``, so every node gets it twice (from
    the terminal and forwarded by launch); returns launch's whole output once it has exited."""
    os.killpg(proc.pid, signal.SIGINT)
    listener.spin_until(lambda: proc.poll() is not None, timeout)
    listener.spin_until(lambda: False, 0.3)
    assert proc.poll() is not None, 'ros2 launch did not exit %g s after SIGINT' % timeout
    return proc.stdout.read()


def assert_clean_exits(text, nodes, code):
    """Every node "finished cleanly" (exit code 0), none died, no traceback; launch exit 0."""
    assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, text[-4000:]
    assert 'process has died' not in text, text[-4000:]
    for node in nodes:
        assert re.search(r'\[%s-\d+\]: process has finished cleanly' % node, text), \
            '%s did not exit cleanly:\n%s' % (node, text[-4000:])
    assert code == 0, text[-4000:]


def until_found(env, *args, patience=90.0):
    """``ros2 ARGS``; without a daemon the verb's own fresh node may not have discovered the
    target yet ("Node not found"): asked again then, until ``patience`` seconds have passed (at a
    load of 7 five quick attempts were not enough)."""
    deadline = time.monotonic() + patience
    while True:
        done = ros2(env, *args, timeout=30)
        if 'Node not found' not in done.stdout + done.stderr or time.monotonic() > deadline:
            return done
        time.sleep(0.5)


def param_set(env, node, name, value):
    """``ros2 param set --no-daemon`` (:func:`until_found`)."""
    return until_found(env, 'param', 'set', '--no-daemon', node, name, value)


def test_launch_tracking_sim_param_set_goal_and_clean_sigint(launch, sourced_env, tmp_path):
    # a timed path: 6 m along +x at 0.25 m/s from the origin (where the simulator starts); 24 s,
    # so that the parameter change below still lands while tracking when `ros2 param set` takes
    # 15 s on a loaded machine (seen at load 7 with a 12 s path: the goal came first)
    csv = tmp_path / 'short.csv'
    csv.write_text('t,x,y\n' + ''.join('%.1f,%.3f,0.0\n' % (0.5 * k, 0.125 * k) for k in range(49)))
    proc, h = launch('tracking_sim.launch.py', 'trajectory_file:=%s' % csv,
                     'use_stamped_cmd_vel:=true', stamped=True)
    assert h.spin_until(h.moving, 40.0), 'not moving\n' + interrupt(proc, h)
    # 10 Hz (T0 of the controller) over 2 s of tracking, from the commands' own stamps
    first = len(h.stamps)
    h.spin_until(lambda: False, 2.0)
    stamps = h.stamps[first:]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate == pytest.approx(1.0 / load_controller().sample_time, rel=0.05), rate

    # a good value that rebuilds the tracker while it tracks: taken, and bumpless (no command
    # change beyond the acceleration limits: the command in force is carried over)
    mark = time.monotonic()
    done = param_set(sourced_env, '/tracker_node', 'feedforward', 'none')
    assert done.returncode == 0 and 'Set parameter successful' in done.stdout, done.stdout + done.stderr
    h.spin_until(lambda: False, 1.0)
    window = [v for t, v, w in h.cmds if mark - 0.5 < t]
    bumpless = commands_within_reach_of_the_base(h.cmds, mark - 0.5, load_controller().sample_time)
    # a bad value is refused with the reason, the running node unchanged
    done = param_set(sourced_env, '/tracker_node', 'odom_timeout', '-1.0')
    said = done.stdout + done.stderr
    assert 'Setting parameter failed' in said and 'out of range' in said, said

    # the short path ends: the robot rests (zero commands)
    def resting():
        recent = h.cmds[-5:]
        return len(recent) == 5 and h.moving() and all(v == 0.0 and w == 0.0 for _, v, w in recent)
    assert h.spin_until(resting, 40.0), 'did not come to rest\n' + interrupt(proc, h)
    text = interrupt(proc, h)
    # (a machine stall that makes the odometry stale stops the robot, rightly: not a bump)
    assert bumpless or 'odometry stale' in text, 'not bumpless: v %s\n%s' % (
        ' '.join('%.3f' % v for v in window), text[-3000:])
    assert 'configuration reloaded' in text and 'goal reached' in text, text[-3000:]
    assert_clean_exits(text, NODES['tracking_sim.launch.py'], proc.returncode)
    last = h.cmds[-1]
    assert last[1] == 0.0 and last[2] == 0.0


def test_launch_leader_follower_sim_distance_and_sigint_while_moving(launch):
    proc, h = launch('leader_follower_sim.launch.py', 'leader_trajectory:=figure_eight',
                     'leader_start_delay:=2.0', 'odom_noise:=true')
    start = time.monotonic()
    assert h.spin_until(lambda: h.distances, 40.0), \
        'no leader_distance 40 s after the launch\n' + interrupt(proc, h)
    first_distance = h.distances[0][0] - start
    assert h.spin_until(lambda: h.moving(h.distances[0][0]), 20.0), \
        'follower not moving\n' + interrupt(proc, h)
    h.spin_until(lambda: False, 1.0)
    assert abs(h.cmds[-1][1]) > 0.02, 'the follower stopped before the interrupt'
    mark = time.monotonic()
    text = interrupt(proc, h)
    assert_clean_exits(text, NODES['leader_follower_sim.launch.py'], proc.returncode)
    last = h.cmds[-1]
    assert last[0] > mark and last[1] == 0.0 and last[2] == 0.0, 'last cmd_vel is not zero'
    assert all(math.isfinite(v) for _, v, _ in h.cmds)
    print('first leader_distance %.1f s after ros2 launch' % first_distance)


def lifecycle(env, *args):
    """``ros2 lifecycle VERB --no-daemon ...`` (:func:`until_found`)."""
    verb, rest = args[0], args[1:]
    return until_found(env, 'lifecycle', verb, '--no-daemon', *rest)


def test_ros2_lifecycle_get_and_set_on_tracker_node(sourced_env, ros_context):
    """``ros2 run`` alone starts tracker_node active (autostart); ``ros2 lifecycle`` deactivates
    it (nothing more on cmd_vel) and activates it again (commands resume)."""
    proc = subprocess.Popen(['ros2', 'run', 'robust_tracker', 'tracker_node', '--ros-args',
                             '-p', 'shutdown_ack_timeout:=0.2'], env=sourced_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    h = Listener(ros_context, stamped=False)
    try:
        # active and waiting for a path: zero commands every T0
        assert h.spin_until(lambda: len(h.cmds) >= 2, 40.0), 'tracker_node did not start'
        done = lifecycle(sourced_env, 'get', '/tracker_node')
        assert done.returncode == 0 and done.stdout.strip() == 'active [3]', done.stdout + done.stderr
        done = lifecycle(sourced_env, 'list', '/tracker_node')
        assert '- deactivate [4]' in done.stdout and '- shutdown [7]' in done.stdout, done.stdout
        done = lifecycle(sourced_env, 'set', '/tracker_node', 'deactivate')
        assert done.returncode == 0 and 'Transitioning successful' in done.stdout, \
            done.stdout + done.stderr
        h.spin_until(lambda: False, 0.3)          # the last commands still on their way
        mark = time.monotonic()
        h.spin_until(lambda: False, 1.5)
        assert not [c for c in h.cmds if c[0] > mark], 'commands while inactive'
        assert h.cmds[-1][1:] == (0.0, 0.0)
        assert lifecycle(sourced_env, 'get', '/tracker_node').stdout.strip() == 'inactive [2]'
        done = lifecycle(sourced_env, 'set', '/tracker_node', 'activate')
        assert done.returncode == 0 and 'Transitioning successful' in done.stdout, \
            done.stdout + done.stderr
        mark = time.monotonic()
        assert h.spin_until(lambda: [c for c in h.cmds if c[0] > mark], 5.0), 'no commands after activate'
        assert lifecycle(sourced_env, 'get', '/tracker_node').stdout.strip() == 'active [3]'
        os.killpg(proc.pid, signal.SIGINT)
        assert h.spin_until(lambda: proc.poll() is not None, 15.0), 'ros2 run did not exit'
        text = proc.stdout.read()
        assert proc.returncode == 0 and 'Traceback' not in text, text[-3000:]
        assert 'deactivate: zero velocity published' in text and 'active: commanding' in text, text
    finally:
        stop_process_group(proc, signal.SIGINT, 15.0)
        h.close()
