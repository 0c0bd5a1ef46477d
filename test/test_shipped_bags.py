"""The bags shipped in bags/: they open, hold what bags/README.md says, replay into the nodes and
report the metrics the evaluator computes.

ROS processes run as subprocesses with ``ros_env`` (loopback discovery, this run's domain); the
test observes the graph from an rclpy node in its own context.
"""
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from robust_tracker.bags import storage as bag_io
from robust_tracker.reference.trajectories import builtin_trajectory
from ros_probe import ProbeNode  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BAGS = os.path.join(REPO, 'bags')
README = os.path.join(BAGS, 'README.md')

# "At rest on the goal": the tracker declares the goal only within tracker.yaml goal_tolerance
# (5 mm) with the robot and its command slower than goal_speed (0.01 m/s); behind the base's
# 0.46 s velocity lag that speed coasts at most 0.01 * 0.46 = 4.6 mm further. 5 + 4.6 mm < 10 mm;
# twice that leaves room for the odometry sample taken a DDS hop later (at < 0.01 m/s, < 1 mm).
AT_GOAL_M = 0.02
# Evaluator and bag report must agree on RMS position error within this fraction (the brief).
RMS_AGREEMENT = 0.20


def readme_bags():
    """``{bag name: set of topics}`` from the one line per bag in bags/README.md:
    ``- **NAME/** ... topics `/a`, `/b` ...; recorded by `command`.``"""
    bags = {}
    with open(README) as handle:
        for line in handle:
            match = re.match(r'^- \*\*([\w-]+)/\*\*(.*)$', line.strip())
            if not match:
                continue
            holds = re.split(r'recorded by', match.group(2), flags=re.IGNORECASE)[0]
            topics = holds.split('topics', 1)[1] if 'topics' in holds else ''
            bags[match.group(1)] = set(re.findall(r'`(/[\w/]+)`', topics))
    return bags


def shipped_bags():
    return sorted(name for name in os.listdir(BAGS)
                  if os.path.isfile(os.path.join(BAGS, name, 'metadata.yaml')))


def test_readme_lists_exactly_the_shipped_bags():
    listed = readme_bags()
    assert listed, 'bags/README.md lists no bag'
    assert sorted(listed) == shipped_bags()
    for name, topics in listed.items():
        assert topics, 'bags/README.md names no topics for %s' % name


@pytest.mark.parametrize('name', shipped_bags())
def test_bag_opens_and_holds_the_documented_topics(name):
    path = os.path.join(BAGS, name)
    with bag_io.open_bag(path) as reader:
        assert reader.storage == 'mcap'
        assert reader.version == 9
        topics = reader.topics
        assert set(topics) == readme_bags()[name]
        for info in topics.values():
            assert info.count > 0, '%s: no messages on %s' % (name, info.name)
            assert info.decodable, '%s: %s has an unknown type' % (name, info.name)
        reader.verify()   # every message can be read back
        size = sum(os.path.getsize(os.path.join(path, f)) for f in os.listdir(path))
        assert size < 4 * 1024 * 1024, '%s is %d bytes: shipped bags must stay small' % (name, size)


# ---------------------------------------------------------------------------------------------
# replay into the nodes
# ---------------------------------------------------------------------------------------------
@pytest.fixture
def ros_context():
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


class Children:
    """Subprocesses of one test, stopped in reverse order (SIGINT, then SIGTERM/SIGKILL)."""

    def __init__(self, env, tmp_path):
        self.env, self.tmp_path, self.procs = env, tmp_path, []

    def start(self, name, module, *args):
        out = open(os.path.join(self.tmp_path, name + '.log'), 'w+')
        proc = subprocess.Popen([sys.executable, '-m', module, *args], cwd=REPO, env=self.env,
                                stdout=out, stderr=subprocess.STDOUT, text=True)
        self.procs.append((name, proc, out))
        return proc

    def output(self, name):
        for candidate, _, out in self.procs:
            if candidate == name:
                out.flush()
                out.seek(0)
                return out.read()
        return ''

    def stop_all(self):
        for _, proc, out in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=5)
            out.close()


@pytest.fixture
def children(ros_env, tmp_path):
    started = Children(ros_env, str(tmp_path))
    yield started
    started.stop_all()


class Observer(ProbeNode):
    """Test-side node recording odom, tracking_error and cmd_vel as they arrive."""

    def __init__(self, context):
        import rclpy
        from geometry_msgs.msg import Twist, Vector3Stamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        super().__init__(context, 'shipped_bags_test_%d' % os.getpid())
        self.odom, self.errors, self.cmds = [], [], []
        self.node.create_subscription(Odometry, 'odom', lambda m: self.odom.append(
            (m.pose.pose.position.x, m.pose.pose.position.y)), qos_profile_sensor_data)
        self.node.create_subscription(Vector3Stamped, 'tracking_error', lambda m: self.errors.append(
            (m.vector.x, m.vector.y)), 50)
        self.node.create_subscription(Twist, 'cmd_vel', lambda m: self.cmds.append(
            (m.linear.x, m.angular.z)), 50)


@pytest.fixture
def observer(ros_context):
    node = Observer(ros_context)
    yield node
    node.close()


def ros_args(**params):
    args = ['--ros-args']
    for key, value in params.items():
        args += ['-p', '%s:=%s' % (key, str(value).lower() if isinstance(value, bool) else value)]
    return args


def test_replayed_reference_path_closes_the_loop(children, observer):
    """bag_play of the shipped Fig. 12 sinusoid into tracker_node + pioneer_sim_node (started
    at the trajectory's start pose) drives the robot along it to its final point."""
    name = 'sinusoid'
    trajectory = builtin_trajectory(name)
    goal = np.array(trajectory.final_pose()[:2])
    children.start('pioneer_sim_node', 'robust_tracker.nodes.pioneer_sim_node',
                   *ros_args(start_at_trajectory=name, publish_scan=False, seed=1))
    children.start('tracker_node', 'robust_tracker.nodes.tracker_node',
                   *ros_args(shutdown_ack_timeout=0.2))
    # odometry flowing and the tracker idling with zero commands: the graph is connected
    assert observer.spin_until(lambda: len(observer.odom) >= 5 and len(observer.cmds) >= 3, 30.0), \
        'simulator or tracker did not start'
    start = np.array(observer.odom[-1])
    assert np.hypot(*(start - trajectory.initial_pose()[:2])) < 1e-6
    assert all(v == 0.0 and w == 0.0 for v, w in observer.cmds), 'moved without a path'
    player = children.start('bag_play', 'robust_tracker.bags.play',
                            os.path.join(BAGS, 'reference_' + name), '--wait-for-subscribers', '10')

    def at_goal():
        if not observer.odom or not observer.cmds:
            return False
        here = np.array(observer.odom[-1])
        return (np.hypot(*(here - goal)) < AT_GOAL_M and observer.cmds[-1] == (0.0, 0.0)
                and 'goal reached' in children.output('tracker_node'))

    # reference duration + the tracker's goal_timeout (10 s) + start-up and DDS slack
    timeout = trajectory.duration + 10.0 + 15.0
    reached = observer.spin_until(at_goal, timeout)
    tracker_log = children.output('tracker_node')
    assert player.wait(timeout=10) == 0, children.output('bag_play')
    assert 'tracking timed path' in tracker_log, tracker_log
    assert reached, 'not at the goal %s within %.0f s: robot at %s\n%s' % (
        goal, timeout, observer.odom[-1] if observer.odom else None, tracker_log)
    # it got there along the path, not by a shortcut: x swept the whole sinusoid
    xs = np.array([p[0] for p in observer.odom])
    assert xs.min() < trajectory.x.min() and xs.max() > trajectory.x.max() - AT_GOAL_M
    # the tracker's own error at the end is the same small distance
    assert observer.errors and observer.errors[-1][0] < AT_GOAL_M


# ---------------------------------------------------------------------------------------------
# bag_report against the evaluator
# ---------------------------------------------------------------------------------------------
def _python(module, *args, timeout=120):
    return subprocess.run([sys.executable, '-m', module, *args], cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)


def _png_ok(path):
    with open(path, 'rb') as handle:
        return handle.read(8) == b'\x89PNG\r\n\x1a\n' and os.path.getsize(path) > 5000


def test_report_of_closed_loop_bag_agrees_with_the_evaluator(tmp_path):
    bag = os.path.join(BAGS, 'closed_loop_abrupt')
    text = _python('robust_tracker.bags.report', bag, '--output', str(tmp_path / 'text'))
    assert text.returncode == 0, text.stderr
    assert re.search(r'^rms_position_error_m\s+\d', text.stdout, re.MULTILINE), text.stdout
    result = _python('robust_tracker.bags.report', bag, '--json', '--output', str(tmp_path / 'r'))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    names = sorted(os.path.basename(p) for p in report['figures'])
    assert names == ['error.png', 'xy_plane.png', 'xy_time.png']
    for path in report['figures']:
        assert os.path.dirname(path) == str(tmp_path / 'r') and _png_ok(path), path
    assert report['timed'] and report['goal_reached']
    assert report['tracking_error_topic'] == '/tracking_error'

    result = _python('robust_tracker.evaluate', '--controller', 'hinf', '--trajectory', 'abrupt',
                     '--json')
    assert result.returncode == 0, result.stderr
    evaluator = json.loads(result.stdout)
    ours, theirs = report['rms_position_error_m'], evaluator['rms_position_error_m']
    # The bag holds the tracker as it was when recorded: after a change of the tracker's
    # defaults (config/tracker.yaml, the controller) re-record it, see bags/README.md.
    assert abs(ours - theirs) <= RMS_AGREEMENT * theirs, (
        'bag RMS %.4f m vs evaluator %.4f m (re-record a stale bag with '
        '.venv/bin/python bags/record_bags.py closed_loop_abrupt)' % (ours, theirs))
    # the run ends where the evaluator's does: on the goal (metrics goal radius 0.05 m)
    assert report['final_position_error_m'] < report['goal_tolerance_m']


# ---------------------------------------------------------------------------------------------
# leader following: replaying scan + odom reproduces the follower's references
# ---------------------------------------------------------------------------------------------
LEADER_BAG = os.path.join(BAGS, 'leader_following')


def _references(messages):
    """``{header stamp [ns]: (N, 2) poses}`` of the non-empty nav_msgs/Path messages."""
    out = {}
    for msg in messages:
        if msg.poses:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            out[stamp] = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses])
    return out


@pytest.mark.skipif(not os.path.isdir(LEADER_BAG), reason='no leader-following bag shipped')
def test_replayed_scans_reproduce_the_leader_reference(children, ros_context):
    import rclpy
    from nav_msgs.msg import Path
    from rclpy.executors import SingleThreadedExecutor
    from robust_tracker.nodes.leader_follower_node import PATH_QOS
    with bag_io.open_bag(LEADER_BAG) as reader:
        recorded = _references(reader.deserialize('nav_msgs/msg/Path', raw) for _, _, raw in
                               reader.messages(['/leader_reference']))
        duration = reader.duration_s
    assert len(recorded) > 50

    node = rclpy.create_node('shipped_bags_leader_%d' % os.getpid(), context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    received = []
    node.create_subscription(Path, 'leader_reference', received.append, PATH_QOS)
    try:
        children.start('leader_follower_node', 'robust_tracker.nodes.leader_follower_node',
                       '--ros-args', '--params-file',
                       os.path.join(REPO, 'config', 'leader_follower_node.yaml'))
        player = children.start('bag_play', 'robust_tracker.bags.play', LEADER_BAG,
                                '--topics', 'scan', 'odom', '--wait-for-subscribers', '15')
        end = time.monotonic() + duration + 30.0
        while player.poll() is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert player.poll() == 0, children.output('bag_play')
        settle = time.monotonic() + 1.0
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
    replayed = _references(received)
    # Every scan of the bag must give a reference again (matched by header stamp = scan stamp);
    # a few may be lost either way (best-effort scans, start-up before discovery).
    common = sorted(set(recorded) & set(replayed))
    assert len(common) >= 0.9 * len(recorded), (len(recorded), len(replayed), len(common))
    # The reference point (pose 0: what the tracker follows at n) must agree within the effect
    # of the jitter that survives identical inputs: the node takes the follower pose at the scan
    # stamp from buffered odometry, and scan and odom of the same simulator instant reach it in
    # either order, so a scan may be paired with the pose one odometry period T earlier. That
    # moves the measured leader by at most d = v T + |w| T r (follower speed v, turn rate w,
    # leader range r, all maxima from the bag). The constant-velocity Kalman filter passes a
    # measurement perturbation bounded by d to its position estimate with at most the l1 norm
    # of its steady-state impulse response (about 1.29 for config/leader_follower.yaml), and the
    # breadcrumbs are such estimates; crumbs laid at another phase along a curve of radius R add
    # at most the chord's sagitta s^2 / (8 R) (s = crumb_spacing). Later poses extrapolate the
    # estimated speed over the 2 s horizon and amplify the same jitter, so only pose 0 is held
    # to the bound.
    bound = _pose_jitter_bound(LEADER_BAG)
    deviation = np.array([np.hypot(*(recorded[s][0] - replayed[s][0])) for s in common])
    print('leader_reference: recorded %d, replayed %d, matched %d; reference point deviation '
          'median %.1f mm, max %.1f mm, bound %.1f mm' % (
              len(recorded), len(replayed), len(common), 1e3 * np.median(deviation),
              1e3 * deviation.max(), 1e3 * bound))
    assert deviation.max() <= bound, (deviation.max(), bound)


def _filter_l1_gain(config, period):
    """l1 norm of the position response of the steady-state constant-velocity Kalman filter
    (per axis, as in perception.leader_tracker.LeaderTracker) to a unit measurement impulse: the largest
    position deviation a measurement perturbation bounded by 1 m can cause."""
    q, r = config.tracker.accel_psd, config.tracker.measurement_std ** 2
    F = np.array([[1.0, period], [0.0, 1.0]])
    Q = q * np.array([[period ** 3 / 3.0, period ** 2 / 2.0], [period ** 2 / 2.0, period]])
    P = np.eye(2)
    for _ in range(2000):
        P = F @ P @ F.T + Q
        K = P[:, 0] / (P[0, 0] + r)
        P = P - np.outer(K, P[0, :])
    x, total = np.zeros(2), 0.0
    for k in range(500):
        x = F @ x
        x = x + K * ((1.0 if k == 0 else 0.0) - x[0])
        total += abs(x[0])
    return total


def _pose_jitter_bound(path):
    """Bound [m] on the reference-point deviation between two runs on the same scans (see the
    test): gain * (v T + |w| T r) + s^2 / (8 R)."""
    from robust_tracker.perception.config import load_leader_follower_config
    config = load_leader_follower_config()

    def series(topic, msgtype, values):
        return np.array([values(reader.deserialize(msgtype, raw))
                         for _, _, raw in reader.messages([topic])])

    def stamped_twist(m):
        return (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.twist.twist.linear.x,
                m.twist.twist.angular.z)

    with bag_io.open_bag(path) as reader:
        odom = series('/odom', 'nav_msgs/msg/Odometry', stamped_twist)
        leader = series('/leader/odom', 'nav_msgs/msg/Odometry', stamped_twist)
        scans = series('/scan', 'sensor_msgs/msg/LaserScan',
                       lambda m: m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
        ranges = series('/leader_distance', 'std_msgs/msg/Float64', lambda m: m.data)
    period = float(np.median(np.diff(odom[:, 0])))
    measured = period * (np.abs(odom[:, 1]).max() + np.abs(odom[:, 2]).max() * ranges.max())
    gain = _filter_l1_gain(config, float(np.median(np.diff(scans))))
    moving = np.abs(leader[:, 1]) > 0.05
    radius = np.min(np.abs(leader[moving, 1]) / np.maximum(np.abs(leader[moving, 2]), 1e-9))
    return gain * measured + config.reference.crumb_spacing ** 2 / (8.0 * radius)


def test_report_of_the_leader_bag_gives_leader_following_metrics(tmp_path):
    """The leader-following bag has no single reference path; bag_report gives it the figures of
    §6.1 instead of "no metrics": the follower's distance to the leader's own track once it has
    joined it (Fig. 13a) and the spread of the leader-follower distance (Fig. 13b)."""
    result = _python('robust_tracker.bags.report', LEADER_BAG, '--json', '--output',
                     str(tmp_path / 'r'))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert 'note' not in report
    assert 0.0 < report['follower_joined_leader_track_s'] < 15.0
    assert report['follower_rms_distance_to_leader_track_m'] < 0.1
    assert report['follower_rms_distance_to_leader_track_m'] <= \
        report['follower_max_distance_to_leader_track_m']
    assert report['leader_distance_p5_m'] <= report['mean_leader_distance_m'] <= \
        report['leader_distance_p95_m']
    assert report['min_leader_distance_m'] <= report['leader_distance_p5_m']
