"""Tests of robust_tracker.nodes.leader_follower_node: the pure helpers offline, then the node as a
subprocess over real DDS (loopback, this run's ROS_DOMAIN_ID from conftest) against a test-side
rclpy node that publishes synthetic odometry and laser scans of a leader box driving ahead
(robust_tracker.sim.laser.simulate_scan): references follow_distance behind the leader, distances
matching the geometry, the empty path once the leader is gone, bad scans and stale odometry
survived, bad parameters rejected with a reason."""
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from robust_tracker.processes import stop_process  # noqa: E402
from robust_tracker.nodes import leader_follower_node as lfn
from robust_tracker.sim.laser import load_laser_config, simulate_scan
from robust_tracker.perception.config import load_leader_follower_config
from robust_tracker.perception.follow_reference import BreadcrumbReference, FollowReference
from robust_tracker.reference.trajectories import Trajectory
from ros_probe import ProbeNode  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PARAM_FILE = os.path.join(REPO, 'config', 'leader_follower_node.yaml')
START_TIMEOUT = 20.0      # s, process start + DDS discovery
LEADER_SPEED = 0.3        # m/s along +x
LEADER_START = 1.5        # m ahead of the (static) follower
LOST_TIMEOUT = 1.0        # s, set on the node for the test


# ---------------------------------------------------------------------------------------------
# pure helpers
# ---------------------------------------------------------------------------------------------
def test_parameter_file_mirrors_the_code_defaults():
    with open(PARAM_FILE, encoding='utf-8') as handle:
        params = yaml.safe_load(handle)['/**']['ros__parameters']
    assert set(params) == set(lfn.PARAMETERS)
    for name, value in params.items():
        default = lfn.PARAMETERS[name][0]
        assert value == default and type(value) is type(default), name
        assert lfn.PARAMETERS[name][1].description, name
    assert lfn.check_parameters(params) is None


def test_pose_buffer_interpolates_and_detects_stale_odometry():
    buffer = lfn.PoseBuffer(span=1.0)
    assert buffer.pose_at(0.0, 0.2) is None
    buffer.add(10.0, (0.0, 0.0, 3.0))
    buffer.add(10.1, (0.1, 0.2, -3.0))      # crosses +-pi: the short way round
    x, y, theta = buffer.pose_at(10.05, 0.2)
    assert (x, y) == pytest.approx((0.05, 0.1))
    assert abs(math.atan2(math.sin(theta), math.cos(theta))) == pytest.approx(math.pi, abs=0.01)
    assert buffer.pose_at(10.25, 0.2) == (0.1, 0.2, -3.0)   # newest, within the timeout
    assert buffer.pose_at(10.35, 0.2) is None               # stale
    assert buffer.pose_at(9.7, 0.2) is None                 # older than the buffer
    for k in range(30):                                      # the span bounds the buffer
        buffer.add(10.2 + 0.1 * k, (0.0, 0.0, 0.0))
    assert len(buffer) <= 11
    buffer.add(1.0, (5.0, 5.0, 0.0))                         # clock restarted: buffer cleared
    assert len(buffer) == 1 and buffer.pose_at(1.0, 0.1) == (5.0, 5.0, 0.0)


def test_leader_track_ends_at_the_leader_and_never_folds_back():
    crumbs = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]
    assert lfn.leader_track(crumbs, (2.5, 0.0)).tolist() == [[0, 0], [1, 0], [2, 0], [2.5, 0]]
    # a leader slightly behind its newest crumb ends the track at its projection
    assert lfn.leader_track(crumbs, (1.8, 0.05)).tolist() == [[0, 0], [1, 0], [1.8, 0]]
    assert lfn.leader_track([], (1.0, 2.0)).tolist() == [[1.0, 2.0]]
    with pytest.raises(lfn.FollowerInputError):
        lfn.leader_track(crumbs, (math.nan, 0.0))


def circle_track(radius, start, stop, spacing=0.2):
    s = np.arange(start, stop + 1e-9, spacing)
    return np.column_stack([radius * np.sin(s / radius), radius - radius * np.cos(s / radius)])


def test_timed_reference_runs_along_the_track_at_the_leader_speed():
    radius = 1.5
    track = circle_track(radius, 0.0, 3.0)
    arc_end = 3.0
    t, x, y, theta = lfn.timed_reference(track, 1.0, 0.3, 2.0)
    assert t[0] == 0.0 and t[-1] == pytest.approx(2.0) and np.all(np.diff(t) > 0)
    # starts 1 m of track behind the leader, ends 0.6 m further along it (chords ~ arcs)
    s = np.arctan2(x, radius - y) * radius
    assert s[0] == pytest.approx(arc_end - 1.0, abs=0.01)
    assert s[-1] == pytest.approx(arc_end - 1.0 + 0.6, abs=0.01)
    assert np.hypot(x, y - radius) == pytest.approx(radius, abs=0.01)
    # centred chords: the heading is the circle's tangent, turning at v / R
    assert theta == pytest.approx(s / radius, abs=0.01)
    trajectory = Trajectory('ref', t, x, y, theta)
    _, _, _, v, w = trajectory.sample(np.array([0.5, 1.5]))
    assert v == pytest.approx(0.3, abs=0.01) and w == pytest.approx(0.3 / radius, abs=0.01)
    # never beyond the leader
    _, x, y, _ = lfn.timed_reference(track, 0.2, 0.5, 2.0)
    assert (x[-1], y[-1]) == pytest.approx(tuple(track[-1]), abs=1e-9)


def test_standing_reference_is_a_valid_timed_trajectory():
    track = np.array([(0.0, 0.0), (1.0, 0.0)])
    for gap, heading in ((0.5, 0.0), (0.0, 1.0)):
        t, x, y, theta = lfn.timed_reference(track, gap, 0.0, 2.0, heading=heading)
        trajectory = Trajectory('standing', t, x, y, theta)     # would raise for zero length
        assert trajectory.length == pytest.approx(lfn.STANDING_LENGTH)
        assert (x[0], y[0]) == pytest.approx((1.0 - gap, 0.0))
    with pytest.raises(lfn.FollowerInputError):
        lfn.timed_reference(track, 0.5, -0.1, 2.0)
    with pytest.raises(lfn.FollowerInputError):
        lfn.timed_reference(track, 0.5, 0.1, 0.0)


def test_reference_motion_keeps_a_caught_up_follower_moving_with_the_leader():
    cfg = load_leader_follower_config().reference

    def ref(holding, gap, distance):
        return FollowReference(0.0, 0.0, 0.0, gap, distance, holding, 3.0)

    assert lfn.reference_motion(ref(False, cfg.follow_distance, 1.0), 0.3, cfg, 0.05) == (0.3, 1.0)
    # edged ahead of the set point while the leader drives: still the set point, leader speed
    assert lfn.reference_motion(ref(True, 0.95, 0.95), 0.3, cfg, 0.05) == (0.3, cfg.follow_distance)
    # leader stopped, or too near: stand where it is
    assert lfn.reference_motion(ref(True, 0.95, 0.95), 0.01, cfg, 0.05) == (0.0, 0.95)
    assert lfn.reference_motion(ref(True, 0.5, 0.5), 0.3, cfg, 0.05) == (0.0, 0.5)


def test_reference_matches_breadcrumbs_behind_a_straight_leader():
    reference = BreadcrumbReference(load_leader_follower_config())
    for k in range(30):
        ref = reference.update((1.5 + 0.03 * k, 0.0), (0.0, 0.0, 0.0))
    track = lfn.leader_track(reference.crumbs, (1.5 + 0.03 * 29, 0.0))
    _, x, y, _ = lfn.timed_reference(track, ref.arc_gap, 0.3, 2.0)
    assert (x[0], y[0]) == pytest.approx((ref.x, ref.y), abs=1e-9)
    assert x[0] == pytest.approx(1.5 + 0.03 * 29 - 1.0, abs=1e-9)


def defaults(**changes):
    values = {name: default for name, (default, _) in lfn.PARAMETERS.items()}
    values.update(changes)
    return values


@pytest.mark.parametrize('changes, words', [
    ({'follow_distance': 0.1}, 'crumb_spacing'),
    ({'follow_distance': 0.5}, 'min_separation'),
    ({'lost_timeout': 0.5}, 'occlusion_timeout'),
    ({'config_file': '/nonexistent/leader.yaml'}, 'nonexistent'),
    ({'config_profile': 'bicycle'}, 'bicycle'),
    ({'laser_file': '/nonexistent/laser.yaml'}, 'nonexistent'),
])
def test_check_parameters_gives_the_reason(changes, words):
    reason = lfn.check_parameters(defaults(**changes))
    assert reason is not None and words in reason
    assert lfn.check_parameters(defaults(follow_distance=1.5, lost_timeout=3.0)) is None


def test_euclidean_target_is_the_straight_line_distance_on_the_track():
    """The arc gap of euclidean mode's target (point_at_distance, what distance_keeping_reference
    starts from)."""
    from robust_tracker.perception.config import DetectionInputError
    from robust_tracker.perception.follow_reference import point_at_distance
    straight = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.1, 0.0]])
    assert point_at_distance(straight, straight[-1], 1.0)[3] == pytest.approx(1.0)
    # an L: the leader at (1, 1), 1 m past a corner at (1, 0). 1 m in a straight line from it is
    # the corner itself (arc gap 1 m); 1.2 m is the first-leg point (x, 0) with
    # (1 - x)^2 + 1 = 1.44, i.e. an arc gap of 1 + (1 - x) m, more than the 1.2 m chord
    corner = np.array([[-2.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert point_at_distance(corner, corner[-1], 1.0)[3] == pytest.approx(1.0)
    x = 1.0 - math.sqrt(1.2 ** 2 - 1.0)
    assert point_at_distance(corner, corner[-1], 1.2)[3] == pytest.approx(1.0 + (1.0 - x))
    # a track shorter than the distance: no target (the reference then starts at its beginning)
    assert point_at_distance(straight, straight[-1], 5.0) is None
    with pytest.raises(DetectionInputError):
        point_at_distance(straight, straight[-1], float('nan'))


def test_scan_geometry_and_identity_switch():
    from types import SimpleNamespace
    from sensor_msgs.msg import LaserScan
    scan = LaserScan(angle_min=-1.0, angle_max=1.0, angle_increment=0.5, range_min=0.1,
                     range_max=8.0)
    scan.ranges = [1.0] * 5
    assert lfn.scan_geometry(scan) == (5, -1.0, 0.5, 1.0, scan.range_min, scan.range_max)
    scan.ranges = [1.0] * 4                     # inconsistent: a bad scan, not a geometry
    assert lfn.scan_geometry(scan) is None

    def estimate(stamp, position, velocity=(0.5, 0.0), track=1, valid=True):
        return SimpleNamespace(stamp=stamp, position=position, velocity=velocity,
                               track_id=track, valid=valid)

    before = estimate(10.0, (2.0, 0.0))
    assert lfn.identity_switch(before, estimate(10.1, (2.05, 0.01)), 0.5) is None
    assert 'jumped' in lfn.identity_switch(before, estimate(10.1, (2.05, 0.8)), 0.5)
    assert 'track 2 replaced track 1' in lfn.identity_switch(before, estimate(10.1, (2.05, 0.0),
                                                                               track=2), 0.5)
    assert lfn.identity_switch(None, before, 0.5) is None
    assert lfn.identity_switch(before, estimate(10.1, None, valid=False), 0.5) is None
    assert 'distance_mode' in lfn.check_parameters(dict(defaults(), distance_mode='manhattan'))


def test_overrides_replace_the_yaml_values():
    config, mount = lfn.build_config(defaults(follow_distance=1.5, lost_timeout=4.0))
    assert config.reference.follow_distance == 1.5 and config.tracker.lost_timeout == 4.0
    assert mount == load_laser_config().mount
    base, _ = lfn.build_config(defaults())
    assert base == load_leader_follower_config()


# ---------------------------------------------------------------------------------------------
# the node over DDS
# ---------------------------------------------------------------------------------------------
class World(ProbeNode):
    """Test-side node: a static follower at the origin (odom at 20 Hz) and its laser (10 Hz)
    seeing a Pioneer-sized leader box that drives along +x from LEADER_START after 0.5 s;
    records leader_reference, leader_distance and leader_pose."""

    def __init__(self, context):
        import rclpy
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry, Path
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import Float64
        super().__init__(context, 'leader_follower_test_%d' % os.getpid())
        self.laser = load_laser_config()
        self.config = load_leader_follower_config()
        self.t0 = self.now()
        self.leader_visible = True
        self.boxes = []               # other boxes (x, y, heading, length, width) the laser sees
        self.odom_on = True
        self.bad_scan = None          # None, 'nan', 'short'
        self.paths, self.distances, self.poses = [], [], []
        self._odometry, self._scan = Odometry, LaserScan
        self.odom_pub = self.node.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
        self.scan_pub = self.node.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
        self.node.create_subscription(Path, 'leader_reference', lambda m: self.paths.append(
            (time.monotonic(), m)), lfn.PATH_QOS)
        self.node.create_subscription(Float64, 'leader_distance', lambda m: self.distances.append(
            (time.monotonic(), m.data)), 50)
        self.node.create_subscription(PointStamped, 'leader_pose', lambda m: self.poses.append(m), 50)
        self.node.create_timer(0.05, self._publish_odom)
        self.node.create_timer(0.1, self._publish_scan)

    def now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def leader_x(self, stamp):
        return LEADER_START + LEADER_SPEED * max(0.0, stamp - self.t0 - 0.5)

    def _publish_odom(self):
        if not self.odom_on:
            return
        msg = self._odometry()
        msg.header.frame_id = 'odom'
        msg.child_frame_id = 'base_link'
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.pose.pose.orientation.w = 1.0
        self.odom_pub.publish(msg)

    def _publish_scan(self):
        stamp = self.now()
        boxes = [(self.leader_x(stamp), 0.0, 0.0, self.config.leader_length,
                  self.config.leader_width)] if self.leader_visible else []
        boxes = boxes + list(self.boxes)
        ranges = simulate_scan(self.laser.sensor_pose((0.0, 0.0, 0.0)), self.laser, boxes=boxes)
        if self.bad_scan == 'nan':
            ranges = np.full(ranges.shape, np.nan)
        elif self.bad_scan == 'short':
            ranges = ranges[:-7]
        msg = self._scan(angle_min=self.laser.angle_min, angle_max=self.laser.angle_max,
                         angle_increment=self.laser.angle_increment, time_increment=0.0,
                         scan_time=0.1, range_min=self.laser.range_min,
                         range_max=self.laser.range_max)
        msg.header.frame_id = 'laser'
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.ranges = ranges.astype(np.float32).tolist()
        self.scan_pub.publish(msg)

    def references_since(self, mark):
        return [m for t, m in self.paths if t > mark and m.poses]

    def empty_since(self, mark):
        return [m for t, m in self.paths if t > mark and not m.poses]


def node_and_world(ros_env, ros_context, world_class, *parameters):
    """The node as a subprocess (lost_timeout LOST_TIMEOUT, then ``parameters`` 'name:=value')
    and the test-side ``world_class``; both ended after the test."""
    arguments = ['-p', 'lost_timeout:=%.1f' % LOST_TIMEOUT]
    for parameter in parameters:
        arguments += ['-p', parameter]
    proc = subprocess.Popen(
        [sys.executable, '-m', 'robust_tracker.nodes.leader_follower_node', '--ros-args']
        + arguments, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    world = world_class(ros_context)
    yield proc, world
    stop_process(proc)
    proc.stdout.close()
    world.close()


@pytest.fixture
def running(ros_env, ros_context):
    yield from node_and_world(ros_env, ros_context, World)


def log_of(proc):
    stop_process(proc)
    return proc.stdout.read()


def seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def test_follows_a_leader_then_stops_when_it_is_gone(running):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    proc, world = running
    follow = world.config.reference.follow_distance
    assert world.spin_until(lambda: len(world.references_since(0.0)) >= 30, START_TIMEOUT + 8.0), \
        'no references\n' + log_of(proc)
    refs = world.references_since(0.0)[-20:]
    for msg in refs:
        stamp = seconds(msg.poses[0].header.stamp)
        first, last = msg.poses[0].pose.position, msg.poses[-1].pose.position
        assert msg.header.frame_id == 'odom'
        # the track is the straight line from the follower to the leader: the reference point
        # lies follow_distance behind the leader's centre, on it
        assert first.x == pytest.approx(world.leader_x(stamp) - follow, abs=0.08)
        assert abs(first.y) < 0.05
        stamps = [seconds(p.header.stamp) for p in msg.poses]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))          # a timed path
        speed = (last.x - first.x) / (stamps[-1] - stamps[0])
        assert speed == pytest.approx(LEADER_SPEED, abs=0.06)          # at the leader's speed
    # leader_distance: Euclidean distance to the leader's centre (follower at the origin)
    for msg, (_, distance) in zip(world.poses[-10:], world.distances[-10:]):
        truth = world.leader_x(seconds(msg.header.stamp))
        assert distance == pytest.approx(truth, abs=0.08)
        assert msg.header.frame_id == 'odom'
        assert (msg.point.x, msg.point.y) == pytest.approx((truth, 0.0), abs=0.08)

    # bad scans: all-NaN (no returns) then the wrong beam count: the node survives, warns
    world.bad_scan = 'short'
    mark = time.monotonic()
    world.spin_until(lambda: False, 0.5)
    assert not world.references_since(mark + 0.15)
    world.bad_scan = 'nan'
    world.spin_until(lambda: False, 0.4)
    world.bad_scan = None
    mark = time.monotonic()
    assert world.spin_until(lambda: len(world.references_since(mark)) >= 5, 3.0), \
        'no references after bad scans\n' + log_of(proc)
    assert proc.poll() is None

    # stale odometry: scans are skipped (no references), and resume with odometry
    # (0.4 + 0.4 s without odometry: well inside lost_timeout, so this phase alone never makes
    # the node give the leader up, even on a loaded machine)
    world.odom_on = False
    world.spin_until(lambda: False, 0.4)
    mark = time.monotonic()
    world.spin_until(lambda: False, 0.4)
    assert not world.references_since(mark)
    world.odom_on = True
    mark = time.monotonic()
    assert world.spin_until(lambda: len(world.references_since(mark)) >= 3, 3.0)

    # a bad parameter is rejected with a reason; a good one is taken
    client = AsyncParameterClient(world.node, 'leader_follower_node')
    assert client.wait_for_services(timeout_sec=10.0)

    def set_parameter(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        world.executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done()
        return future.result().results[0]

    result = set_parameter('follow_distance', 0.1)
    assert not result.successful and 'crumb_spacing' in result.reason
    result = set_parameter('odom_timeout', -1.0)
    assert not result.successful and result.reason
    result = set_parameter('scan_latency', 2.0)              # beyond its +-1 s range
    assert not result.successful and result.reason
    result = set_parameter('scan_latency', 0.05)             # the pose 50 ms before each stamp
    assert result.successful, result.reason
    result = set_parameter('config_file', '/nonexistent/leader.yaml')
    assert not result.successful and 'nonexistent' in result.reason
    result = set_parameter('follow_distance', 1.4)
    assert result.successful, result.reason
    mark = time.monotonic()
    assert world.spin_until(lambda: len(world.references_since(mark)) >= 5, 3.0)
    msg = world.references_since(mark)[-1]
    stamp = seconds(msg.poses[0].header.stamp)
    assert msg.poses[0].pose.position.x == pytest.approx(world.leader_x(stamp) - 1.4, abs=0.08)

    # the leader disappears: OCCLUDED, then LOST after lost_timeout -> one empty path
    world.leader_visible = False
    gone = time.monotonic()
    assert world.spin_until(lambda: world.empty_since(gone), LOST_TIMEOUT + 1.5), \
        'no empty path after the leader vanished\n' + log_of(proc)
    stopped_after = next(t for t, m in world.paths if t > gone and not m.poses) - gone
    assert LOST_TIMEOUT - 0.2 <= stopped_after <= LOST_TIMEOUT + 1.0
    world.spin_until(lambda: False, 1.0)
    assert len(world.empty_since(gone)) == 1 and not world.references_since(gone + stopped_after)
    assert proc.poll() is None
    log = log_of(proc)
    assert 'SEARCHING -> TRACKING' in log and 'OCCLUDED -> LOST' in log
    assert 'skipping bad scan' in log and 'no odometry within odom_timeout' in log
    assert log.count('publishing an empty path') == 1, log
    assert 'Traceback' not in log


@pytest.fixture
def patient(ros_env, ros_context):
    yield from node_and_world(ros_env, ros_context, World, 'lost_timeout:=3.0')


def test_a_track_moved_onto_a_box_is_logged_and_dropped(patient):
    """The leader drives up to a box it hid from the follower and vanishes (as the scenario suite's
    leader_vanishes_at_box; issue 25: every change of the object under the track is logged as a
    possible identity switch); the track, moved onto an object never seen moving, is lost after
    switch_demote_time (1 s, before lost_timeout 3 s) and the follower stops."""
    proc, world = patient
    box_x = LEADER_START + 2.2            # behind the leader from the follower's view: hidden by it
    world.boxes = [(box_x, 0.0, 0.0, 0.3, 0.3)]
    assert world.spin_until(lambda: len(world.references_since(0.0)) >= 10, START_TIMEOUT + 8.0), \
        'no references\n' + log_of(proc)
    assert world.spin_until(lambda: world.leader_x(world.now()) >= box_x - 0.45, 10.0)
    world.leader_visible = False          # it vanishes 0.45 m before the box: the box takes the gate
    gone = time.monotonic()
    assert world.spin_until(lambda: world.empty_since(gone), 3.0 + 2.0), 'no empty path\n' + log_of(proc)
    stopped_after = next(t for t, m in world.paths if t > gone and not m.poses) - gone
    assert stopped_after < 2.5                  # dropped by the switch demotion, not by lost_timeout
    log = log_of(proc)
    assert 'possible leader identity switch: the track moved from an object' in log, log
    assert 'onto one never seen moving' in log and 'the track moved onto an object never seen moving' in log
    assert 'Traceback' not in log


def test_scan_geometry_change_while_searching_reinitialises_the_detection(running):
    import dataclasses
    proc, world = running
    world.t0 = 1e12                        # the leader stands: the node is searching
    assert world.spin_until(lambda: world.scan_pub.get_subscription_count() >= 1, START_TIMEOUT), \
        'node did not subscribe\n' + log_of(proc)
    world.spin_until(lambda: False, 1.0)   # ~10 scans of 181 beams
    world.laser = dataclasses.replace(world.laser,
                                      angular_resolution=0.5 * world.laser.angular_resolution)
    world.spin_until(lambda: False, 0.5)   # 361 beams, still searching
    world.t0 = world.now() - 0.5           # the leader drives off now
    mark = time.monotonic()
    assert world.spin_until(lambda: len(world.references_since(mark)) >= 3, 10.0), \
        'no references after the beam-count change\n' + log_of(proc)
    msg = world.references_since(mark)[-1]
    stamp = seconds(msg.poses[0].header.stamp)
    follow = world.config.reference.follow_distance
    assert msg.poses[0].pose.position.x == pytest.approx(world.leader_x(stamp) - follow, abs=0.1)
    log = log_of(proc)
    assert 'scan geometry changed (181 beams' in log and '-> 361 beams' in log, log
    assert 'SEARCHING -> TRACKING' in log and 'Traceback' not in log


def _circle_track(radius, arc_end, spacing=0.05, speed=None):
    """Points of a counter-clockwise circle about the origin up to arc ``arc_end``, and the
    leader's velocity there at ``speed``."""
    s = np.arange(0.0, arc_end + 1e-9, spacing)
    a = s / radius
    track = np.column_stack([radius * np.sin(a), radius * (1.0 - np.cos(a))])
    end = arc_end / radius
    velocity = None if speed is None else (speed * math.cos(end), speed * math.sin(end))
    return track, velocity


def test_track_curvature_is_the_circle_through_three_track_points():
    track, _ = _circle_track(0.5, 2.0)
    assert lfn.track_curvature(track, 1.0) == pytest.approx(2.0, rel=0.01)
    assert lfn.track_curvature(track[:, ::-1], 1.0) == pytest.approx(-2.0, rel=0.01)  # mirrored: a right turn
    straight = np.column_stack([np.linspace(0.0, 3.0, 31), np.zeros(31)])
    assert lfn.track_curvature(straight, 1.0) == pytest.approx(0.0, abs=1e-12)
    assert lfn.track_curvature(straight[:5], 1.0) == 0.0           # shorter than the length


def test_distance_keeping_reference_on_a_straight_track_moves_with_the_leader():
    track = np.column_stack([np.linspace(-3.0, 0.0, 16), np.zeros(16)])
    t, x, y, theta = lfn.distance_keeping_reference(track, (0.0, 0.0), (0.3, 0.0), 1.0, 2.0)
    assert t[0] == 0.0 and t[-1] == pytest.approx(2.0)
    assert x == pytest.approx(-1.0 + 0.3 * t, abs=1e-9)
    assert y == pytest.approx(np.zeros_like(t), abs=1e-12) and theta == pytest.approx(np.zeros_like(t), abs=1e-12)


def test_distance_keeping_reference_keeps_the_chord_on_a_circle():
    """On a circle the leader is predicted along the track's own curvature, so every reference
    point lies on the circle, at the straight-line distance from the leader's true position then."""
    radius, speed, distance = 0.6, 0.3, 1.0
    track, velocity = _circle_track(radius, 2.5, speed=speed)
    lead = track[-1]
    t, x, y, _ = lfn.distance_keeping_reference(track, lead, velocity, distance, 2.0)
    future_angle = (2.5 + speed * t) / radius
    future = np.column_stack([radius * np.sin(future_angle), radius * (1.0 - np.cos(future_angle))])
    chord = np.hypot(x - future[:, 0], y - future[:, 1])
    assert chord == pytest.approx(np.full_like(t, distance), abs=0.02)
    assert np.hypot(x, y - radius) == pytest.approx(np.full_like(t, radius), abs=0.01)
    # on a circle the chord's point moves at the leader's speed (0.03 m per 0.1 s step)
    steps = np.hypot(np.diff(x), np.diff(y))
    assert steps == pytest.approx(np.full_like(steps, speed * 0.1), abs=0.005)


def test_distance_keeping_reference_rejects_bad_input_and_holds_on_a_short_track():
    track = np.array([[0.0, 0.0], [0.5, 0.0]])
    t, x, y, _ = lfn.distance_keeping_reference(track, (0.5, 0.0), (0.0, 0.0), 1.0, 2.0)
    Trajectory('standing', t, x, y, np.zeros_like(t))            # a valid (standing) trajectory
    assert (x[0], y[0]) == pytest.approx((0.0, 0.0))              # the whole track is within 1 m
    for bad in (dict(leader_velocity=(float('nan'), 0.0)), dict(distance=0.0), dict(horizon=0.0)):
        args = dict(track=track, leader_xy=(0.5, 0.0), leader_velocity=(0.1, 0.0), distance=1.0,
                    horizon=2.0)
        args.update(bad)
        with pytest.raises(lfn.FollowerInputError):
            lfn.distance_keeping_reference(**args)


# ---------------------------------------------------------------------------------------------
# the convoy side: cooperative / laser-only / fallback (issue 21)
# ---------------------------------------------------------------------------------------------
def test_convoy_parameters_are_checked_and_built():
    assert 'spacing_policy' in lfn.check_parameters(defaults(spacing_policy='cruise'))
    assert 'nonexistent' in lfn.check_parameters(defaults(robot_file='/nonexistent/robot.yaml'))
    config = load_leader_follower_config()
    laser_only = lfn.build_convoy(defaults(), config)
    assert laser_only.link is None and laser_only.time_headway == 0.0
    cooperative = lfn.build_convoy(defaults(cooperative=True, spacing_policy='time_headway'), config)
    assert cooperative.link is not None
    assert cooperative.time_headway == config.reference.fallback_time_headway   # 0 = the YAML's
    assert cooperative.link.lag == pytest.approx(0.46)          # config/pioneer2dx.yaml
    assert lfn.build_convoy(defaults(spacing_policy='time_headway', time_headway=0.8),
                            config).time_headway == 0.8


def _straight_follow(plan, estimate_speed=0.1):
    """follow_trajectory of a leader 1.6 m ahead on a straight track, moving along +x at
    ``estimate_speed`` by its laser estimate."""
    from types import SimpleNamespace
    config = load_leader_follower_config()
    reference = BreadcrumbReference(config)
    for k in range(20):
        ref = reference.update((0.6 + 0.05 * k, 0.0), (0.0, 0.0, 0.0),
                               None if plan is None else plan.gap)
    estimate = SimpleNamespace(position=(1.55, 0.0), velocity=(estimate_speed, 0.0))
    params = {'min_leader_speed': 0.05, 'distance_mode': 'euclidean', 'reference_horizon': 2.0}
    return lfn.follow_trajectory(reference, ref, estimate, (0.0, 0.0, 0.0), config, params, 0.0,
                                 plan)


def test_a_cooperative_plan_feeds_the_predecessors_own_speed_forward():
    from robust_tracker.perception.follow_reference import ConvoyPlan, PredecessorMotion
    laser = _straight_follow(None)
    assert laser.x[0] == pytest.approx(0.55, abs=1e-6)                  # 1 m behind the leader
    assert (laser.x[-1] - laser.x[0]) / 2.0 == pytest.approx(0.1, abs=1e-6)
    motion = PredecessorMotion(speed=0.3, acceleration=0.0, age=0.02, offset=0.01)
    plan = ConvoyPlan('cooperative', 'fresh', motion, gap=1.0, gap_target=1.0, gap_rate=0.05,
                      time_headway=0.0)
    cooperative = _straight_follow(plan)
    assert cooperative.x[0] == pytest.approx(0.55, abs=1e-6)             # the laser sets the gap
    assert (cooperative.x[-1] - cooperative.x[0]) / 2.0 == pytest.approx(0.3, abs=1e-6)
    # a gap on its way from 1.0 to 1.2 m at 0.05 m/s: the reference slows by that rate, no jump
    ramp = ConvoyPlan('fallback', 'link down', None, gap=1.0, gap_target=1.2, gap_rate=0.05,
                      time_headway=0.5)
    ramped = _straight_follow(ramp)
    assert ramped.x[0] == pytest.approx(0.55, abs=1e-6)
    assert (ramped.x[-1] - ramped.x[0]) / 2.0 == pytest.approx(0.1 - 0.05, abs=1e-6)


class ConvoyWorld(World):
    """World with the leader box's own odometry on predecessor/odom (20 Hz, the box's true pose
    and speed; ``predecessor`` None: silent, 'nan', 'late' (stamped 1 s in the past), 'fast'
    (claims twice the box's travel)) and a record of /diagnostics."""

    def __init__(self, context):
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        super().__init__(context)
        self.predecessor = 'ok'
        self.statuses = []
        self.predecessor_pub = self.node.create_publisher(Odometry, 'predecessor/odom',
                                                          qos_profile_sensor_data)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)
        self.node.create_timer(0.05, self._publish_predecessor)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.endswith('leader_follower_node'):
                self.statuses.append((time.monotonic(), status))

    def _publish_predecessor(self):
        if self.predecessor is None:
            return
        stamp = self.now()
        moving = stamp - self.t0 > 0.5
        x = self.leader_x(stamp)
        msg = self._odometry()
        msg.header.frame_id = 'robot_0/odom'
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.pose.pose.orientation.w = 1.0
        msg.pose.pose.position.x = x - LEADER_START          # its own frame: it started at 0
        msg.twist.twist.linear.x = LEADER_SPEED if moving else 0.0
        if self.predecessor == 'nan':
            msg.pose.pose.position.x = float('nan')
        elif self.predecessor == 'late':
            msg.header.stamp.sec -= 1
        elif self.predecessor == 'fast':
            msg.pose.pose.position.x = 2.0 * (x - LEADER_START)
        self.predecessor_pub.publish(msg)

    def mode(self, since):
        """(mode, reason, status) of the newest status received after ``since``, or None."""
        for t, status in reversed(self.statuses):
            if t > since:
                values = {kv.key: kv.value for kv in status.values}
                return values['convoy mode'], values['convoy mode reason'], status
        return None


@pytest.fixture
def cooperative(ros_env, ros_context):
    yield from node_and_world(ros_env, ros_context, ConvoyWorld, 'cooperative:=true')


def test_cooperative_follower_reports_its_mode_and_falls_back_on_bad_predecessor_data(cooperative):
    proc, world = cooperative

    def mode_becomes(name, timeout):
        mark = time.monotonic()
        return world.spin_until(lambda: (world.mode(mark) or ('',))[0] == name, timeout)

    assert world.spin_until(lambda: len(world.references_since(0.0)) >= 20, START_TIMEOUT + 8.0), \
        'no references\n' + log_of(proc)
    assert mode_becomes('cooperative', 3.0), world.mode(0.0)
    mode, reason, status = world.mode(0.0)
    assert status.level == b'\x00' and 'old' in reason
    # the predecessor's speed drives the reference: 0.3 m/s
    msg = world.references_since(time.monotonic() - 0.5)[-1]
    stamps = [seconds(p.header.stamp) for p in msg.poses]
    speed = (msg.poses[-1].pose.position.x - msg.poses[0].pose.position.x) / (stamps[-1] - stamps[0])
    assert speed == pytest.approx(LEADER_SPEED, abs=0.03)
    from std_msgs.msg import Float64
    gaps = []
    world.node.create_subscription(Float64, 'follow_gap', lambda m: gaps.append(m.data), 10)

    # the link goes silent: fallback (a WARN), once the data are predecessor_timeout old
    world.predecessor = None
    assert mode_becomes('fallback', 3.0), str(world.mode(0.0)) + log_of(proc)
    mode, reason, status = world.mode(time.monotonic() - 0.5)
    assert 'older than the scan' in reason and status.level == b'\x01'
    assert 'convoy fallback' in status.message
    world.spin_for(1.0)
    # the time headway takes over from the gap it had: no jump (at most 0.1 m/s * 0.5 s)
    assert gaps and max(abs(b - a) for a, b in zip(gaps, gaps[1:])) < 0.02
    world.predecessor = 'ok'
    assert mode_becomes('cooperative', 3.0), world.mode(0.0)

    # NaN and out-of-order messages are refused (counted, logged), the good ones still used
    world.predecessor = 'nan'
    world.spin_for(0.5)
    world.predecessor = 'late'
    world.spin_for(0.5)
    world.predecessor = 'ok'
    assert mode_becomes('cooperative', 3.0)
    values = {kv.key: kv.value for kv in world.mode(0.0)[2].values}
    assert int(values['predecessor messages refused']) >= 10

    # odometry that claims twice the travel the laser sees: not used once it is 0.3 m off
    world.predecessor = 'fast'
    assert mode_becomes('fallback', 6.0), world.mode(0.0)
    assert 'disagrees with the laser' in world.mode(time.monotonic() - 0.5)[1]
    assert proc.poll() is None
    log = log_of(proc)
    assert 'convoy mode cooperative' in log and 'convoy mode fallback' in log
    assert 'NaN/inf in the predecessor' in log and 'out of order' in log, log
    assert 'Traceback' not in log


def test_laser_only_follower_says_so():
    from robust_tracker.perception.follow_reference import ConvoyFollower
    follower = ConvoyFollower(load_leader_follower_config())
    plan = follower.plan(1.0, (1.0, 0.0), 0.3)
    assert (plan.mode, plan.reason, plan.motion, plan.gap) == ('laser-only', 'cooperative is off',
                                                               None, 1.0)
