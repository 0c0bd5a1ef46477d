"""bag_record / bag_play over real DDS (subprocesses), bag_report, and the tools' error exits."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from robust_tracker.bags import storage as bag_io
from robust_tracker.processes import EXECUTABLE_MODULES
from robust_tracker.bags.storage import BagReader, BagWriter

from test_bag_io import TS, T, _header, _pose, cdr, odometry, write_sample_bag

# The source node of the round trip: publishes odom, cmd_vel, scan and a latched path once the
# recorder is subscribed to each, and writes what it sent (rclpy's own serialization) as JSON.
PUBLISHER = textwrap.dedent('''
    import json, math, sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry, Path
    from sensor_msgs.msg import LaserScan

    rclpy.init()
    node = rclpy.create_node('source')
    pubs = {
        '/odom': node.create_publisher(Odometry, 'odom', 10),
        '/cmd_vel': node.create_publisher(Twist, 'cmd_vel', 10),
        '/scan': node.create_publisher(LaserScan, 'scan', 10),
        '/path': node.create_publisher(
            Path, 'path', QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)),
    }
    sent = {name: [] for name in pubs}
    def send(name, message):
        pubs[name].publish(message)
        sent[name].append(serialize_message(message).hex())
    deadline = time.monotonic() + 20.0
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        if time.monotonic() > deadline:
            sys.exit('no recorder')
        time.sleep(0.05)
    time.sleep(0.3)
    path = Path()
    path.header.frame_id = 'odom'
    for i in range(25):
        pose = PoseStamped()
        pose.header.stamp.sec = 100 + i
        pose.pose.position.x = 0.1 * i
        pose.pose.position.y = math.sin(0.1 * i)
        path.poses.append(pose)
    send('/path', path)
    for i in range(40):
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = 100 + i // 20, (i % 20) * 50000000
        odom.header.frame_id = 'odom'
        odom.pose.pose.position.x = 0.01 * i
        odom.pose.pose.orientation.w = 1.0
        send('/odom', odom)
        twist = Twist()
        twist.linear.x, twist.angular.z = 0.2 + 0.001 * i, -0.05 * i
        send('/cmd_vel', twist)
        if i % 2 == 0:
            scan = LaserScan()
            scan.angle_increment = math.pi / 180
            scan.range_max = 5.0
            scan.ranges = [float('inf') if (k + i) % 37 == 0 else 1.0 + 0.01 * k + 0.001 * i
                           for k in range(361)]
            send('/scan', scan)
        time.sleep(0.05)
    for publisher in pubs.values():
        publisher.wait_for_all_acked()
    print(json.dumps(sent))
    node.destroy_node()
    rclpy.shutdown()
''')


def _cli(executable, *args):
    return [sys.executable, '-m', EXECUTABLE_MODULES[executable]] + [str(a) for a in args]


class Proc:
    """A CLI in the background with its output in files (no pipe can fill up)."""

    def __init__(self, command, env, tmp_path, name, preexec_fn=None):
        self.out = tmp_path / ('%s.out' % name)
        self.err = tmp_path / ('%s.err' % name)
        with open(self.out, 'w') as out, open(self.err, 'w') as err:
            self.popen = subprocess.Popen(command, env=env, stdout=out, stderr=err,
                                          preexec_fn=preexec_fn)

    def stop(self, sig=signal.SIGINT, timeout=15):
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        return self.wait(timeout)

    def wait(self, timeout=30):
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise

    @property
    def stdout(self):
        return self.out.read_text()

    @property
    def stderr(self):
        return self.err.read_text()


def _run(command, env, timeout=60):
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)


def _by_topic(path, topics=None):
    with BagReader(path) as reader:
        got = {}
        for topic, stamp, data in reader.messages(topics):
            got.setdefault(topic, []).append((stamp, data))
        return got, reader.topics


def _canonical(data, msgtype):
    return bytes(TS.serialize_cdr(TS.deserialize_cdr(data, msgtype), msgtype))


def _assert_clean_exit(result_or_proc, code=0):
    stderr = result_or_proc.stderr
    returncode = getattr(result_or_proc, 'returncode', None)
    if returncode is None:
        returncode = result_or_proc.popen.returncode
    assert returncode == code, stderr
    assert 'Traceback' not in stderr


def test_record_play_record_round_trip(tmp_path, ros_env, procs):
    first, second = tmp_path / 'first', tmp_path / 'second'
    recorder = Proc(_cli('bag_record', '-o', first, '--progress-period', 1), ros_env, tmp_path, 'rec1')
    procs.append(recorder)
    script = tmp_path / 'source.py'
    script.write_text(PUBLISHER)
    source = _run([sys.executable, str(script)], ros_env)
    assert source.returncode == 0, source.stderr
    sent = {name: [bytes.fromhex(h) for h in values]
            for name, values in json.loads(source.stdout).items()}
    time.sleep(1.0)   # let the recorder's callbacks take what DDS delivered
    recorder.stop(signal.SIGINT)
    _assert_clean_exit(recorder)
    assert 'messages (' in recorder.stdout           # progress lines
    recorded, topics = _by_topic(first)
    assert set(recorded) == set(sent)
    for name in sent:
        # rclpy's serialize_message leaves alignment padding uninitialised while the wire carries
        # zeros, so compare the source's messages by content (canonical rosbags re-serialization)
        msgtype = topics[name].msgtype
        assert [_canonical(data, msgtype) for _, data in recorded[name]] == \
            [_canonical(data, msgtype) for data in sent[name]], name
    assert topics['/path'].latched and not topics['/odom'].latched   # the offered QoS was kept

    # replay it (4x) into a second recorder, stopped with SIGTERM this time
    recorder2 = Proc(_cli('bag_record', '-o', second, '--topics', 'odom', 'cmd_vel', 'path', 'scan'),
                     ros_env, tmp_path, 'rec2')
    procs.append(recorder2)
    player = _run(_cli('bag_play', first, '--rate', 4, '--wait-for-subscribers', 15), ros_env)
    _assert_clean_exit(player)
    assert 'published %d messages' % sum(len(v) for v in sent.values()) in player.stdout
    time.sleep(1.0)   # let the recorder's callbacks take what DDS delivered
    recorder2.stop(signal.SIGTERM)
    _assert_clean_exit(recorder2)
    replayed, topics2 = _by_topic(second)
    assert {n: t.msgtype for n, t in topics2.items()} == {n: t.msgtype for n, t in topics.items()}
    for name in sent:
        assert [data for _, data in replayed[name]] == [data for _, data in recorded[name]], name
    assert topics2['/path'].latched
    # original timing at 4x: the odometry spans a quarter of the recorded span
    span = (recorded['/odom'][-1][0] - recorded['/odom'][0][0]) * 1e-9
    span2 = (replayed['/odom'][-1][0] - replayed['/odom'][0][0]) * 1e-9
    assert span > 1.5
    assert span2 == pytest.approx(span / 4, abs=0.2)


def test_real_neato_bag_plays_with_remap_and_clock(tmp_path, ros_env, procs, neato_bag):
    source = neato_bag('drive_square')
    out = tmp_path / 'neato'
    recorder = Proc(_cli('bag_record', '-o', out, '--topics', '/neato/odom', '/scan', '/clock',
                         '--progress-period', 0), ros_env, tmp_path, 'rec')
    procs.append(recorder)
    player = _run(_cli('bag_play', source, '--rate', 25, '--remap', '/odom:=/neato/odom',
                       '--clock', 50, '--wait-for-subscribers', 15), ros_env)
    _assert_clean_exit(player)
    warnings = [line for line in player.stderr.splitlines() if line.strip()]
    assert len(warnings) == 1 and 'warning' in warnings[0]
    assert 'neato2_interfaces/msg/Accel' in warnings[0] and '/bump' in warnings[0]
    time.sleep(1.0)   # let the recorder's callbacks take what DDS delivered
    recorder.stop()
    _assert_clean_exit(recorder)
    original, info = _by_topic(source, ['/odom', '/scan'])
    replayed, _ = _by_topic(out)
    assert len(replayed['/neato/odom']) == info['/odom'].count == 194
    assert len(replayed['/scan']) == info['/scan'].count == 185
    assert [d for _, d in replayed['/neato/odom']] == [d for _, d in original['/odom']]
    assert [d for _, d in replayed['/scan']] == [d for _, d in original['/scan']]
    # /clock carried the bag's time, monotonically, at about 50 Hz of wall time
    with BagReader(out) as reader:
        clocks = [m.clock.sec + m.clock.nanosec * 1e-9 for _, _, m in reader.decoded(['/clock'])]
    with BagReader(source) as reader:
        start, end = reader.start_ns * 1e-9, reader.end_ns * 1e-9
    assert len(clocks) >= 40
    assert np.all(np.diff(clocks) >= 0)
    assert start - 1e-6 <= clocks[0] < start + 5.0 and end - 5.0 < clocks[-1] < end + 2.0


def test_loop_and_start_offset(tmp_path, ros_env, procs):
    bag = tmp_path / 'short'
    start = 1_700_000_000 * 10**9
    with BagWriter(bag) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
        for i in range(20):
            ns = start + i * 50_000_000
            writer.write('/odom', ns, cdr(odometry(ns, 0.1 * i, 0.0, 0.0)))
    with BagReader(bag) as reader:
        tail = [d for _, t, d in reader.messages() if t >= start + 500_000_000]
    assert len(tail) == 10
    out = tmp_path / 'looped'
    recorder = Proc(_cli('bag_record', '-o', out, '--topics', 'odom', '--duration', 6,
                         '--progress-period', 0), ros_env, tmp_path, 'rec')
    player = Proc(_cli('bag_play', bag, '--loop', '--start-offset', 0.5, '--rate', 2,
                       '--wait-for-subscribers', 15), ros_env, tmp_path, 'play')
    procs.extend([recorder, player])
    recorder.wait(30)
    _assert_clean_exit(recorder)
    assert player.popen.poll() is None          # still looping
    player.stop(signal.SIGINT)
    _assert_clean_exit(player)
    got, _ = _by_topic(out)
    sequence = [d for _, d in got['/odom']]
    assert len(sequence) > 2 * len(tail)
    repeated = (tail * (len(sequence) // len(tail) + 1))[:len(sequence)]
    assert sequence == repeated


def _png_ok(path):
    import matplotlib.image
    assert path.is_file() and path.stat().st_size > 5000
    pixels = matplotlib.image.imread(str(path))
    assert pixels.ndim == 3 and pixels.shape[0] > 200 and float(np.std(pixels)) > 0.01


def test_report_neato_bag_draws_odometry(tmp_path, ros_env, neato_bag):
    out = tmp_path / 'report'
    result = _run(_cli('bag_report', neato_bag('drive_square'), '--output', out), ros_env)
    _assert_clean_exit(result)
    assert 'metrics need a path' in result.stdout
    assert 'odom_samples                 194' in result.stdout
    _png_ok(out / 'xy_plane.png')
    _png_ok(out / 'xy_time.png')
    assert not (out / 'error.png').exists()


OFFSET = 0.03   # m, the synthetic robot runs this far to the left of its reference


def _write_run_bag(bag, delay=0.0, tracker_errors=False):
    """Reference x = 0.01 k, y = 0 at t0 + 0.05 k s (k = 0..200: 2 m in 10 s), latched.

    The robot follows it 30 mm to its left, ``delay`` seconds late, as the tracker does when it
    accepts a path whose first stamp is already past (it shifts the path to start then); with
    ``tracker_errors`` the bag has the tracker's tracking_error from that acceptance on.
    Returns (t0 [ns], distances written on leader_distance).
    """
    t0 = 1_700_000_000 * 10**9
    delay_ns = int(delay * 1e9)
    with BagWriter(bag) as writer:
        writer.add_topic('/path', 'nav_msgs/msg/Path', [bag_io.make_qos(1, 1, 1, 1)])
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
        writer.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist')
        writer.add_topic('/leader_distance', 'std_msgs/msg/Float64')
        if tracker_errors:
            writer.add_topic('/tracking_error', 'geometry_msgs/msg/Vector3Stamped')
        poses = [T['geometry_msgs/msg/PoseStamped'](header=_header(t0 + k * 50_000_000),
                                                    pose=_pose(0.01 * k, 0.0, 0.0))
                 for k in range(201)]
        writer.write('/path', t0 - 10**8, cdr(T['nav_msgs/msg/Path'](header=_header(t0),
                                                                    poses=poses)))
        distances = []
        for k in range(101 + int(round(delay * 10))):
            ns = t0 + k * 100_000_000
            x = min(max(0.2 * (ns - t0 - delay_ns) * 1e-9, 0.0), 2.0)
            writer.write('/odom', ns, cdr(odometry(ns, x, OFFSET, 0.0)))
            twist = T['geometry_msgs/msg/Twist'](
                linear=T['geometry_msgs/msg/Vector3'](x=0.2 + 0.001 * k, y=0.0, z=0.0),
                angular=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=-0.3))
            writer.write('/cmd_vel', ns, cdr(twist))
            distances.append(1.0 + 0.2 * np.sin(0.3 * k))
            writer.write('/leader_distance', ns,
                         cdr(T['std_msgs/msg/Float64'](data=distances[-1])))
            if tracker_errors and ns >= t0 + delay_ns:
                error = T['geometry_msgs/msg/Vector3Stamped'](
                    header=_header(ns), vector=T['geometry_msgs/msg/Vector3'](x=OFFSET, y=OFFSET,
                                                                            z=0.0))
                writer.write('/tracking_error', ns, cdr(error))
    return t0, distances


def test_report_synthetic_run_metrics(tmp_path, ros_env):
    bag = tmp_path / 'run'
    _, distances = _write_run_bag(bag)
    out = tmp_path / 'figures'
    result = _run(_cli('bag_report', bag, '--output', out, '--json', '--goal-tolerance', 0.1),
                  ros_env)
    _assert_clean_exit(result)
    report = json.loads(result.stdout)
    assert report['timed'] is True and report['samples'] == 101
    assert report['rms_position_error_m'] == pytest.approx(OFFSET, abs=1e-6)
    assert report['max_position_error_m'] == pytest.approx(OFFSET, abs=1e-6)
    assert report['max_cross_track_error_m'] == pytest.approx(OFFSET, abs=1e-6)
    assert report['final_position_error_m'] == pytest.approx(OFFSET, abs=1e-6)
    # within 100 mm of the goal (2, 0) once |x - 2| <= sqrt(0.1^2 - 0.03^2) = 95.4 mm: t >= 9.6 s
    assert report['goal_reached'] and report['time_to_goal_s'] == pytest.approx(9.6, abs=0.01)
    assert report['goal_tolerance_m'] == 0.1
    assert report['max_abs_v'] == pytest.approx(0.3) and report['max_abs_w'] == pytest.approx(0.3)
    assert report['distance_topic'] == '/leader_distance'
    assert report['min_leader_distance_m'] == pytest.approx(min(distances))
    for name in ('xy_plane.png', 'xy_time.png', 'error.png', 'distance.png'):
        _png_ok(out / name)
        assert str(out / name) in report['figures']
    # text mode prints the evaluator's lines
    text = _run(_cli('bag_report', bag, '--output', out), ros_env)
    _assert_clean_exit(text)
    assert 'rms_position_error_m         0.0300' in text.stdout


def test_report_aligns_a_shifted_path_like_the_tracker(tmp_path):
    from robust_tracker.bags import report as bag_report
    bag = tmp_path / 'late'
    t0, _ = _write_run_bag(bag, delay=2.0, tracker_errors=True)
    with BagReader(bag) as reader:
        data = bag_report.read_run(reader)
    assert data.error_topic == '/tracking_error' and abs(data.clock_offset) < 1e-9
    metrics, trajectory, start, note = bag_report.run_metrics(data, goal_tolerance=0.1)
    assert note is None and start == pytest.approx(t0 * 1e-9 + 2.0)
    assert trajectory.t[0] == 0.0 and trajectory.duration == pytest.approx(10.0)
    assert metrics['samples'] == 101
    assert metrics['rms_position_error_m'] == pytest.approx(OFFSET, abs=1e-6)
    assert metrics['time_to_goal_s'] == pytest.approx(9.6, abs=0.01)
    # without the tracker's acceptance time the path is taken at its stamps: 2 s = 0.4 m behind
    data.error_t = None
    late, _, start, _ = bag_report.run_metrics(data, goal_tolerance=0.1)
    assert start == pytest.approx(t0 * 1e-9)
    assert late['max_position_error_m'] > 0.35
    figures = bag_report.draw_figures(data, trajectory, start, tmp_path / 'figures', 'late')
    assert [os.path.basename(f) for f in figures] == ['xy_plane.png', 'xy_time.png', 'error.png',
                                                      'distance.png']


def _assert_one_error_line(result, *fragments):
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert 'Traceback' not in result.stderr and 'error' in lines[0]
    for fragment in fragments:
        assert fragment in lines[0]


def test_error_exits(tmp_path, ros_env):
    missing = tmp_path / 'missing'
    _assert_one_error_line(_run(_cli('bag_play', missing), ros_env), 'no such bag')
    _assert_one_error_line(_run(_cli('bag_report', missing), ros_env), 'no such bag')

    broken = tmp_path / 'broken'
    write_sample_bag(broken)
    (storage,) = broken.glob('*.mcap')
    os.truncate(storage, storage.stat().st_size // 2)
    _assert_one_error_line(_run(_cli('bag_play', broken), ros_env), str(broken))
    _assert_one_error_line(_run(_cli('bag_report', broken), ros_env), str(broken))

    garbled = tmp_path / 'garbled'
    write_sample_bag(garbled)
    (garbled / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: [9\n')
    _assert_one_error_line(_run(_cli('bag_report', garbled), ros_env), 'metadata.yaml')

    good = tmp_path / 'good'
    write_sample_bag(good)
    _assert_one_error_line(_run(_cli('bag_record', '-o', good, '--duration', 1), ros_env),
                           'exists')
    _assert_one_error_line(_run(_cli('bag_play', good, '--remap', 'odom-new'), ros_env),
                           'OLD:=NEW')


# issue 25: a numeric option that is NaN, inf, out of range or beyond the bag is one line and
# exit 2 before anything starts (bag_play --start-offset nan was a ValueError from the player
# thread; bag_record --duration inf an OverflowError traceback, 9e9 a recorder deaf to SIGINT)
@pytest.mark.parametrize('tool, option, value, fragment', [
    ('bag_play', '--start-offset', 'nan', 'must be a finite number'),
    ('bag_play', '--start-offset', 'inf', 'must be a finite number'),
    ('bag_play', '--start-offset', '-1', '>= 0 s'),
    ('bag_play', '--start-offset', '5', 'beyond the end'),      # the sample bag lasts 2 s
    ('bag_play', '--rate', 'inf', 'must be a finite number'),
    ('bag_play', '--rate', '0', '> 0'),
    ('bag_play', '--clock', 'nan', 'must be a finite number'),
    ('bag_play', '--wait-for-subscribers', 'nan', 'must be a finite number'),
    ('bag_play', '--wait-for-subscribers', '-1', '>= 0 s'),
    ('bag_record', '--duration', 'inf', 'must be a finite number'),
    ('bag_record', '--duration', '1e300', 'at most 1e+09 s'),
    ('bag_record', '--progress-period', 'nan', 'must be a finite number'),
    ('bag_record', '--progress-period', '-1', '>= 0 s'),
    ('bag_record', '--poll-period', 'inf', 'must be a finite number'),
    ('bag_report', '--goal-tolerance', 'nan', 'must be a finite number'),
    ('bag_report', '--goal-tolerance', 'abc', 'must be a number')])
def test_bad_numeric_options_are_one_line(tmp_path, capsys, tool, option, value, fragment):
    from robust_tracker.bags import play, record, report
    bag = tmp_path / 'bag'
    if tool == 'bag_record':
        code = _exit_code(record.main, ['bag_record', '-o', str(bag), '--topics', '/x', option,
                                        value])
    else:
        write_sample_bag(bag)
        if tool == 'bag_play':
            code = _exit_code(play.main, ['bag_play', str(bag), option, value])
        else:
            code = _exit_code(lambda args: report.report(args)[0], [str(bag), option, value])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith('%s: error: ' % tool) and fragment in lines[0], lines[0]
    assert option in lines[0] and 'Traceback' not in err
    if tool == 'bag_record':
        assert not bag.exists()


def _exit_code(function, args):
    try:
        return function(args)
    except SystemExit as stop:       # argparse's own conversions exit through the parser
        return stop.code


def test_error_exits_unknown_types(ros_env, neato_bag):
    neato = neato_bag('drive_square')
    _assert_one_error_line(_run(_cli('bag_play', neato, '--topics', '/accel', '/bump'), ros_env),
                           'neato2_interfaces/msg/Accel')
    _assert_one_error_line(_run(_cli('bag_report', neato, '--odom-topic', '/accel'), ros_env),
                           'neato2_interfaces/msg/Accel')


def _write_convoy_bag(bag, switch=False):
    """Three robots 1 m apart driving +x at 0.2 m/s, then 0.3 m/s from 10 s (robot_0's path
    has the step; the followers' spacing swells by up to 0.1 m and 0.05 m after it);
    robot_k (k >= 1) estimates robot_{k-1} 3 cm off its centre, robot_2 for 1 s on robot_0
    with ``switch``. Returns the follow distance's peak errors of the two followers."""
    t0 = 1_700_000_000 * 10**9
    rate = 20
    times = np.arange(0, 20 * rate + 1) / rate
    speed = np.where(times < 10.0, 0.2, 0.3)
    lead = 2.0 + np.concatenate([[0.0], np.cumsum(speed[1:] / rate)])
    swell = [0.1 * np.exp(-((times - 12.0) / 1.5) ** 2), 0.05 * np.exp(-((times - 13.0) / 1.5) ** 2)]
    xs = [lead, lead - 1.0 - swell[0]]
    xs.append(xs[1] - 1.0 - swell[1])
    with BagWriter(bag) as writer:
        writer.add_topic('/robot_0/path', 'nav_msgs/msg/Path', [bag_io.make_qos(1, 1, 1, 1)])
        for k in range(3):
            writer.add_topic('/robot_%d/ground_truth' % k, 'nav_msgs/msg/Odometry')
            if k:
                writer.add_topic('/robot_%d/leader_pose' % k, 'geometry_msgs/msg/PointStamped')
        poses = [T['geometry_msgs/msg/PoseStamped'](header=_header(t0 + int(t * 1e9)),
                                                    pose=_pose(x, 0.0, 0.0))
                 for t, x in zip(times, lead)]
        writer.write('/robot_0/path', t0 - 10**8,
                     cdr(T['nav_msgs/msg/Path'](header=_header(t0), poses=poses)))
        for i, t in enumerate(times):
            ns = t0 + int(round(t * 1e9))
            for k in range(3):
                writer.write('/robot_%d/ground_truth' % k, ns, cdr(odometry(ns, xs[k][i], 0.0, 0.0)))
                if k and i % 2 == 0:
                    seen = 0 if (switch and k == 2 and 100 <= i < 120) else k - 1
                    point = T['geometry_msgs/msg/PointStamped'](
                        header=_header(ns), point=T['geometry_msgs/msg/Point'](
                            x=xs[seen][i] - 0.03, y=0.0, z=0.0))
                    writer.write('/robot_%d/leader_pose' % k, ns, cdr(point))
    return 0.1, 0.05


@pytest.mark.parametrize('switch', [False, True])
def test_report_of_a_convoy_bag_gives_the_convoy_figures(tmp_path, ros_env, switch):
    bag, out = tmp_path / 'convoy', tmp_path / 'report'
    peak1, peak2 = _write_convoy_bag(bag, switch)
    result = _run(_cli('bag_report', bag, '--output', out, '--json'), ros_env)
    _assert_clean_exit(result)
    report = json.loads(result.stdout)
    convoy = report['convoy']
    assert convoy['speed_step_s'] == pytest.approx(10.0, abs=0.06)
    first, second = convoy['followers']
    assert (first['name'], first['predecessor'], second['name']) == ('robot_1', 'robot_0', 'robot_2')
    assert first['spacing_max_m'] == pytest.approx(1.0 + peak1, abs=2e-3)
    assert first['peak_error_after_step_m'] == pytest.approx(peak1, abs=2e-3)
    assert second['string_stability_ratio'] == pytest.approx(peak2 / peak1, abs=0.02)
    assert first['wrong_target_scans'] == 0
    assert second['wrong_target_scans'] == (10 if switch else 0)
    for name in ('convoy_xy_plane.png', 'convoy_spacing.png'):
        assert str(out / name) in report['figures']
        _png_ok(out / name)
    text = _run(_cli('bag_report', bag, '--output', out), ros_env)
    _assert_clean_exit(text)
    assert 'robot_2    behind robot_1' in text.stdout and 'string stability' in text.stdout
