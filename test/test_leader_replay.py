"""The offline leader replay CLI (python -m robust_tracker.bags.leader_replay): bags written here
with a ray-cast scene and known ground truth, in mcap, sqlite3 and ROS 1 storage, with Odometry or
PoseStamped poses; bad input gets a one-line error; the real Neato bag keeps its lock."""
import csv
import math
import subprocess
import sys

import numpy as np
import pytest

from robust_tracker.bags.leader_replay import CSV_HEADER, main
from robust_tracker.bags.storage import BagWriter, jazzy_typestore
from robust_tracker.sim.laser import load_laser_config, simulate_scan

TS = jazzy_typestore()
_STORE = [TS]                # the typestore the message builders use (ROS 1 messages have Header.seq)
START_NS = 1_700_000_000_000_000_000
PERIOD = 0.1                 # s, 10 Hz scans
N_SCANS = 80


def _msg(name):
    return _STORE[0].types[name]


def _header(ns, frame):
    Time = _msg('builtin_interfaces/msg/Time')
    stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
    if _STORE[0] is TS:
        return _msg('std_msgs/msg/Header')(stamp=stamp, frame_id=frame)
    return _msg('std_msgs/msg/Header')(seq=0, stamp=stamp, frame_id=frame)


def _pose(x, y, yaw):
    Point, Quaternion = _msg('geometry_msgs/msg/Point'), _msg('geometry_msgs/msg/Quaternion')
    return _msg('geometry_msgs/msg/Pose')(position=Point(x=x, y=y, z=0.0),
                                          orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def odometry(ns, x, y, yaw):
    cov = np.zeros(36)
    Vector3 = _msg('geometry_msgs/msg/Vector3')
    twist = _msg('geometry_msgs/msg/TwistWithCovariance')(
        twist=_msg('geometry_msgs/msg/Twist')(linear=Vector3(x=0.0, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)),
        covariance=cov)
    return _msg('nav_msgs/msg/Odometry')(
        header=_header(ns, 'odom'), child_frame_id='base_link',
        pose=_msg('geometry_msgs/msg/PoseWithCovariance')(pose=_pose(x, y, yaw), covariance=cov), twist=twist)


def pose_stamped(ns, x, y, yaw):
    return _msg('geometry_msgs/msg/PoseStamped')(header=_header(ns, 'map'), pose=_pose(x, y, yaw))


def scan_message(ns, laser, ranges):
    return _msg('sensor_msgs/msg/LaserScan')(
        header=_header(ns, 'laser'), angle_min=laser.angle_min, angle_max=laser.angle_max,
        angle_increment=laser.angle_increment, time_increment=0.0, scan_time=PERIOD,
        range_min=laser.range_min, range_max=laser.range_max, ranges=np.asarray(ranges, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32))


def tf_static(laser):
    Vector3, Quaternion = _msg('geometry_msgs/msg/Vector3'), _msg('geometry_msgs/msg/Quaternion')
    yaw = laser.mount_yaw
    tf = _msg('geometry_msgs/msg/TransformStamped')(
        header=_header(START_NS, 'base_link'), child_frame_id='laser',
        transform=_msg('geometry_msgs/msg/Transform')(
            translation=Vector3(x=laser.mount_x, y=laser.mount_y, z=0.2),
            rotation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))
    return _msg('tf2_msgs/msg/TFMessage')(transforms=[tf])


def ego_at(t):
    """The robot drives 0.2 m/s along x, heading 0.3 rad, in its pose frame."""
    return 1.0 + 0.2 * t * math.cos(0.3), 2.0 + 0.2 * t * math.sin(0.3), 0.3


def leader_at(t):
    """A Pioneer 2 m ahead of the robot driving 0.5 m/s straight on (it moves away)."""
    ex, ey, th = ego_at(0.0)
    s = 2.0 + 0.5 * t
    return ex + s * math.cos(th), ey + s * math.sin(th), th


def scene_messages(pose_kind='odometry', with_tf=True):
    """[(topic, msgtype, [(ns, message)])] of the scene; also the ground truth [(stamp, x, y)]."""
    laser = load_laser_config()
    rng = np.random.default_rng(3)
    scans, poses, truth = [], [], []
    walls = [(-5.0, -5.0, 15.0, -5.0), (15.0, -5.0, 15.0, 10.0)]
    for k in range(N_SCANS):
        t = k * PERIOD
        ns = START_NS + int(round(t * 1e9))
        ego = ego_at(t)
        lx, ly, lth = leader_at(t)
        ranges = simulate_scan(laser.sensor_pose(ego), laser, boxes=[(lx, ly, lth, 0.44, 0.38)], segments=walls,
                               rng=rng)
        scans.append((ns, scan_message(ns, laser, ranges)))
        truth.append((ns * 1e-9, lx, ly))
    for k in range(2 * N_SCANS + 2):            # poses at 20 Hz, from before the first scan to after the last
        t = (k - 1) * PERIOD / 2
        ns = START_NS + int(round(t * 1e9))
        poses.append((ns, (odometry if pose_kind == 'odometry' else pose_stamped)(ns, *ego_at(t))))
    pose_type = 'nav_msgs/msg/Odometry' if pose_kind == 'odometry' else 'geometry_msgs/msg/PoseStamped'
    topics = [('/scan', 'sensor_msgs/msg/LaserScan', scans), ('/robot_pose', pose_type, poses)]
    if with_tf:
        topics.append(('/tf_static', 'tf2_msgs/msg/TFMessage', [(START_NS, tf_static(laser))]))
    return topics, truth


def write_ros2(path, topics, storage='mcap'):
    with BagWriter(path, storage=storage) as writer:
        for name, msgtype, _ in topics:
            writer.add_topic(name, msgtype)
        stream = sorted((ns, name, msg) for name, _, msgs in topics for ns, msg in msgs)
        for ns, name, msg in stream:
            writer.write(name, ns, bytes(TS.serialize_cdr(msg, msg.__msgtype__)))


def ros1_scene(pose_kind):
    """:func:`scene_messages` built with ROS 1 Noetic types."""
    from rosbags.typesys import Stores, get_typestore
    _STORE[0] = get_typestore(Stores.ROS1_NOETIC)
    try:
        return scene_messages(pose_kind, with_tf=False)
    finally:
        _STORE[0] = TS


def write_ros1(path, topics):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts1 = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as writer:
        connections = {name: writer.add_connection(name, msgtype, typestore=ts1) for name, msgtype, _ in topics}
        stream = sorted((ns, name, msg) for name, _, msgs in topics for ns, msg in msgs)
        for ns, name, msg in stream:
            writer.write(connections[name], ns, bytes(ts1.serialize_ros1(msg, msg.__msgtype__)))


def read_csv(path):
    with open(path, newline='', encoding='utf-8') as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def check_estimates(rows, truth):
    """Every scan has a row; the leader is locked soon and its estimate follows the truth."""
    assert len(rows) == len(truth) == N_SCANS
    stamps = [float(r[0]) for r in rows]
    np.testing.assert_allclose(stamps, [t for t, _, _ in truth], atol=1e-6)
    states = [r[1] for r in rows]
    assert set(states) <= {'SEARCHING', 'TRACKING', 'OCCLUDED', 'LOST'}
    first = states.index('TRACKING')
    # the leader drives 0.5 m/s: acquire_min_displacement (0.2 m) takes 0.4 s, plus acquire_scans
    assert first * PERIOD <= 1.0
    assert all(s == 'TRACKING' for s in states[first:])
    assert {r[2] for r in rows[first:]} == {'1'}
    for row, (_, lx, ly) in zip(rows[first:], truth[first:]):
        x, y, vx, vy = (float(v) for v in row[3:7])
        # outline centre of a Pioneer seen from behind: 2-4 cm short of its centre (see the
        # scenario suite), plus the filter's settling right after acquisition
        assert math.hypot(x - lx, y - ly) < 0.12
    # last rows: settled velocity of the leader, 0.5 m/s along 0.3 rad; a width was measured
    x, y, vx, vy, width, length = (float(v) for v in rows[-1][3:9])
    assert math.hypot(vx, vy) == pytest.approx(0.5, abs=0.1)
    assert math.atan2(vy, vx) == pytest.approx(0.3, abs=0.15)
    assert 0.25 < width < 0.5
    for row in rows[:first]:
        assert row[3:] == [''] * 6


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_replay_rosbag2_odometry_with_tf_static(tmp_path, storage, capsys):
    topics, truth = scene_messages('odometry')
    bag = tmp_path / 'scene'
    write_ros2(bag, topics, storage)
    out = tmp_path / 'estimates.csv'
    assert main(['--bag', str(bag), '--scan-topic', '/scan', '--pose-topic', '/robot_pose',
                 '--output', str(out)]) == 0
    header, rows = read_csv(out)
    assert tuple(header) == CSV_HEADER
    check_estimates(rows, truth)
    summary = capsys.readouterr().err
    assert '%d scans' % N_SCANS in summary and "frame 'odom'" in summary


def test_replay_ros1_bag_posestamped_with_laser_offset(tmp_path):
    laser = load_laser_config()
    topics, truth = ros1_scene('posestamped')
    bag = tmp_path / 'scene.bag'
    write_ros1(bag, topics)
    out = tmp_path / 'estimates.csv'
    offset = '%g,%g,%g' % laser.mount
    assert main(['--bag', str(bag), '--pose-topic', '/robot_pose', '--laser-offset', offset,
                 '--output', str(out)]) == 0
    check_estimates(read_csv(out)[1], truth)


def test_replay_bad_input_is_one_line_error(tmp_path):
    topics, _ = scene_messages('odometry', with_tf=False)
    bag = tmp_path / 'scene'
    write_ros2(bag, topics)
    out = str(tmp_path / 'x.csv')
    cases = [
        (['--bag', str(bag), '--pose-topic', '/nope'], 'no pose topic /nope'),
        (['--bag', str(bag), '--pose-topic', '/scan'], 'must be nav_msgs/msg/Odometry or geometry_msgs/msg/PoseStamped'),
        (['--bag', str(bag), '--scan-topic', '/robot_pose', '--pose-topic', '/robot_pose'],
         'the scan topic must be sensor_msgs/msg/LaserScan'),
        (['--bag', str(bag), '--pose-topic', '/robot_pose'], 'pass --laser-offset'),           # no /tf_static
        (['--bag', str(bag), '--pose-topic', '/robot_pose', '--laser-offset', '0.1,0'], '--laser-offset'),
        (['--bag', str(tmp_path / 'missing'), '--pose-topic', '/robot_pose'], 'no such bag'),
        (['--bag', str(bag), '--pose-topic', '/robot_pose', '--laser-offset', '0,0,0',
          '--config', str(tmp_path / 'none.yaml')], 'none.yaml'),
        (['--bag', str(bag), '--pose-topic', '/robot_pose', '--laser-offset', '0,0,0', '--scan-latency', 'soon'],
         "--scan-latency must be a finite number of seconds or 'auto'"),
        (['--bag', str(bag), '--pose-topic', '/robot_pose', '--laser-offset', '0,0,0', '--scan-latency', 'nan'],
         "--scan-latency must be a finite number of seconds or 'auto'"),
    ]
    for args, reason in cases:
        result = subprocess.run([sys.executable, '-m', 'robust_tracker.bags.leader_replay', *args, '--output', out],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, (args, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('leader_replay: error: '), result.stderr
        assert reason in lines[0], (reason, lines[0])


def test_replay_the_real_neato_bag_keeps_its_lock(neato_bag, tmp_path, capsys):
    out = tmp_path / 'neato.csv'
    assert main(['--bag', neato_bag('person_follower'), '--profile', 'person', '--output', str(out)]) == 0
    _, rows = read_csv(out)
    assert len(rows) == 181
    locked = sum(1 for r in rows if r[1] == 'TRACKING')
    assert locked >= 148          # today's lock (test_leader_detection: measured lock in 148 of 181 scans)
    assert '148 locked' in capsys.readouterr().err or locked > 148


def test_replay_auto_scan_latency_says_what_it_found_and_uses_it(neato_bag, tmp_path, capsys):
    """--scan-latency auto on the Neato person_follower bag: its driver stamps ~0.24 s late; the
    line on stderr gives the value for the node's scan_latency parameter, and the replay uses it
    (the CSV equals a replay with that latency given)."""
    import re
    from robust_tracker.bags.leader_replay import AUTO, replay
    path = neato_bag('person_follower')
    auto, given = tmp_path / 'auto.csv', tmp_path / 'given.csv'
    assert main(['--bag', path, '--scan-latency', 'auto', '--output', str(auto)]) == 0
    line = [x for x in capsys.readouterr().err.splitlines() if 'scan latency' in x]
    assert len(line) == 1 and line[0].endswith('used'), line
    printed = float(re.search(r'scan latency: (-?[0-9.]+) s estimated', line[0]).group(1))
    assert 0.15 <= printed <= 0.3, line
    latency = replay(path, '/scan', '/odom', str(tmp_path / 'again.csv'), scan_latency=AUTO)['scan_latency']
    assert abs(latency - printed) <= 0.0005
    replay(path, '/scan', '/odom', str(given), scan_latency=latency)
    assert read_csv(auto) == read_csv(given)


def test_dropped_records_lose_the_share_asked_for_and_nothing_else():
    """leader_replay.dropped_records: about ``share`` of the returns become +inf (a lidar's
    dropout), the same ones for the same seed, other seeds others; stamps, poses and the scans
    given are left as they were."""
    from robust_tracker.bags.leader_replay import dropped_records
    from robust_tracker.bags.scan_replay import ScanRecord
    records = [ScanRecord(0.1 * k, (0.1 * k, 0.0, 0.0), np.full(360, 2.0), -math.pi, math.radians(1.0),
                          0.15, 8.0, math.pi) for k in range(20)]
    dropped = dropped_records(records, 0.3, seed=1)
    lost = np.array([np.isinf(r.ranges) for r in dropped])
    assert 0.27 < lost.mean() < 0.33
    assert all(np.all(r.ranges[~gone] == 2.0) for r, gone in zip(dropped, lost))
    assert all(np.all(r.ranges == 2.0) for r in records)                     # the originals kept
    assert [(r.stamp, r.ego_pose) for r in dropped] == [(r.stamp, r.ego_pose) for r in records]
    again = np.array([np.isinf(r.ranges) for r in dropped_records(records, 0.3, seed=1)])
    other = np.array([np.isinf(r.ranges) for r in dropped_records(records, 0.3, seed=2)])
    assert (again == lost).all() and not (other == lost).all()


def test_coarser_records_keep_the_beam_geometry():
    """leader_replay.coarser_records: every second beam keeps each kept beam's angle (so the
    returns land where they did), every second scan keeps the scans' stamps."""
    from robust_tracker.bags.leader_replay import coarser_records
    from robust_tracker.bags.scan_replay import ScanRecord
    ranges = np.arange(11, dtype=float) + 1.0
    records = [ScanRecord(0.1 * k, (0.0, 0.0, 0.0), ranges, -0.5, 0.1, 0.05, 20.0, 0.5) for k in range(5)]
    for phase in (0, 1):
        first = coarser_records(records, beam_step=2, phase=phase)[0]
        angles = first.angle_min + first.angle_increment * np.arange(first.ranges.size)
        np.testing.assert_allclose(angles, (-0.5 + 0.1 * np.arange(11))[phase::2])
        np.testing.assert_array_equal(first.ranges, ranges[phase::2])
        assert first.angle_max == pytest.approx(angles[-1])
    assert [r.stamp for r in coarser_records(records, scan_step=2, phase=1)] == pytest.approx([0.1, 0.3])
    assert [r.stamp for r in coarser_records(records)] == [r.stamp for r in records]
