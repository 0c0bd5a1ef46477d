"""tracker_node: pure conversions and decisions (no DDS), then the node over real DDS.

The DDS tests start ``python -m robust_tracker.nodes.tracker_node`` as a subprocess (``ros_env``:
loopback discovery, this run's domain) and talk to it from a test-side rclpy node in its own
context. A static odometry pose with a reference running away from it makes the tracker command
a non-zero velocity, so "zero" below always means the node chose to stop.
"""
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from robust_tracker.processes import stop_process  # noqa: E402
from robust_tracker.config import config_path
from robust_tracker.control.controller_file import load_controller
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.nodes.conversions import path_stamps_are_timed, path_to_trajectory, quaternion_from_yaw, seconds_to_stamp, stamp_to_seconds, trajectory_to_path, velocity_command, yaw_from_quaternion
from robust_tracker.nodes.tracker_node import (control_state, cross_track_error, frame_problem,
                                         odometry_stale, path_start_time, same_path,
                                         tracking_errors)
from robust_tracker.reference.trajectories import Trajectory, TrajectoryError, builtin_trajectory
from ros_probe import ProbeNode  # noqa: E402


def make_path(points, stamps=None, frame='odom', yaws=None):
    msg = Path()
    msg.header.frame_id = frame
    for i, (x, y) in enumerate(points):
        pose = PoseStamped()
        pose.header.frame_id = frame
        if stamps is not None:
            pose.header.stamp = seconds_to_stamp(stamps[i])
        pose.pose.position.x = float(x)
        pose.pose.position.y = float(y)
        pose.pose.orientation = quaternion_from_yaw(yaws[i]) if yaws is not None else \
            quaternion_from_yaw(0.0)
        msg.poses.append(pose)
    return msg


# ---------------------------------------------------------------------------------------------
# conversions
# ---------------------------------------------------------------------------------------------
def test_timed_path_uses_stamps_as_times():
    start = 1_700_000_000.25
    t = np.arange(6) * 0.5
    msg = make_path([(0.2 * k, 0.1 * k) for k in range(6)], stamps=start + t)
    trajectory = path_to_trajectory(msg)
    assert trajectory.timed
    np.testing.assert_allclose(trajectory.t - start, t, atol=1e-6)
    np.testing.assert_allclose(trajectory.x, 0.2 * np.arange(6))
    # identity orientations carry no heading: it comes from the geometry (atan2(0.1, 0.2))
    assert trajectory.theta is None
    assert trajectory.headings[2] == pytest.approx(math.atan2(0.1, 0.2))


def test_relative_stamps_from_zero_are_timed():
    assert path_stamps_are_timed([0.0, 0.1, 0.2])
    assert not path_stamps_are_timed([0.0, 0.0, 0.0])
    assert not path_stamps_are_timed([5.0, 5.0, 5.0])   # planners stamp every pose alike


def test_untimed_path_drops_duplicates_and_keeps_orientations():
    yaws = [0.3, 0.3, 0.2, 0.2, 0.1]
    msg = make_path([(0, 0), (0, 0), (1, 0), (1, 0), (2, 0)], yaws=yaws)
    trajectory = path_to_trajectory(msg)
    assert not trajectory.timed
    np.testing.assert_allclose(trajectory.x, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(trajectory.theta, [0.3, 0.2, 0.1])
    # header stamps all equal (non-zero): still untimed
    same = make_path([(0, 0), (1, 0), (2, 1)], stamps=[42.0] * 3)
    assert not path_to_trajectory(same).timed


def test_ignore_stamps_gives_untimed():
    msg = make_path([(0, 0), (1, 0), (1, 0), (2, 0)], stamps=[1.0, 2.0, 3.0, 4.0])
    assert path_to_trajectory(msg).timed
    trajectory = path_to_trajectory(msg, ignore_stamps=True)
    assert not trajectory.timed and len(trajectory) == 3


@pytest.mark.parametrize('stamps', [[1.0, 2.0, 1.5], [1.0, 2.0, 2.0], [0.0, 1.0, 0.0]])
def test_non_increasing_stamps_rejected(stamps):
    with pytest.raises(TrajectoryError, match='strictly increasing'):
        path_to_trajectory(make_path([(0, 0), (1, 0), (2, 0)], stamps=stamps))


@pytest.mark.parametrize('field', ['x', 'y', 'qz', 'qw'])
@pytest.mark.parametrize('bad', [float('nan'), float('inf')])
def test_non_finite_path_rejected(field, bad):
    msg = make_path([(0, 0), (1, 0), (2, 0)])
    pose = msg.poses[1].pose
    if field in ('x', 'y'):
        setattr(pose.position, field, bad)
    else:
        setattr(pose.orientation, field[1], bad)
    with pytest.raises(TrajectoryError, match='NaN/inf'):
        path_to_trajectory(msg)


def test_degenerate_paths_rejected():
    with pytest.raises(TrajectoryError, match='no poses'):
        path_to_trajectory(Path())
    with pytest.raises(TrajectoryError, match='at least 2'):
        path_to_trajectory(make_path([(1, 1)]))
    with pytest.raises(TrajectoryError, match='same point'):
        path_to_trajectory(make_path([(1, 1), (1, 1), (1, 1)]))
    mixed = make_path([(0, 0), (1, 0)])
    mixed.poses[1].header.frame_id = 'map'
    with pytest.raises(TrajectoryError, match="frame 'map'"):
        path_to_trajectory(mixed)


@pytest.mark.parametrize('name', ['abrupt', 'sinusoid', 'figure_eight'])
def test_trajectory_path_round_trip(name):
    trajectory = builtin_trajectory(name)
    start = 1_750_000_000.0
    msg = trajectory_to_path(trajectory, 'odom', start)
    assert msg.header.frame_id == 'odom' and len(msg.poses) == len(trajectory)
    assert stamp_to_seconds(msg.header.stamp) == pytest.approx(start)
    back = path_to_trajectory(msg)
    assert back.timed
    np.testing.assert_allclose(back.t - start, trajectory.t, atol=2e-6)
    np.testing.assert_allclose(back.x, trajectory.x)
    np.testing.assert_allclose(np.cos(back.headings - trajectory.headings), 1.0, atol=1e-9)
    untimed = trajectory_to_path(trajectory, 'odom', Time(sec=5), timed=False)
    assert all(p.header.stamp.sec == 0 and p.header.stamp.nanosec == 0 for p in untimed.poses)
    geometric = path_to_trajectory(untimed)
    assert not geometric.timed
    assert geometric.length == pytest.approx(trajectory.length, rel=1e-9)


def test_velocity_command():
    twist = velocity_command(0.25, -0.5)
    assert (twist.linear.x, twist.angular.z) == (0.25, -0.5)
    stamped = velocity_command(0.1, 0.2, stamped=True, stamp=Time(sec=3), frame_id='base_link')
    assert stamped.header.frame_id == 'base_link' and stamped.header.stamp.sec == 3
    assert stamped.twist.linear.x == 0.1
    for bad in (float('nan'), float('inf')):
        with pytest.raises(ValueError, match='finite'):
            velocity_command(bad, 0.0)


def test_yaw_quaternion_round_trip():
    for yaw in (-3.0, -1.0, 0.0, 0.7, 3.1):
        assert yaw_from_quaternion(quaternion_from_yaw(yaw)) == pytest.approx(yaw)


# ---------------------------------------------------------------------------------------------
# the node's pure decisions
# ---------------------------------------------------------------------------------------------
def line(timed=True, t0=100.0):
    x = np.linspace(0.0, 2.0, 5)
    if timed:
        return Trajectory('line', t0 + 2.0 * x, x, np.zeros(5))
    return Trajectory.from_path('line', x, np.zeros(5))


def test_path_start_time():
    assert path_start_time(line(t0=100.0), now=90.0) == 100.0     # future: waits for it
    assert path_start_time(line(t0=100.0), now=120.0) == 120.0    # past: starts now
    # a rolling replacement whose stamps span now is followed by them; one wholly past is not
    rolling = line(t0=100.0)
    assert rolling.t[-1] > 100.05
    assert path_start_time(rolling, now=100.05, replacing=True) == 100.0
    assert path_start_time(rolling, now=100.05) == 100.05
    assert path_start_time(rolling, now=float(rolling.t[-1]) + 1.0, replacing=True) == float(rolling.t[-1]) + 1.0
    assert path_start_time(rolling, now=90.0, replacing=True) == 100.0
    assert path_start_time(line(timed=False), now=7.0) == 7.0


def test_odometry_staleness():
    assert odometry_stale(10.0, None, 0.5)
    assert not odometry_stale(10.0, 9.6, 0.5)
    assert odometry_stale(10.0, 9.4, 0.5)
    assert odometry_stale(10.0, float('nan'), 0.5)


def test_frame_problem():
    assert frame_problem('odom', 'odom', True) is None
    assert 'differs' in frame_problem('map', 'odom', True)
    assert frame_problem('map', 'odom', False) is None
    assert frame_problem('map', 'map', True, expected='map') is None
    assert 'expected' in frame_problem('map', 'odom', True, expected='map')


def test_control_state_priorities():
    now = 10.0
    assert control_state(False, True, None, 9.9, True, now, 0.5) == 'not_configured'
    assert control_state(True, False, None, 9.9, True, now, 0.5) == 'waiting_for_path'
    assert control_state(True, False, 'stopped', 9.9, True, now, 0.5) == 'stopped'
    assert control_state(True, True, 'goal_reached', 9.9, True, now, 0.5) == 'goal_reached'
    assert control_state(True, True, None, None, True, now, 0.5) == 'waiting_for_odom'
    assert control_state(True, True, None, 9.9, False, now, 0.5) == 'invalid_odom'
    assert control_state(True, True, None, 9.0, True, now, 0.5) == 'stale_odom'
    assert control_state(True, True, None, 9.9, True, now, 0.5) == 'tracking'


def test_tracking_errors_and_cross_track_sign():
    trajectory = line(timed=False)
    left, arc, segment = cross_track_error(trajectory, 1.1, 0.3)
    assert left == pytest.approx(0.3) and arc == pytest.approx(1.1) and segment == 2
    assert cross_track_error(trajectory, 1.1, -0.2)[0] == pytest.approx(-0.2)
    position, cross, heading, _ = tracking_errors(trajectory, (1.0, -0.4, 0.5), (1.3, 0.0, 0.0))
    assert position == pytest.approx(0.5) and cross == pytest.approx(-0.4)
    assert heading == pytest.approx(-0.5)


def test_same_path():
    assert same_path(line(), line())
    assert not same_path(line(), line(t0=101.0))
    assert not same_path(line(), line(timed=False))
    assert not same_path(None, line())


# ---------------------------------------------------------------------------------------------
# over DDS
# ---------------------------------------------------------------------------------------------
SPEED = 0.3          # m/s of the test reference along +x
ODOM_RATE = 0.05     # s between test odometry messages


def finite(values):
    return all(math.isfinite(v) for v in values)


class Harness(ProbeNode):
    """Test-side node: publishes odometry (at ODOM_RATE, a settable pose) and paths, records
    cmd_vel and tracking_error."""

    def __init__(self, context, stamped=False):
        import rclpy
        from geometry_msgs.msg import Twist, TwistStamped, Vector3Stamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        from robust_tracker.nodes.tracker_node import PATH_QOS
        super().__init__(context, 'tracker_test_%d' % os.getpid())
        self.cmds = []      # (receipt time, v, w, message)
        self.errors = []
        self.pose = (0.0, 0.0, 0.0)
        self.odom_frame = 'odom'
        self.odom_on = True
        self.simulate = False
        self.quaternion = None   # (x, y, z, w) published instead of the pose's heading
        self._odometry = Odometry
        self.odom_pub = self.node.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
        self.path_pub = self.node.create_publisher(Path, 'path', PATH_QOS)
        kind = TwistStamped if stamped else Twist

        def on_cmd(msg):
            twist = msg.twist if stamped else msg
            self.cmds.append((time.monotonic(), twist.linear.x, twist.angular.z, msg))

        self.node.create_subscription(kind, 'cmd_vel', on_cmd, 50)
        self.node.create_subscription(Vector3Stamped, 'tracking_error', lambda m: self.errors.append(
            (m.vector.x, m.vector.y, m.vector.z)), 50)
        from diagnostic_msgs.msg import DiagnosticArray
        self.diagnostics = []   # the node's DiagnosticStatus messages
        self.node.create_subscription(DiagnosticArray, 'diagnostics',
                                      lambda m: self.diagnostics.extend(m.status), 50)
        self.node.create_timer(ODOM_RATE, self._publish_odom)

    def _publish_odom(self):
        if not self.odom_on:
            return
        if self.simulate and self.cmds:
            # an ideal unicycle, eq. (1), driven by the last command received
            _, v, w, _ = self.cmds[-1]
            x, y, theta = self.pose
            self.pose = (x + ODOM_RATE * v * math.cos(theta), y + ODOM_RATE * v * math.sin(theta),
                         theta + ODOM_RATE * w)
        msg = self._odometry()
        msg.header.frame_id = self.odom_frame
        msg.header.stamp = self.node.get_clock().now().to_msg()
        x, y, theta = self.pose
        msg.pose.pose.position.x = x
        msg.pose.pose.position.y = y
        if self.quaternion is not None:
            q = msg.pose.pose.orientation
            q.x, q.y, q.z, q.w = self.quaternion
        elif math.isfinite(theta):
            msg.pose.pose.orientation.z = math.sin(0.5 * theta)
            msg.pose.pose.orientation.w = math.cos(0.5 * theta)
        else:
            msg.pose.pose.orientation.z = theta   # a corrupt quaternion
        self.odom_pub.publish(msg)

    def now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def publish_line(self, timed=True, frame='odom', length=30.0):
        """A straight reference along +x from the robot's position, starting now."""
        x = np.arange(0.0, length, 0.25)
        trajectory = Trajectory('line', x / SPEED, x, np.zeros(x.size))
        msg = trajectory_to_path(trajectory, frame, self.now(), timed=timed)
        self.path_pub.publish(msg)
        return msg

    def moving(self, since=0.0):
        """A command received after ``since`` with a clearly non-zero forward speed."""
        return any(t > since and abs(v) > 0.01 for t, v, _, _ in self.cmds)

    def stopped_since(self, since, count=3):
        """The last ``count`` commands, all received after ``since``, are exactly zero."""
        recent = [c for c in self.cmds if c[0] > since]
        return len(recent) >= count and all(v == 0.0 and w == 0.0 for _, v, w, _ in recent[-count:])

    def all_finite(self):
        return finite(v for c in self.cmds for v in c[1:3]) and finite(
            v for e in self.errors for v in e)


def value_of(status, key):
    """The value of ``key`` among a DiagnosticStatus's KeyValues (None if absent)."""
    return next((kv.value for kv in status.values if kv.key == key), None)


@pytest.fixture
def start_tracker(ros_env, ros_context):
    """start_tracker(*ros_args, stamped=False, ready='cmd_vel') -> (process, harness); both
    cleaned up. ``ready``: what shows the node is up and DDS connected: 'cmd_vel' (an active
    node publishes zero commands while it waits) or 'diagnostics' (published in every
    lifecycle state)."""
    started = []

    def _start(*ros_args, stamped=False, ready='cmd_vel'):
        proc = subprocess.Popen(
            [sys.executable, '-m', 'robust_tracker.nodes.tracker_node', '--ros-args',
             '-p', 'shutdown_ack_timeout:=0.2', *ros_args],
            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        harness = Harness(ros_context, stamped=stamped)
        started.append((proc, harness))
        up = (lambda: len(harness.cmds) >= 2) if ready == 'cmd_vel' else \
            (lambda: len(harness.diagnostics) >= 2)
        assert harness.spin_until(up, 20.0), 'tracker did not start'
        return proc, harness

    yield _start
    for proc, harness in started:
        stop_process(proc)
        harness.close()


def output(proc):
    stop_process(proc)
    return proc.stdout.read()


def why(h, proc, what):
    """Failure message: what was expected, the last commands and the node's log."""
    now = time.monotonic()
    recent = ['%+.2fs v=%.3f w=%.3f' % (t - now, v, w) for t, v, w, _ in h.cmds[-8:]]
    return '%s\nlast commands: %s\ntracker log:\n%s' % (what, recent, output(proc))


def commands_within_reach_of_the_base(commands, start, period):
    """True when every (receipt time, v, w) command received after ``start`` lies within
    a_max T0 / (1 - exp(-T0/tau)) of the velocity the base has when it arrives: the base of
    config/pioneer2dx.yaml (sim.simulator: first-order velocity lag tau, acceleration limits)
    driven by all of ``commands``, one ``period`` apart. This is how far the control law itself
    moves a command from the base's velocity ("rate-limited like every other command change");
    a tracker restarted from rest while the base moves breaks it."""
    from robust_tracker.sim.simulator import PioneerSimulator
    limits = load_robot_limits()
    reach = period / (1.0 - math.exp(-period / limits.velocity_time_constant))
    sim = PioneerSimulator(limits)
    for t, v, w in commands:
        base_v, base_w = sim.velocity
        if t > start and not (abs(v - base_v) <= limits.max_linear_acceleration * reach * 1.01 and
                              abs(w - base_w) <= limits.max_angular_acceleration * reach * 1.01):
            return False
        sim.command(v, w)
        sim.step(period)
    return True


def test_tracks_timed_and_untimed_paths(start_tracker):
    proc, h = start_tracker('--params-file', config_path('tracker_node.yaml'))
    assert all(v == 0.0 and w == 0.0 for _, v, w, _ in h.cmds), 'moved before a path arrived'
    h.publish_line(timed=True)
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'no non-zero command for a timed path')
    assert h.spin_until(lambda: len(h.errors) >= 5, 3.0)
    position, cross, heading = h.errors[-1]
    assert position > 0.05 and abs(cross) < 1e-6 and abs(heading) < 1e-6   # reference ahead
    h.spin_for(1.0)
    v_before = h.cmds[-1][1]
    mark = time.monotonic()
    h.publish_line(timed=False)
    assert h.spin_until(lambda: h.moving(mark), 5.0), \
        why(h, proc, 'no non-zero command for an untimed path')
    # a path replacing the one being tracked switches bumplessly: no drop to rest
    h.spin_for(0.5)
    after = [v for t, v, _, _ in h.cmds if t > mark][:4]
    assert len(after) == 4 and v_before > 0.2, (v_before, after)
    assert commands_within_reach_of_the_base([c[:3] for c in h.cmds], mark,
                                             load_controller().sample_time), (v_before, after)
    assert h.all_finite() and proc.poll() is None


def test_closed_loop_reaches_goal_and_stops(start_tracker):
    proc, h = start_tracker()
    h.simulate = True
    h.pose = (0.0, -0.05, 0.3)        # beside the path, turned away from it
    h.publish_line(timed=False, length=0.55)
    goal = (0.5, 0.0)
    assert h.spin_until(lambda: h.stopped_since(0.0, count=5) and h.moving(), 25.0), \
        why(h, proc, 'did not come to rest')
    assert math.hypot(h.pose[0] - goal[0], h.pose[1] - goal[1]) < 0.02, h.pose
    assert h.all_finite()
    assert output(proc).count('goal reached') == 1      # one line, then quiet


def test_stale_odometry_stops_then_resumes(start_tracker):
    proc, h = start_tracker('-p', 'odom_timeout:=0.3')
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    h.odom_on = False
    mark = time.monotonic()
    assert h.spin_until(lambda: h.stopped_since(mark + 0.3), 3.0), \
        why(h, proc, 'no zero on stale odometry')
    h.odom_on = True
    mark = time.monotonic()
    assert h.spin_until(lambda: h.moving(mark), 5.0), \
        why(h, proc, 'did not resume with fresh odometry')
    assert h.all_finite() and proc.poll() is None
    text = output(proc)
    assert text.count('odometry stale') == 1 and text.count('tracking timed path') == 2


def test_nan_odometry_stops_without_nan_command(start_tracker):
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    h.pose = (float('nan'), 0.0, 0.0)
    mark = time.monotonic()
    assert h.spin_until(lambda: h.stopped_since(mark), 3.0), \
        why(h, proc, 'NaN odometry did not stop the robot')
    h.pose = (0.0, 0.0, float('inf'))
    h.spin_for(0.5)
    assert h.stopped_since(mark)
    h.pose = (0.0, 0.0, 0.0)
    mark = time.monotonic()
    assert h.spin_until(lambda: h.moving(mark), 5.0), \
        why(h, proc, 'did not resume with valid odometry')
    assert h.all_finite() and proc.poll() is None


@pytest.mark.parametrize('problem', ['nan', 'wrong_frame', 'bad_stamps', 'empty'])
def test_invalid_path_stops_and_node_survives(start_tracker, problem):
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    if problem == 'wrong_frame':
        h.publish_line(frame='map')
    else:
        msg = h.publish_line()     # a valid one first, then corrupt a copy of it
        if problem == 'nan':
            msg.poses[3].pose.position.y = float('nan')
        elif problem == 'bad_stamps':
            msg.poses[3].header.stamp = msg.poses[1].header.stamp
        else:
            msg.poses = []
        h.spin_for(0.3)
        h.path_pub.publish(msg)
    mark = time.monotonic()
    assert h.spin_until(lambda: h.stopped_since(mark, count=5), 3.0), \
        why(h, proc, 'invalid path not stopped')
    # a valid path afterwards is tracked again: the node is alive and listening
    h.publish_line()
    mark = time.monotonic()
    assert h.spin_until(lambda: h.moving(mark), 5.0), why(h, proc, 'not moving')
    assert h.all_finite() and proc.poll() is None
    text = output(proc)
    assert ('empty path' if problem == 'empty' else 'rejected path') in text
    assert 'Traceback' not in text


def call_set_parameters(h, parameters, timeout=5.0):
    from rcl_interfaces.srv import SetParameters
    client = h.node.create_client(SetParameters, '/tracker_node/set_parameters')
    try:
        assert client.wait_for_service(timeout_sec=timeout)
        future = client.call_async(SetParameters.Request(
            parameters=[p.to_parameter_msg() for p in parameters]))
        assert h.spin_until(future.done, timeout)
        return future.result().results
    finally:
        h.node.destroy_client(client)


def test_bad_parameters_rejected_with_reason(start_tracker, tmp_path):
    from rclpy.parameter import Parameter
    proc, h = start_tracker()
    unstable = tmp_path / 'unstable.yaml'
    text = open(config_path('controller.yaml')).read().replace(
        'A: [-3.19165447e-08', 'A: [3.0')
    unstable.write_text(text)
    cases = [
        (Parameter('odom_timeout', Parameter.Type.DOUBLE, -1.0), 'range'),
        (Parameter('odom_timeout', Parameter.Type.DOUBLE, float('nan')), ''),
        (Parameter('odom_timeout', Parameter.Type.INTEGER, 1), 'type'),
        (Parameter('controller_file', Parameter.Type.STRING, '/nonexistent/k.yaml'), 'not found'),
        (Parameter('controller_file', Parameter.Type.STRING, str(unstable)), 'unstable'),
        (Parameter('robot_file', Parameter.Type.STRING, str(unstable)), 'robot'),
        (Parameter('use_stamped_cmd_vel', Parameter.Type.BOOL, True), 'read-only'),
    ]
    for parameter, word in cases:
        [result] = call_set_parameters(h, [parameter])
        assert not result.successful, parameter.name
        assert result.reason and word in result.reason, result.reason
    [ok] = call_set_parameters(h, [Parameter('odom_timeout', Parameter.Type.DOUBLE, 0.4)])
    assert ok.successful
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'rejected values must leave the node working')
    assert proc.poll() is None


def test_unreadable_controller_fails_configure_until_fixed_stamped(start_tracker):
    """autostart with an unreadable controller: configure fails (one error line), the node stays
    unconfigured (nothing on cmd_vel, ERROR on /diagnostics with the reason) until a parameter
    change supplies a good file; then autostart configures and activates it."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.parameter import Parameter
    proc, h = start_tracker('-p', 'controller_file:=/nonexistent/controller.yaml',
                            '-p', 'use_stamped_cmd_vel:=true', stamped=True, ready='diagnostics')
    h.publish_line()
    h.spin_for(1.5)
    assert not h.cmds, 'an unconfigured node published on cmd_vel'
    status = h.diagnostics[-1]
    assert status.level == DiagnosticStatus.ERROR and value_of(status, 'lifecycle') == 'unconfigured'
    assert value_of(status, 'state') == 'configure_failed'
    assert 'not found' in value_of(status, 'stop reason')
    assert proc.poll() is None
    [result] = call_set_parameters(h, [Parameter('controller_file', Parameter.Type.STRING,
                                                 config_path('controller_lagaware.yaml'))])
    assert result.successful, result.reason
    assert h.spin_until(h.moving, 5.0), \
        why(h, proc, 'a valid controller_file did not bring the node up')
    msg = h.cmds[-1][3]
    assert type(msg).__name__ == 'TwistStamped' and msg.header.frame_id == 'base_link'
    assert msg.header.stamp.sec > 0
    text = output(proc)
    assert text.count('configure failed') == 1 and 'not found' in text, text
    assert 'Traceback' not in text


def test_sigint_publishes_zero_last(start_tracker):
    proc, h = start_tracker()
    h.publish_line()
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    h.spin_for(0.3)
    assert abs(h.cmds[-1][1]) > 0.01   # tracking: the last command is non-zero
    mark = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert h.spin_until(lambda: proc.poll() is not None, 10.0), why(h, proc, 'no exit on SIGINT')
    h.spin_for(0.3)
    assert proc.returncode == 0
    last = h.cmds[-1]
    assert last[0] > mark and last[1] == 0.0 and last[2] == 0.0, 'last command is not zero'
    assert h.all_finite()
    assert 'Traceback' not in proc.stdout.read()


def test_predict_pose_advances_odometry_along_eq1():
    from robust_tracker.nodes.tracker_node import predict_pose
    assert predict_pose((1.0, 2.0, 0.5), 0.3, 0.2, 0.0) == (1.0, 2.0, 0.5)
    x, y, theta = predict_pose((0.0, 0.0, 0.0), 0.5, 0.0, 0.04)
    assert (x, y, theta) == pytest.approx((0.02, 0.0, 0.0))
    x, y, theta = predict_pose((0.0, 0.0, 0.0), 1.0, 1.0, math.pi / 2)   # quarter of r = 1 m circle
    assert (x, y, theta) == pytest.approx((1.0, 1.0, math.pi / 2))


@pytest.mark.parametrize('frame, pose_frames', [('odom', 'same'), ('map_x', 'same'),
                                                ('odom', 'empty'), ('', 'empty')])
def test_path_read_from_cdr_equals_the_message(frame, pose_frames):
    from rclpy.serialization import serialize_message
    from robust_tracker.nodes.conversions import PathArrays
    n = 7
    x = np.linspace(0.0, 3.0, n)
    msg = trajectory_to_path(Trajectory('l', np.arange(n) * 0.5, x, np.sin(x)), frame, 1234.5)
    msg.poses[2].pose.orientation = quaternion_from_yaw(0.4)
    if pose_frames == 'empty':
        for pose in msg.poses:
            pose.header.frame_id = ''
    fast = PathArrays.from_cdr(serialize_message(msg))
    slow = PathArrays.from_message(msg)
    assert fast.frame_id == slow.frame_id == frame
    for field in ('stamps', 'x', 'y', 'q'):
        np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field))


def test_path_from_cdr_refuses_other_frames_too_many_poses_and_garbage():
    from rclpy.serialization import serialize_message
    from robust_tracker.nodes.conversions import PathArrays
    msg = make_path([(0, 0), (1, 0), (2, 0), (3, 0)])
    msg.poses[2].header.frame_id = 'mapp'           # same length as 'odom': a constant stride
    with pytest.raises(TrajectoryError, match="pose 2 is in frame 'mapp'"):
        PathArrays.from_cdr(serialize_message(msg))
    msg.poses[2].header.frame_id = 'map'            # another length: the ordinary way
    assert PathArrays.from_cdr(serialize_message(msg)) is None
    with pytest.raises(TrajectoryError, match='max_path_poses = 3'):
        PathArrays.from_cdr(serialize_message(make_path([(0, 0), (1, 0), (2, 0), (3, 0)])), 3)
    with pytest.raises(TrajectoryError, match='CDR'):
        PathArrays.from_cdr(b'\x00\x01\x00\x00' + b'\xff' * 30)


def test_huge_coordinates_are_refused_when_bounded():
    msg = make_path([(0, 0), (1e300, 0), (2, 0)])
    assert path_to_trajectory(msg).length > 1e299           # unbounded: the caller's choice
    with pytest.raises(TrajectoryError, match='max_path_coordinate = 100000 m'):
        path_to_trajectory(msg, max_coordinate=1e5)


def test_odometry_problem_names_zero_and_non_unit_quaternions():
    from nav_msgs.msg import Odometry
    from robust_tracker.nodes.conversions import odometry_problem
    msg = Odometry()
    assert odometry_problem(msg, 0.01) is None                     # identity (0, 0, 0, 1)
    msg.pose.pose.orientation.w = 0.0
    assert 'norm 0' in odometry_problem(msg, 0.01)
    msg.pose.pose.orientation.w = 0.9
    assert 'norm 0.9' in odometry_problem(msg, 0.01)
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.angular.z = float('nan')
    assert 'twist' in odometry_problem(msg, 0.01)
