"""Fault injection into the nodes over real DDS (issue 12's campaign, the nodes' side).

Each test feeds one defect of the campaign to a node started as its own process (``ros_env``:
loopback discovery, this run's domain) and checks the fixed behaviour: what reaches ``cmd_vel``,
the one log line, the exit code and how fast a signal ends the process (1 s deadline).
"""
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from robust_tracker.config import config_path
from robust_tracker.control.controller_file import load_controller
from robust_tracker.nodes.conversions import trajectory_to_path
from robust_tracker.processes import stop_process
from robust_tracker.reference.trajectories import Trajectory

from test_tracker_node import (SPEED, call_set_parameters, commands_within_reach_of_the_base,  # noqa: F401
                               output, start_tracker, value_of, why)

DEADLINE = 1.0      # s, a signal ends every process within this (issue 12)
T0 = load_controller().sample_time


def large_path_bytes(poses, speed=SPEED):
    """The serialized nav_msgs/Path of a timed 30 m line of ``poses`` poses along +y from the
    origin, starting now (so it is shifted to start when the tracker takes it). Built before the
    test's node runs: building 100,000 poses in Python takes longer than odom_timeout."""
    from rclpy.serialization import serialize_message
    y = np.linspace(0.0, 30.0, poses)
    trajectory = Trajectory('large', y / speed, np.zeros(poses), y)
    return serialize_message(trajectory_to_path(trajectory, 'odom', time.time()))


def rest_and_zero_last(h, mark):
    """The last command received is an exact zero, received after ``mark``."""
    return bool(h.cmds) and h.cmds[-1][0] > mark and h.cmds[-1][1:3] == (0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# item 1: nothing non-finite or absurd reaches cmd_vel
# ---------------------------------------------------------------------------------------------
def test_path_with_huge_coordinates_is_refused_with_zero(start_tracker):
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    msg = h.publish_line()
    msg.poses[5].pose.position.x = 1e300
    mark = time.monotonic()
    h.path_pub.publish(msg)
    assert h.spin_until(lambda: h.stopped_since(mark, count=5), 3.0), \
        why(h, proc, 'a 1e300 coordinate was not refused')
    speeds = [abs(v) for t, v, _, _ in h.cmds if t > mark]
    assert max(speeds) < 0.5 and h.all_finite()
    text = output(proc)
    assert 'max_path_coordinate' in text and 'Traceback' not in text


def test_controller_with_nan_heading_refused_and_running_controller_kept(start_tracker, tmp_path):
    from rclpy.parameter import Parameter
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    bad = tmp_path / 'nan_heading.yaml'
    bad.write_text(re.sub(r'operating_point_heading: .*', 'operating_point_heading: .nan',
                          open(config_path('controller.yaml')).read()))
    [result] = call_set_parameters(h, [Parameter('controller_file', Parameter.Type.STRING, str(bad))])
    assert not result.successful and 'heading' in result.reason, result.reason
    mark = time.monotonic()
    h.spin_for(1.0)
    after = [(v, w) for t, v, w, _ in h.cmds if t > mark]
    limits_hit = [c for c in after if abs(c[0]) >= 0.99 or abs(c[1]) >= 2.6]
    assert h.moving(mark) and not limits_hit and h.all_finite(), after
    assert proc.poll() is None


def _feedthrough_file(tmp_path):
    """The default controller file (tracker.yaml's) with one feed-through gain 1e6 and every
    other field valid: issue 25's file (A is stable; the loop with the robot is not)."""
    import yaml
    from robust_tracker.control.hinf import load_tracker_settings, resolve_controller_file
    shipped = resolve_controller_file(load_tracker_settings())
    with open(shipped) as handle:
        data = yaml.safe_load(handle)
    data['/**']['ros__parameters']['controller']['D'][0] = 1e6
    bad = tmp_path / 'feedthrough.yaml'
    bad.write_text(yaml.safe_dump(data))
    return bad, shipped


def test_controller_whose_loop_is_unstable_is_refused_at_configure_and_at_run_time(
        start_tracker, tmp_path):
    """Issue 25, item 1: configure with the file fails (one line, nothing on cmd_vel); at run
    time ``controller_file`` is refused (successful=False, the reason) and the running
    controller goes on, its speed never flipping sign."""
    from rclpy.parameter import Parameter
    bad, good = _feedthrough_file(tmp_path)
    proc, h = start_tracker('-p', 'controller_file:=%s' % bad, ready='diagnostics')
    h.simulate = True
    h.publish_line()
    h.spin_for(1.0)
    assert not h.cmds, why(h, proc, 'an unconfigured node published on cmd_vel')
    assert value_of(h.diagnostics[-1], 'state') == 'configure_failed'
    assert 'unstable' in value_of(h.diagnostics[-1], 'stop reason')
    [result] = call_set_parameters(h, [Parameter('controller_file', Parameter.Type.STRING, good)])
    assert result.successful, result.reason
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'the good file did not bring the node up')
    h.spin_for(1.0)
    [result] = call_set_parameters(h, [Parameter('controller_file', Parameter.Type.STRING,
                                                 str(bad))])
    assert not result.successful
    assert 'unstable' in result.reason and '\n' not in result.reason, result.reason
    mark = time.monotonic()
    h.spin_for(2.0)
    speeds = [v for t, v, _, _ in h.cmds if t > mark]
    assert len(speeds) > 10 and min(speeds) > 0.05, why(h, proc, 'the running controller '
                                                        'was not kept: %s' % speeds)
    text = output(proc)
    failed = [line for line in text.splitlines() if 'configure failed' in line]
    assert len(failed) == 1 and 'unstable' in failed[0] and 'Traceback' not in text, text


# ---------------------------------------------------------------------------------------------
# item 6: a zero quaternion in odometry
# ---------------------------------------------------------------------------------------------
def test_zero_quaternion_odometry_is_refused_with_zero_and_a_log_line(start_tracker):
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    h.quaternion = (0.0, 0.0, 0.0, 0.0)      # a driver that never fills the orientation
    mark = time.monotonic()
    assert h.spin_until(lambda: h.stopped_since(mark, count=5), 3.0), \
        why(h, proc, 'zero-quaternion odometry did not stop the robot')
    h.spin_for(0.5)
    assert all((v, w) == (0.0, 0.0) for t, v, w, _ in h.cmds if t > mark + 0.15)
    # the state is on /diagnostics, with the reason (at least WARN: the state's level; the age
    # of the last valid odometry may have made it ERROR meanwhile)
    from diagnostic_msgs.msg import DiagnosticStatus
    status = h.diagnostics[-1]
    assert value_of(status, 'state') == 'invalid_odom' and status.message.startswith('invalid_odom')
    assert status.level in (DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
    assert 'norm 0' in value_of(status, 'stop reason')
    h.quaternion = (0.0, 0.0, 0.0, 1.0)
    mark = time.monotonic()
    assert h.spin_until(lambda: h.moving(mark), 5.0), why(h, proc, 'did not resume')
    text = output(proc)
    assert text.count('quaternion') == 1 and 'norm 0' in text, text


# ---------------------------------------------------------------------------------------------
# items 2 and 7: large paths neither starve the loop nor hang the shutdown
# ---------------------------------------------------------------------------------------------
def test_100000_pose_path_never_costs_the_loop_more_than_one_period(start_tracker):
    data = large_path_bytes(100000)
    proc, h = start_tracker('-p', 'use_stamped_cmd_vel:=true', stamped=True)
    h.publish_line()                     # along +x: the robot drives straight on
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    first = len(h.cmds)
    for _ in range(2):                   # the second one is the identical republish
        mark = time.monotonic()
        h.path_pub.publish(data)
        h.spin_for(2.0)
    stamps = [c[3].header.stamp.sec + 1e-9 * c[3].header.stamp.nanosec for c in h.cmds[first:]]
    gaps = np.diff(stamps)
    # one missed period is a gap of 2 T0; allow the timer's scheduling jitter above that
    assert gaps.max() < 2.0 * T0 + 0.03, why(h, proc, 'the loop missed %.2f s' % gaps.max())
    # the large path (along +y) was taken: the robot turns towards it
    assert any(abs(w) > 0.1 for t, _, w, _ in h.cmds if t > mark), why(h, proc, 'not taken')
    assert h.all_finite() and proc.poll() is None
    print('100,000-pose path: largest gap between commands %.3f s (T0 = %.2f s)' % (gaps.max(), T0))


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_during_a_large_path_take_ends_within_the_deadline(start_tracker, sig):
    data = large_path_bytes(20000)
    proc, h = start_tracker('-p', 'shutdown_ack_timeout:=0.5')
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    h.path_pub.publish(data)
    h.spin_for(0.01)
    mark = time.monotonic()
    proc.send_signal(sig)
    h.spin_until(lambda: proc.poll() is not None, 5.0)
    took = time.monotonic() - mark
    h.spin_for(0.3)
    assert proc.returncode == 0 and took < DEADLINE, (proc.returncode, took)
    assert rest_and_zero_last(h, mark), 'the last command is not a zero sent after the signal'
    assert 'Traceback' not in proc.stdout.read()
    print('%s during a 20,000-pose path: exit code 0 after %.2f s, last command zero'
          % (signal.Signals(sig).name, took))


# ---------------------------------------------------------------------------------------------
# item 8: parameter changes while tracking are bumpless
# ---------------------------------------------------------------------------------------------
def test_parameter_change_while_tracking_is_bumpless(start_tracker):
    from rclpy.parameter import Parameter
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    h.spin_for(1.5)
    mark = time.monotonic()
    [result] = call_set_parameters(h, [Parameter('feedforward', Parameter.Type.STRING, 'lag')])
    assert result.successful, result.reason
    h.spin_for(1.0)
    text = output(proc)
    assert 'configuration reloaded' in text
    # (a machine stall that makes the odometry stale stops the robot, rightly: not a bump)
    assert 'odometry stale' in text or commands_within_reach_of_the_base(
        [c[:3] for c in h.cmds], mark - 0.5, T0), [c[1] for c in h.cmds if c[0] > mark - 0.5]


# ---------------------------------------------------------------------------------------------
# item 11: a stopped /clock, and a signal during the imports
# ---------------------------------------------------------------------------------------------
def test_stopped_clock_under_sim_time_warns_and_stops(start_tracker, ros_context):
    from rosgraph_msgs.msg import Clock
    clock_pub = None
    state = {'t': 1000.0, 'run': True}

    def tick():
        if state['run']:
            state['t'] += 0.01
            msg = Clock()
            msg.clock.sec = int(state['t'])
            msg.clock.nanosec = int((state['t'] % 1.0) * 1e9)
            clock_pub.publish(msg)

    import rclpy
    node = rclpy.create_node('clock_%d' % os.getpid(), context=ros_context)
    clock_pub = node.create_publisher(Clock, '/clock', 10)
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        def spin(seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                tick()
                executor.spin_once(timeout_sec=0.0)
                time.sleep(0.01)
        spin(0.5)
        proc = subprocess.Popen(
            [sys.executable, '-m', 'robust_tracker.nodes.tracker_node', '--ros-args',
             '-p', 'use_sim_time:=true', '-p', 'shutdown_ack_timeout:=0.2'],
            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        spin(4.0)
        state['run'] = False
        spin(3.0)
        assert proc.poll() is None
        stop_process(proc, signal.SIGINT)
        text = proc.stdout.read()
        assert '/clock has not advanced' in text and proc.returncode == 0, text
        assert text.count('/clock has not advanced') <= 2, text     # throttled
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()


def _loaded(pid, library):
    """True once the process maps a shared object whose path holds ``library``."""
    try:
        with open('/proc/%d/maps' % pid) as handle:
            return library in handle.read()
    except OSError:
        return False


@pytest.mark.parametrize('module', ['tracker_node', 'pioneer_sim_node', 'reference_publisher',
                                    'leader_follower_node'])
def test_sigint_at_any_moment_of_start_up_exits_0_without_traceback(ros_env, module):
    """SIGINT during the node module's imports (numpy's, then rclpy's extension just mapped),
    while the node starts, and once it runs. (The interpreter's own start-up, before any of the
    package's code runs, is Python's: a signal there cannot be handled by a program.)"""
    for moment in ('numpy', 'rclpy', 0.8, 1.6):
        proc = subprocess.Popen([sys.executable, '-m', 'robust_tracker.nodes.' + module],
                                env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        try:
            if isinstance(moment, str):
                end = time.monotonic() + 20.0
                while not _loaded(proc.pid, moment) and time.monotonic() < end:
                    time.sleep(0.001)
                assert _loaded(proc.pid, moment), moment
            else:
                time.sleep(moment)
            mark = time.monotonic()
            proc.send_signal(signal.SIGINT)
            proc.wait(10.0)
        finally:
            stop_process(proc, signal.SIGKILL)
        took = time.monotonic() - mark
        text = proc.stdout.read()
        assert proc.returncode == 0 and 'Traceback' not in text, (moment, proc.returncode, text)
        assert took < DEADLINE, (moment, took)
