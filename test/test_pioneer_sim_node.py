"""Tests of robust_tracker.nodes.pioneer_sim_node: its pure helpers offline, then the node itself as a
subprocess over real DDS (loopback discovery, this run's ROS_DOMAIN_ID from conftest) against a
test-side rclpy node: cmd_vel -> odom consistent with the core simulator run offline, timeout, NaN
commands, covariance and frames, best-effort QoS, the leader and the laser scan (Sect. 6.1), the
leader vanishing, and parameters rejected with a reason."""
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from robust_tracker.nodes import pioneer_sim_node as sim_node
from robust_tracker.sim.laser import load_laser_config, simulate_scan
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator
from robust_tracker.reference.trajectories import builtin_trajectory

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PARAM_FILE = os.path.join(REPO, 'config', 'pioneer_sim_node.yaml')
START_TIMEOUT = 20.0   # s, process start + DDS discovery


# ---------------------------------------------------------------------------------------------
# Pure helpers
# ---------------------------------------------------------------------------------------------
def test_parameter_file_mirrors_the_code_defaults():
    with open(PARAM_FILE, encoding='utf-8') as handle:
        data = yaml.safe_load(handle)
    params = data['/**']['ros__parameters']
    defaults = sim_node.default_parameters()
    # walls, robots, robot_poses, obstacles and localization_offset default to [] which a ROS
    # parameter file cannot express (documented in the file)
    assert set(params) == set(defaults) - {'walls', 'robots', 'robot_poses', 'obstacles',
                                           'localization_offset'}
    for name, value in params.items():
        assert value == defaults[name], name
        assert sim_node.check_parameter(name, value) is None, name


def test_compose_and_relative_pose_are_inverse():
    base = (1.0, -2.0, 2.5)
    offset = (0.7, 0.3, -1.0)
    world = sim_node.compose(base, offset)
    assert sim_node.relative_pose(base, world) == pytest.approx(offset, abs=1e-12)
    assert sim_node.compose((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0)) == pytest.approx(
        (0.0, 1.0, math.pi / 2), abs=1e-12)


def test_trajectory_leader_is_the_rigidly_moved_trajectory():
    traj = builtin_trajectory('abrupt')
    start = (3.0, 1.0, math.pi / 2)
    leader = sim_node.TrajectoryLeader(traj, start, start_delay=2.0)
    # waits at the start pose, at rest
    for t in (0.0, 1.0, 1.999):
        assert leader.state(t) == pytest.approx(start + (0.0, 0.0), abs=1e-9)
    # after the delay: the trajectory rotated by +90 deg and moved to the start
    for tau in (0.5, 7.0, 12.3, 20.0, traj.duration - 0.1):
        x, y, theta, v, w = traj.sample(float(tau))
        lx, ly, lth, lv, lw = leader.state(2.0 + tau)
        dx, dy = x - traj.x[0], y - traj.y[0]
        assert (lx, ly) == pytest.approx((3.0 - dy, 1.0 + dx), abs=1e-9)
        assert math.remainder(lth - theta - math.pi / 2, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        assert (lv, lw) == pytest.approx((v, w), abs=1e-12)
    # stops at the end
    end = leader.state(leader.duration + 5.0)
    assert end[3:] == (0.0, 0.0)
    assert end[:2] == pytest.approx(leader.state(leader.duration + 50.0)[:2])
    with pytest.raises(ValueError, match='leader_start_delay'):
        sim_node.TrajectoryLeader(traj, start, start_delay=-1.0)


def test_follower_scan_sees_the_leader_box_where_it_is():
    config = load_laser_config()
    follower = (0.5, -0.2, 0.3)
    length, width = sim_node.load_leader_footprint()
    centre = sim_node.compose(follower, (config.mount_x + 1.2 + length / 2, 0.0, 0.0))
    box = sim_node.leader_box(centre, length, width)
    ranges = sim_node.follower_scan(follower, config, box)
    middle = config.n_beams // 2                       # beam along the sensor's x axis
    assert ranges[middle] == pytest.approx(1.2, abs=1e-9)  # the leader's rear face
    hits = np.flatnonzero(np.isfinite(ranges))
    # the rear face (width 0.38 m) at 1.2 m subtends 2 atan(0.19 / 1.2) = 18 deg: about 19 beams
    assert 15 <= hits.size <= 21
    assert np.all(np.diff(hits) == 1) and hits[0] < middle < hits[-1]
    assert np.all(np.isinf(sim_node.follower_scan(follower, config, None)))
    wall = sim_node.parse_walls([-5.0, 3.0, 5.0, 3.0])
    with_wall = sim_node.follower_scan((0.0, 0.0, 0.0), config, None, wall)
    left = config.n_beams - 1                          # beam at +90 deg
    assert with_wall[left] == pytest.approx(3.0 - config.mount_y, abs=1e-9)
    noisy = sim_node.follower_scan(follower, config, box, rng=np.random.default_rng(3))
    assert np.std(noisy[hits] - ranges[hits]) == pytest.approx(config.range_noise_std, rel=0.6)


def test_scan_fields_describe_the_beams():
    config = load_laser_config()
    fields = sim_node.scan_fields(config, 10.0)
    assert fields['angle_min'] == pytest.approx(-math.pi / 2)
    assert fields['angle_max'] == pytest.approx(math.pi / 2)
    assert fields['angle_increment'] == pytest.approx(math.radians(1.0))
    n_beams = round((fields['angle_max'] - fields['angle_min']) / fields['angle_increment']) + 1
    assert n_beams == config.n_beams == 181
    assert fields['scan_time'] == pytest.approx(0.1)
    assert fields['time_increment'] == 0.0
    assert (fields['range_min'], fields['range_max']) == (config.range_min, config.range_max)
    with pytest.raises(sim_node.SimParameterError, match='scan rate'):
        sim_node.scan_fields(config, 0.0)


def test_walls_and_covariance_validation(tmp_path):
    assert sim_node.parse_walls([]).shape == (0, 4)
    assert sim_node.parse_walls([0, 1, 2, 3, 4, 5, 6, 7]).tolist() == [[0, 1, 2, 3], [4, 5, 6, 7]]
    with pytest.raises(sim_node.SimParameterError, match='multiple of 4'):
        sim_node.parse_walls([1.0, 2.0, 3.0])
    with pytest.raises(sim_node.SimParameterError, match='finite'):
        sim_node.parse_walls([1.0, 2.0, 3.0, math.nan])
    good = tmp_path / 'walls.yaml'
    good.write_text('walls:\n  - [0.0, 2.0, 4.0, 2.0]\n  - [4.0, 2.0, 4.0, -2.0]\n')
    assert sim_node.load_walls_file(str(good)).shape == (2, 4)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('walls: [[0.0, 2.0, 4.0]]\n')
    with pytest.raises(sim_node.SimParameterError, match='x1, y1, x2, y2'):
        sim_node.load_walls_file(str(bad))
    matrix = sim_node.covariance_matrix([1, 2, 3, 4, 5, 6])
    assert np.array_equal(np.reshape(matrix, (6, 6)), np.diag([1.0, 2, 3, 4, 5, 6]))
    with pytest.raises(sim_node.SimParameterError):
        sim_node.covariance_matrix([1.0, -1.0, 0, 0, 0, 0])


@pytest.mark.parametrize('name, value, fragment', [
    ('odom_rate', 0.0, 'in [0.1, 200]'),
    ('odom_rate', math.nan, 'finite'),
    ('leader_mode', 'bogus', 'one of'),
    ('leader_trajectory', 'spiral', 'one of'),
    ('walls', [1.0, 2.0, 3.0], 'multiple of 4'),
    ('walls', 'x', 'list of numbers'),
    ('pose_covariance_diagonal', [0.1] * 5, '6 finite variances'),
    ('odom_frame_id', ' ', 'must not be empty'),
    ('robot_file', '/nonexistent/robot.yaml', 'no such file'),
    ('seed', -2, 'in [-1,'),
    ('leader_visible', 1, 'true or false'),
    ('robots', ['robot_0', 'robot_0'], 'unique'),
    ('robots', ['robot-1'], 'letters, digits'),
    ('robots', ['leader'], 'leader robot'),
    ('robots', 'robot_0', 'list of namespaces'),
    ('robot_poses', [0.0, 1.0], 'multiple of 3'),
    ('robot_poses', [0.0, math.inf, 0.0], 'finite'),
    ('robot_spacing', 0.0, 'in [0.01, 100]'),
])
def test_check_parameter_gives_a_reason(name, value, fragment):
    reason = sim_node.check_parameter(name, value)
    assert reason is not None and fragment in reason
    assert name in reason


def test_robot_start_poses_are_given_or_a_column():
    names = ['robot_0', 'robot_1']
    assert sim_node.robot_start_poses(names, [1.0, 2.0, 0.5, 0.0, 0.0, 0.0], (9.0, 9.0, 0.0), 1.0) \
        == [(1.0, 2.0, 0.5), (0.0, 0.0, 0.0)]
    column = sim_node.robot_start_poses(names, [], (1.0, 1.0, 0.0), 0.8)
    assert column == [pytest.approx((1.0, 1.0, 0.0)), pytest.approx((0.2, 1.0, 0.0))]
    with pytest.raises(sim_node.SimParameterError, match='1 poses for 2 robots'):
        sim_node.robot_start_poses(names, [0.0, 0.0, 0.0], (0.0, 0.0, 0.0), 1.0)
    assert sim_node.check_parameter('robots', []) is None
    assert sim_node.check_parameter('robots', ['robot_0', 'robot_1']) is None
    assert sim_node.check_parameter('robot_poses', []) is None


def test_catch_up_steps():
    assert sim_node.catch_up_steps(1.0, 1.0349, 0.01, 50) == (0.0, 3)
    assert sim_node.catch_up_steps(1.0, 0.9, 0.01, 50) == (0.0, 0)
    bridge, steps = sim_node.catch_up_steps(0.0, 2.0, 0.01, 50)
    assert steps == 50 and bridge == pytest.approx(1.5)


# ---------------------------------------------------------------------------------------------
# The node over DDS
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def ros():
    """A test-side rclpy node and executor in this process (this run's domain, loopback)."""
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('test_pioneer_sim', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture
def start_sim(ros_env, tmp_path):
    """Start pioneer_sim_node with ``-p`` overrides; every process is stopped at teardown."""
    procs = []

    def _start(*params):
        args = [sys.executable, '-m', 'robust_tracker.nodes.pioneer_sim_node', '--ros-args',
                '--params-file', PARAM_FILE]
        for item in params:
            args += ['-p', item]
        log = open(tmp_path / ('sim%d.log' % len(procs)), 'w+b')
        proc = subprocess.Popen(args, cwd=REPO, env=ros_env, stdout=log, stderr=subprocess.STDOUT)
        proc.log = log
        procs.append(proc)
        return proc

    yield _start
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5.0)
        proc.log.close()


def output_of(proc):
    proc.log.flush()
    proc.log.seek(0)
    return proc.log.read().decode(errors='replace')


def spin_until(executor, predicate, timeout, proc=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            raise AssertionError('pioneer_sim_node exited (%s):\n%s' % (proc.returncode, output_of(proc)))
        executor.spin_once(timeout_sec=0.02)
    return predicate()


def spin_for(executor, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose_of(msg):
    p = msg.pose.pose
    return p.position.x, p.position.y, yaw(p.orientation)


class Collector:
    """Messages of one topic received with the sensor-data QoS, with the receipt order kept."""

    def __init__(self, node, msg_type, topic):
        from rclpy.qos import qos_profile_sensor_data
        self.messages = []
        self.subscription = node.create_subscription(msg_type, topic, self.messages.append,
                                                     qos_profile_sensor_data)


def set_parameters(ros, client, params, timeout=10.0):
    """Set parameters on the simulator through its parameter service; returns the results."""
    from rclpy.parameter import Parameter
    node, executor = ros
    assert client.wait_for_services(timeout_sec=timeout)
    future = client.set_parameters([Parameter(name, value=value) for name, value in params])
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done()
    return future.result().results


def offline_drive(limits, pose, commands, until, dt=0.001):
    """The core simulator run with the same commands (t [s], v, w) on a fine grid.

    Returns the times [s, same clock as the commands] and rows (x, y, theta, V, W)."""
    sim = PioneerSimulator(limits, pose)
    t_first = commands[0][0]
    times, rows = [t_first], [sim.pose + sim.velocity]
    index = 0
    while sim.time < until - t_first:
        while index < len(commands) and commands[index][0] - t_first <= sim.time + 1e-12:
            sim.command(commands[index][1], commands[index][2], sim.time)
            index += 1
        sim.step(dt)
        times.append(t_first + sim.time)
        rows.append(sim.pose + sim.velocity)
    return np.asarray(times), np.asarray(rows)


def test_cmd_vel_drives_odom_like_the_offline_simulator(ros, start_sim):
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    node, executor = ros
    odom = Collector(node, Odometry, 'odom')
    truth = Collector(node, Odometry, 'ground_truth')
    pub = node.create_publisher(Twist, 'cmd_vel', 10)
    proc = start_sim('initial_x:=0.5', 'initial_y:=-0.25', 'initial_theta:=0.0')
    assert spin_until(executor, lambda: odom.messages and pub.get_subscription_count() > 0,
                      START_TIMEOUT, proc), 'no odom from pioneer_sim_node'

    first = odom.messages[-1]
    assert (first.header.frame_id, first.child_frame_id) == ('odom', 'base_link')
    assert pose_of(first) == pytest.approx((0.5, -0.25, 0.0), abs=1e-9)
    cov = np.reshape(first.pose.covariance, (6, 6))
    assert np.array_equal(cov, np.diag([1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-3]))
    assert np.reshape(first.twist.covariance, (6, 6))[0, 0] == 1e-3
    info = node.get_publishers_info_by_topic('/odom')
    from rclpy.qos import ReliabilityPolicy
    assert [i.qos_profile.reliability for i in info] == [ReliabilityPolicy.BEST_EFFORT]

    # zero commands first: the subscription may match the publisher a little later than the
    # publisher sees it, and a lost zero changes nothing for a robot at rest
    for _ in range(10):
        pub.publish(Twist())
        spin_for(executor, 0.05)
    # 0.3 m/s for 2 s at 20 Hz, with NaN/inf commands mixed in (they must change nothing)
    commands = []
    clock = node.get_clock()
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < 2.0:
        msg = Twist()
        if k % 7 == 3:
            msg.linear.x, msg.angular.z = (math.nan, 0.0) if k % 2 else (0.3, math.inf)
        else:
            msg.linear.x = 0.3
            commands.append((clock.now().nanoseconds * 1e-9, 0.3, 0.0))
        pub.publish(msg)
        k += 1
        spin_for(executor, 0.05)
    # then only garbage: the watchdog (command_timeout 0.5 s) must still stop the robot
    bad = Twist()
    bad.linear.x = math.nan
    stop_wait = time.monotonic()
    while time.monotonic() - stop_wait < 3.5:
        pub.publish(bad)
        spin_for(executor, 0.1)
    node.destroy_publisher(pub)

    limits = load_robot_limits()
    t_end = seconds(odom.messages[-1].header.stamp)
    times, expected = offline_drive(limits, (0.5, -0.25, 0.0), commands, t_end)
    checked = 0
    for msg in odom.messages:
        t = seconds(msg.header.stamp)
        x, y, theta = pose_of(msg)
        assert all(math.isfinite(v) for v in (x, y, theta, msg.twist.twist.linear.x))
        if t < times[0] or t > times[-1]:
            continue
        i = int(np.argmin(np.abs(times - t)))
        # 3 cm = 0.1 s at 0.3 m/s (the lag alone shifts x by 0.14 m): DDS latency on a loaded
        # machine and the 10 ms grid delay the commands a little
        assert x == pytest.approx(expected[i, 0], abs=0.03), 'odom at %.3f s' % (t - times[0])
        assert y == pytest.approx(-0.25, abs=1e-9) and theta == pytest.approx(0.0, abs=1e-9)
        assert msg.twist.twist.linear.x == pytest.approx(expected[i, 3], abs=0.04)
        checked += 1
    assert checked > 60
    last = odom.messages[-1]
    travelled = pose_of(last)[0] - 0.5
    # 0.3 m/s held from the first to the last valid command + the 0.5 s timeout: what the lag
    # loses while speeding up it gains back while slowing down (same lag and rate limit)
    held = commands[-1][0] - commands[0][0] + limits.command_timeout
    assert 1.5 < commands[-1][0] - commands[0][0] < 2.5
    assert travelled == pytest.approx(0.3 * held, abs=0.03)
    assert travelled == pytest.approx(expected[-1, 0] - 0.5, abs=0.03)
    assert abs(last.twist.twist.linear.x) < 0.005         # stopped by the timeout
    # without odom_noise the odometry is the ground truth
    stamps = {seconds(m.header.stamp): m for m in odom.messages}
    pairs = [(stamps[seconds(m.header.stamp)], m) for m in truth.messages
             if seconds(m.header.stamp) in stamps]
    assert len(pairs) > 50
    for measured, true in pairs:
        assert pose_of(measured) == pytest.approx(pose_of(true), abs=1e-12)
    assert 'non-finite cmd_vel' in output_of(proc)
    node.destroy_subscription(odom.subscription)
    node.destroy_subscription(truth.subscription)


def test_scan_shows_the_leader_then_loses_it(ros, start_sim):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan
    node, executor = ros
    scans = Collector(node, LaserScan, 'scan')
    leader = Collector(node, Odometry, 'leader/odom')
    truth = Collector(node, Odometry, 'ground_truth')
    follower = (0.2, 0.1, 0.4)
    proc = start_sim('leader_mode:=trajectory', 'leader_trajectory:=abrupt',
                     'leader_initial_x:=1.4', 'leader_initial_y:=0.2', 'scan_noise:=false',
                     'initial_x:=%r' % follower[0], 'initial_y:=%r' % follower[1],
                     'initial_theta:=%r' % follower[2], 'walls:=[-2.0, 2.5, 6.0, 2.5]')
    assert spin_until(executor, lambda: len(scans.messages) >= 15 and len(leader.messages) >= 5,
                      START_TIMEOUT, proc), 'no scan / leader/odom from pioneer_sim_node'

    config = load_laser_config()
    length, width = sim_node.load_leader_footprint()
    wall = sim_node.parse_walls([-2.0, 2.5, 6.0, 2.5])
    lt = np.array([seconds(m.header.stamp) for m in leader.messages])
    lposes = np.array([pose_of(m) for m in leader.messages])
    assert leader.messages[0].child_frame_id == 'leader/base_link'
    assert np.ptp(lposes[:, 0]) > 0.05, 'the leader does not move'
    start_pose = sim_node.compose(follower, (1.4, 0.2, 0.0))
    compared = 0
    for scan in scans.messages:
        assert scan.header.frame_id == 'laser'
        assert len(scan.ranges) == 181
        assert scan.angle_min == pytest.approx(-math.pi / 2, abs=1e-6)
        assert scan.angle_max == pytest.approx(math.pi / 2, abs=1e-6)
        assert scan.angle_increment == pytest.approx(math.radians(1.0), abs=1e-7)
        assert (scan.scan_time, scan.time_increment) == (pytest.approx(0.1), 0.0)
        assert (scan.range_min, scan.range_max) == (pytest.approx(0.1), pytest.approx(8.0))
        t = seconds(scan.header.stamp)
        if not lt[0] <= t <= lt[-1]:
            continue
        # the leader's true pose at the scan's stamp (20 Hz ground truth, <= 0.2 m/s: interpolated)
        lpose = (np.interp(t, lt, lposes[:, 0]), np.interp(t, lt, lposes[:, 1]),
                 np.interp(t, lt, np.unwrap(lposes[:, 2])))
        ranges = np.asarray(scan.ranges, dtype=float)
        expected = simulate_scan(config.sensor_pose(follower), config,
                                 boxes=[(lpose[0], lpose[1], lpose[2], length, width)], segments=wall)
        only_wall = simulate_scan(config.sensor_pose(follower), config, segments=wall)
        on_leader = np.isfinite(expected) & ~(expected == only_wall)   # beams the leader blocks
        assert on_leader.sum() >= 8
        assert np.array_equal(np.isfinite(ranges), np.isfinite(expected))
        assert np.max(np.abs(ranges[on_leader] - expected[on_leader])) < 0.03
        # the cluster's bearing is the leader's true relative bearing (laser frame)
        angles = config.angles()
        sx, sy, sth = config.sensor_pose(follower)
        true_bearing = math.atan2(lpose[1] - sy, lpose[0] - sx) - sth
        assert np.mean(angles[on_leader]) == pytest.approx(true_bearing, abs=math.radians(3.0))
        compared += 1
    assert compared >= 8
    # abrupt's first leg: 2 m straight ahead of the leader's start pose (follower frame + offset)
    for msg in leader.messages:
        along, across, heading = sim_node.relative_pose(start_pose, pose_of(msg))
        assert 0.0 <= along < 2.0 and across == pytest.approx(0.0, abs=1e-9)
        assert heading == pytest.approx(0.0, abs=1e-9)
        assert msg.twist.twist.linear.x == pytest.approx(0.2)
    assert truth.messages and pose_of(truth.messages[-1]) == pytest.approx(follower, abs=1e-9)

    # the leader vanishes: only the wall is left in the scan
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, 'pioneer_sim_node')
    results = set_parameters(ros, client, [('leader_visible', False)])
    assert results[0].successful, results[0].reason
    changed = node.get_clock().now().nanoseconds * 1e-9
    count = len(scans.messages)
    assert spin_until(executor, lambda: len(scans.messages) >= count + 5, 10.0, proc)
    after = [s for s in scans.messages[count:] if seconds(s.header.stamp) > changed + 0.05]
    assert after
    for scan in after:
        ranges = np.asarray(scan.ranges, dtype=float)
        only_wall = simulate_scan(config.sensor_pose(follower), config, segments=wall)
        assert np.array_equal(np.isfinite(ranges), np.isfinite(only_wall))
        assert np.allclose(ranges[np.isfinite(ranges)], only_wall[np.isfinite(only_wall)], atol=1e-4)

    # bad values are rejected with a reason, and nothing changes
    results = set_parameters(ros, client, [('walls', [1.0, 2.0, 3.0])])
    assert not results[0].successful and 'multiple of 4' in results[0].reason
    results = set_parameters(ros, client, [('odom_rate', 0.0)])
    assert not results[0].successful and 'out of range' in results[0].reason
    results = set_parameters(ros, client, [('leader_mode', 'cmd_vel')])
    assert not results[0].successful and 'read-only' in results[0].reason
    count = len(scans.messages)
    assert spin_until(executor, lambda: len(scans.messages) >= count + 2, 10.0, proc)
    assert np.array_equal(np.isfinite(scans.messages[-1].ranges), np.isfinite(only_wall))
    for collector in (scans, leader, truth):
        node.destroy_subscription(collector.subscription)


def test_leader_on_its_own_cmd_vel_and_noisy_odometry(ros, start_sim):
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    node, executor = ros
    leader = Collector(node, Odometry, 'leader/odom')
    odom = Collector(node, Odometry, 'odom')
    truth = Collector(node, Odometry, 'ground_truth')
    leader_pub = node.create_publisher(TwistStamped, 'leader/cmd_vel', 10)
    pub = node.create_publisher(TwistStamped, 'cmd_vel', 10)
    proc = start_sim('leader_mode:=cmd_vel', 'use_stamped_cmd_vel:=true', 'odom_noise:=true',
                     'seed:=7', 'publish_scan:=false')
    assert spin_until(executor, lambda: leader.messages and leader_pub.get_subscription_count() > 0
                      and pub.get_subscription_count() > 0, START_TIMEOUT, proc)
    assert pose_of(leader.messages[-1]) == pytest.approx((1.5, 0.0, 0.0), abs=1e-9)
    start = time.monotonic()
    while time.monotonic() - start < 1.5:
        for publisher, (v, w) in ((leader_pub, (0.2, 0.0)), (pub, (0.4, 0.3))):
            msg = TwistStamped()
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.twist.linear.x, msg.twist.angular.z = v, w
            publisher.publish(msg)
        spin_for(executor, 0.05)
    spin_for(executor, 0.3)
    lx, ly, lth = pose_of(leader.messages[-1])
    assert 0.1 < lx - 1.5 < 0.35 and ly == pytest.approx(0.0, abs=1e-9)   # the leader drove straight
    fx, fy, fth = pose_of(truth.messages[-1])
    assert fx > 0.1 and fth > 0.1                                           # the follower turned left
    ox, oy, oth = pose_of(odom.messages[-1])
    gap = math.hypot(ox - fx, oy - fy)
    assert 1e-6 < gap < 0.05, 'odometry noise: %r' % gap                    # noisy, but close
    for collector in (leader, odom, truth):
        node.destroy_subscription(collector.subscription)
    node.destroy_publisher(leader_pub)
    node.destroy_publisher(pub)


@pytest.mark.parametrize('param, fragment', [
    ('leader_mode:=bogus', 'leader_mode must be one of'),
    ('walls:=[1.0, 2.0, 3.0]', 'multiple of 4'),
    ('sim_rate:=0.0', 'out of range'),
    ('robots:=[robot_0, robot_0]', 'unique'),
])
def test_bad_startup_parameter_exits_with_the_reason(start_sim, param, fragment):
    proc = start_sim(param)
    assert proc.wait(timeout=START_TIMEOUT) == 1
    assert fragment in output_of(proc)


def test_simulated_time_follows_clock(ros, start_sim):
    """With use_sim_time the node waits for /clock, then stamps and integrates in that time."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from builtin_interfaces.msg import Time
    node, executor = ros
    odom = Collector(node, Odometry, 'odom')
    clock_pub = node.create_publisher(Clock, '/clock', 10)
    cmd_pub = node.create_publisher(Twist, 'cmd_vel', 10)
    proc = start_sim('use_sim_time:=true', 'publish_scan:=false')
    assert spin_until(executor, lambda: cmd_pub.get_subscription_count() > 0
                      and clock_pub.get_subscription_count() > 0, START_TIMEOUT, proc)
    spin_for(executor, 0.5)
    assert not odom.messages, 'odom published before /clock started'
    sim_t = 100.0
    drive = Twist()
    drive.linear.x = 0.5
    # 2 s of simulated time, 0.04 s of /clock every 50 ms of wall time
    while sim_t < 102.0:
        clock_pub.publish(Clock(clock=Time(sec=int(sim_t), nanosec=int(round((sim_t % 1) * 1e9)))))
        cmd_pub.publish(drive)
        spin_for(executor, 0.05)
        sim_t += 0.04
    assert odom.messages
    stamps = [seconds(m.header.stamp) for m in odom.messages]
    assert 100.0 <= min(stamps) and max(stamps) <= sim_t
    # 0.5 m/s for under 2 s of simulated time behind the 0.46 s lag (2.5 s of wall time)
    assert 0.3 < pose_of(odom.messages[-1])[0] < 1.0
    for publisher in (clock_pub, cmd_pub):
        node.destroy_publisher(publisher)
    node.destroy_subscription(odom.subscription)


def test_robots_under_their_namespaces_see_each_other(ros, start_sim):
    """robots: [robot_0, robot_1], robot_1 1 m behind robot_0: each has odom, ground_truth, scan
    and cmd_vel under its namespace (no un-namespaced odom); robot_1's laser sees robot_0's rear
    face 1 - 0.22 - 0.16 = 0.62 m ahead; robot_0's cmd_vel moves robot_0 alone, and robot_1's
    scan follows it."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan
    node, executor = ros
    truth = {name: Collector(node, Odometry, '/%s/ground_truth' % name) for name in ('robot_0', 'robot_1')}
    odom = Collector(node, Odometry, '/robot_1/odom')
    scans = Collector(node, LaserScan, '/robot_1/scan')
    plain = Collector(node, Odometry, '/odom')
    pub = node.create_publisher(Twist, '/robot_0/cmd_vel', 10)
    proc = start_sim('robots:=[robot_0, robot_1]', 'robot_poses:=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]',
                     'scan_noise:=false')
    assert spin_until(executor, lambda: all(c.messages for c in truth.values()) and scans.messages
                      and odom.messages and pub.get_subscription_count() > 0, START_TIMEOUT, proc), \
        'no namespaced topics from pioneer_sim_node\n' + output_of(proc)
    first = truth['robot_1'].messages[-1]
    assert (first.header.frame_id, first.child_frame_id) == ('odom', 'robot_1/base_link')
    assert pose_of(first) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert pose_of(truth['robot_0'].messages[-1]) == pytest.approx((1.0, 0.0, 0.0), abs=1e-9)
    scan = scans.messages[-1]
    assert scan.header.frame_id == 'robot_1/laser'
    middle = len(scan.ranges) // 2
    assert scan.ranges[middle] == pytest.approx(1.0 - 0.22 - 0.16, abs=1e-5)
    count = len(scans.messages)
    start = time.monotonic()
    while time.monotonic() - start < 2.0:          # robot_0 drives away at 0.3 m/s
        msg = Twist()
        msg.linear.x = 0.3
        pub.publish(msg)
        spin_for(executor, 0.05)
    # the command times out: robot_0 comes to rest, then its place in robot_1's scan is exact
    def at_rest():
        return abs(truth['robot_0'].messages[-1].twist.twist.linear.x) < 1e-6
    assert spin_until(executor, at_rest, 10.0, proc)
    count = len(scans.messages)
    assert spin_until(executor, lambda: len(scans.messages) > count + 2, 5.0, proc)
    x0 = pose_of(truth['robot_0'].messages[-1])[0]
    assert x0 > 1.4
    assert pose_of(truth['robot_1'].messages[-1]) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert scans.messages[-1].ranges[middle] == pytest.approx(x0 - 0.22 - 0.16, abs=1e-5)
    assert not plain.messages
    node.destroy_publisher(pub)
    for collector in list(truth.values()) + [odom, scans, plain]:
        node.destroy_subscription(collector.subscription)
