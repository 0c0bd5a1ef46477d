"""bag_io without ROS: mcap v9 writing, reading back, QoS metadata, real sqlite3 bags, bad bags."""
import os
import shutil

import numpy as np
import pytest
from ruamel.yaml import YAML

from robust_tracker.bags import storage as bag_io
from robust_tracker.bags.storage import BagError, BagReader, BagWriter

TS = bag_io.jazzy_typestore()
T = TS.types


def _stamp(ns):
    return T['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ns, frame='odom'):
    return T['std_msgs/msg/Header'](stamp=_stamp(ns), frame_id=frame)


def _pose(x, y, yaw):
    return T['geometry_msgs/msg/Pose'](
        position=T['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
        orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=np.sin(yaw / 2),
                                                      w=np.cos(yaw / 2)))


def _vector(x, y, z):
    return T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)


def _twist(v, w):
    return T['geometry_msgs/msg/Twist'](linear=_vector(v, 0.0, 0.0), angular=_vector(0.0, 0.0, w))


def odometry(ns, x, y, yaw, v=0.2, w=0.1, covariance=None):
    covariance = np.arange(36.0) if covariance is None else covariance
    return T['nav_msgs/msg/Odometry'](
        header=_header(ns), child_frame_id='base_link',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=_pose(x, y, yaw),
                                                       covariance=covariance),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=_twist(v, w),
                                                         covariance=np.zeros(36)))


def path_message(ns, points):
    poses = [T['geometry_msgs/msg/PoseStamped'](header=_header(ns + i * 10**8),
                                                pose=_pose(px, py, 0.0))
             for i, (px, py) in enumerate(points)]
    return T['nav_msgs/msg/Path'](header=_header(ns), poses=poses)


def cdr(message):
    return bytes(TS.serialize_cdr(message, message.__msgtype__))


LATCHED = bag_io.make_qos('keep_last', 1, 'reliable', 'transient_local', 2**63 - 1, 2**63 - 1,
                          'automatic', 2**63 - 1)
VOLATILE = bag_io.make_qos(1, 10, 1, 2, 0, 0, 1, 0)
BEST_EFFORT = bag_io.make_qos(1, 5, 2, 2, 0, 0, 1, 0)


def write_sample_bag(path, n=40, start=1_700_000_000_000_000_000):
    """Odometry + Twist at 20 Hz and one latched Path; returns {topic: [cdr bytes...]}."""
    sent = {'/odom': [], '/cmd_vel': [], '/path': []}
    with BagWriter(path) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [VOLATILE])
        writer.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist', [BEST_EFFORT])
        writer.add_topic('/path', 'nav_msgs/msg/Path', [LATCHED])
        data = cdr(path_message(start, [(0.0, 0.0), (1.0, 0.0), (2.0, 1.0)]))
        writer.write('/path', start, data)
        sent['/path'].append(data)
        for i in range(n):
            ns = start + (i + 1) * 50_000_000
            data = cdr(odometry(ns, 0.01 * i, 0.02 * i, 0.001 * i))
            writer.write('/odom', ns, data)
            sent['/odom'].append(data)
            data = cdr(_twist(0.2 + 0.001 * i, -0.1))
            writer.write('/cmd_vel', ns + 1000, data)
            sent['/cmd_vel'].append(data)
        assert writer.counts == {'/odom': n, '/cmd_vel': n, '/path': 1}
    return sent


@pytest.fixture
def sample_bag(tmp_path):
    path = tmp_path / 'sample'
    return path, write_sample_bag(path)


def test_roundtrip_counts_and_contents(sample_bag):
    path, sent = sample_bag
    with BagReader(path) as reader:
        assert reader.storage == 'mcap' and reader.version == 9 and not reader.is_ros1
        topics = reader.topics
        assert {name: info.count for name, info in topics.items()} == {
            name: len(values) for name, values in sent.items()}
        assert topics['/odom'].msgtype == 'nav_msgs/msg/Odometry'
        assert all(info.decodable for info in topics.values())
        got = {name: [] for name in sent}
        stamps = []
        for topic, stamp, data in reader.messages():
            got[topic].append(data)
            stamps.append(stamp)
        assert got == sent
        assert stamps == sorted(stamps)
        assert reader.duration_s == pytest.approx(40 * 0.05 + 1e-6, abs=1e-6)
        # decoded contents equal what was written
        odoms = [m for t, _, m in reader.decoded(['/odom'])]
        assert len(odoms) == 40
        assert odoms[7].pose.pose.position.x == pytest.approx(0.07)
        assert odoms[7].pose.pose.position.y == pytest.approx(0.14)
        assert np.array_equal(odoms[7].pose.covariance, np.arange(36.0))
        (path_msg,) = [m for t, _, m in reader.decoded(['/path'])]
        assert [(p.pose.position.x, p.pose.position.y) for p in path_msg.poses] == [
            (0.0, 0.0), (1.0, 0.0), (2.0, 1.0)]
        assert reader.verify() == {name: len(values) for name, values in sent.items()}


def test_metadata_is_rosbag2_v9_mcap_with_qos(sample_bag):
    path, _ = sample_bag
    metadata = YAML(typ='safe').load((path / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    files = info['relative_file_paths']
    assert len(files) == 1 and files[0].endswith('.mcap') and (path / files[0]).is_file()
    assert info['message_count'] == 81
    by_name = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert by_name['/odom']['message_count'] == 40
    latched = by_name['/path']['topic_metadata']
    assert latched['type_description_hash'].startswith('RIHS01_')
    (profile,) = latched['offered_qos_profiles']   # v9: a YAML list with policy names
    assert profile['history'] == 'keep_last' and profile['depth'] == 1
    assert profile['reliability'] == 'reliable'
    assert profile['durability'] == 'transient_local'
    assert profile['liveliness'] == 'automatic'
    assert profile['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert by_name['/cmd_vel']['topic_metadata']['offered_qos_profiles'][0]['reliability'] == \
        'best_effort'
    # the mcap channel records carry the serialized profiles too (what rosbag2 reads)
    blob = (path / files[0]).read_bytes()
    assert b'offered_qos_profiles' in blob
    assert bag_io.dump_qos_profiles([LATCHED]).encode() in blob
    # and they come back through the reader
    with BagReader(path) as reader:
        assert reader.topics['/path'].qos == (LATCHED,)
        assert reader.topics['/path'].latched and not reader.topics['/odom'].latched


def test_qos_helpers():
    assert LATCHED == bag_io.make_qos(1, 1, 1, 1, (9223372036, 854775807), 2**63 - 1, 1,
                                      2**63 - 1)
    assert VOLATILE.deadline == (0, 0)
    assert bag_io.make_qos(1, 3, 1, 2, 1_500_000_000).deadline == (1, 500_000_000)
    text = bag_io.dump_qos_profiles([LATCHED, BEST_EFFORT])
    assert 'history: keep_last' in text and 'reliability: best_effort' in text
    assert bag_io.parse_qos_profiles(text) == [LATCHED, BEST_EFFORT]
    assert bag_io.parse_qos_profiles(bag_io.dump_qos_profiles([LATCHED], version=8)) == [LATCHED]
    assert bag_io.dump_qos_profiles([]) == ''
    with pytest.raises(BagError):
        bag_io.parse_qos_profiles('- history: [unclosed')
    qos = bag_io.playback_qos
    assert qos([LATCHED]) == bag_io.PlaybackQos('reliable', 'transient_local', 1)
    assert qos([VOLATILE]) == bag_io.PlaybackQos('reliable', 'volatile', 100)
    assert qos([BEST_EFFORT, BEST_EFFORT]).reliability == 'best_effort'
    assert qos([]) == bag_io.PlaybackQos('reliable', 'volatile', 100)
    # publishers that disagree: rosbag2's fallback (reliable, volatile)
    assert qos([LATCHED, BEST_EFFORT]) == bag_io.PlaybackQos('reliable', 'volatile', 100)
    assert qos([VOLATILE], default_depth=7).depth == 7


def test_real_neato_sqlite3_v5_bag(neato_bag):
    path = neato_bag('drive_square')
    with BagReader(path) as reader:
        assert reader.storage == 'sqlite3' and reader.version == 5
        topics = reader.topics
        assert topics['/odom'].msgtype == 'nav_msgs/msg/Odometry'
        assert topics['/odom'].count == 194 and topics['/scan'].count == 185
        assert not topics['/accel'].decodable   # neato2_interfaces: not in the typestore
        assert topics['/odom'].decodable and topics['/scan'].decodable
        assert topics['/tf_static'].latched and not topics['/odom'].latched
        # v5 stores QoS as integers in a YAML string; parsed to the same policies
        assert topics['/odom'].qos[0].reliability.name == 'RELIABLE'
        counts = reader.verify()
        assert counts['/odom'] == 194 and counts['/accel'] == 194
        assert sum(counts.values()) == reader.message_count
        odoms = [m for _, _, m in reader.decoded(['/odom'])]
        xs = np.array([m.pose.pose.position.x for m in odoms])
        assert np.all(np.isfinite(xs)) and np.ptp(xs) > 0.3   # it drives a square of ~1 m sides
        scans = [m for _, _, m in reader.decoded(['/scan'])]
        assert len(scans[0].ranges) == 361


def test_ros1_bag_is_converted_to_cdr(tmp_path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    noetic = get_typestore(Stores.ROS1_NOETIC)
    N = noetic.types
    message = N['nav_msgs/msg/Odometry'](
        header=N['std_msgs/msg/Header'](seq=9, stamp=N['builtin_interfaces/msg/Time'](
            sec=12, nanosec=34), frame_id='odom'),
        child_frame_id='base_link',
        pose=N['geometry_msgs/msg/PoseWithCovariance'](pose=N['geometry_msgs/msg/Pose'](
            position=N['geometry_msgs/msg/Point'](x=1.25, y=-0.5, z=0.0),
            orientation=N['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36)),
        twist=N['geometry_msgs/msg/TwistWithCovariance'](twist=N['geometry_msgs/msg/Twist'](
            linear=N['geometry_msgs/msg/Vector3'](x=0.3, y=0.0, z=0.0),
            angular=N['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.2)),
            covariance=np.zeros(36)))
    bag = tmp_path / 'old.bag'
    with Writer(bag) as writer:
        connection = writer.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=noetic,
                                           latching=1)
        writer.write(connection, 5 * 10**9, noetic.serialize_ros1(message, 'nav_msgs/msg/Odometry'))
    with BagReader(bag) as reader:
        assert reader.is_ros1 and reader.topics['/odom'].latched
        ((topic, stamp, data),) = list(reader.messages())
    assert topic == '/odom' and stamp == 5 * 10**9
    # the ROS 2 message: same fields, the header's seq dropped
    expected = odometry(12 * 10**9 + 34, 1.25, -0.5, 0.0, v=0.3, w=0.2, covariance=np.zeros(36))
    assert data == cdr(expected)
    assert reader_decoded(bag).pose.pose.position.x == 1.25


def reader_decoded(bag):
    with BagReader(bag) as reader:
        ((_, _, message),) = list(reader.decoded())
    return message


def _expect_bag_error(path, *fragments):
    with pytest.raises(BagError) as info:
        with BagReader(path) as reader:
            reader.verify()
    text = str(info.value)
    assert '\n' not in text and str(path) in text
    for fragment in fragments:
        assert fragment in text
    return text


def test_missing_and_not_a_bag(tmp_path):
    _expect_bag_error(tmp_path / 'nope', 'no such bag')
    empty = tmp_path / 'empty'
    empty.mkdir()
    _expect_bag_error(empty, 'no metadata.yaml')
    other = tmp_path / 'notes.txt'
    other.write_text('hello')
    _expect_bag_error(other, 'unrecognised bag format')


def test_truncated_mcap(sample_bag):
    path, _ = sample_bag
    (storage,) = path.glob('*.mcap')
    size = storage.stat().st_size
    os.truncate(storage, size // 2)
    _expect_bag_error(path)
    os.truncate(storage, 0)
    _expect_bag_error(path, 'empty')


def test_corrupted_mcap_chunk(sample_bag):
    path, _ = sample_bag
    (storage,) = path.glob('*.mcap')
    with open(storage, 'r+b') as handle:   # clobber the chunk record right after the header
        handle.seek(40)
        handle.write(b'\xff' * 64)
    _expect_bag_error(path)


def test_bad_metadata(sample_bag):
    path, _ = sample_bag
    metadata = path / 'metadata.yaml'
    good = metadata.read_text()
    metadata.write_bytes(b'\x89\xfe\x00garbage\xff' * 20)
    _expect_bag_error(path, 'metadata.yaml')
    metadata.write_text('rosbag2_bagfile_information: [unclosed\n')
    _expect_bag_error(path, 'malformed')
    metadata.write_text('something_else: 1\n')
    _expect_bag_error(path, 'rosbag2_bagfile_information')
    metadata.write_text(good.replace('version: 9', 'version: 42'))
    _expect_bag_error(path, 'version')
    metadata.write_text(good.replace('.mcap', '_gone.mcap'))
    _expect_bag_error(path, 'missing')
    metadata.write_text(good.replace('topics_with_message_count', 'topics_renamed'))
    _expect_bag_error(path)


def test_truncated_sqlite3_copy(tmp_path, neato_bag):
    source = neato_bag('drive_square')
    copy = tmp_path / 'drive_square'
    shutil.copytree(source, copy)
    (database,) = copy.glob('*.db3')
    os.chmod(database, 0o644)
    os.truncate(database, database.stat().st_size // 3)
    _expect_bag_error(copy)


def test_writer_errors(tmp_path, sample_bag):
    path, _ = sample_bag
    with pytest.raises(BagError, match='exists'):
        BagWriter(path)
    with pytest.raises(BagError, match='does not exist'):
        BagWriter(tmp_path / 'no' / 'such' / 'parent')
    with BagWriter(tmp_path / 'new') as writer:
        with pytest.raises(BagError, match='unknown'):
            writer.add_topic('/accel', 'neato2_interfaces/msg/Accel')
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
        with pytest.raises(BagError, match='twice'):
            writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
        with pytest.raises(BagError, match='not added'):
            writer.write('/scan', 1, b'\x00\x01\x00\x00')
    with BagReader(tmp_path / 'new') as reader:   # closed cleanly, even with no messages
        assert reader.message_count == 0 and list(reader.topics) == ['/odom']
        assert reader.start_ns == 0 and list(reader.messages()) == []
