"""Fault injection on bag_record and the bag readers (issue 12, item 5), over real DDS on loopback.

- a full disk (a file-size limit on the recorder, RLIMIT_FSIZE) gives a non-zero exit, one error
  line and no "wrote N messages";
- a recorder killed with SIGKILL leaves a bag that bag_report and bag_play read (recovered in
  place) with every message but those of its last 0.25 s, at 100 Hz and 1 kHz;
- bursts of small messages at 2 kHz and 10 kHz reach the bag complete and in order on a clean stop.

Plus the storage layer without ROS: flush, write failures, recovery of a cut file.
"""
import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from robust_tracker.bags import storage
from robust_tracker.bags.storage import BagError, BagReader, BagWriter
from test_bag_tools import Proc, _cli

TS = storage.jazzy_typestore()
FLOAT64 = 'std_msgs/msg/Float64'
# issue 25: a recorder killed with SIGKILL keeps every message but those of its last 0.25 s
# (record.flush_period 0.1 s plus what its executor had not yet taken)
KILL_LOSS = 0.25

# Publishes COUNT messages numbered 0..COUNT-1 on TOPIC at RATE Hz (Float64: data = i; Odometry:
# pose.position.x = i) once a subscriber matched, then prints {"sent": n, "times": [monotonic s]}.
SOURCE = textwrap.dedent('''
    import json, sys, time
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64

    kind, topic, rate, count, depth = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    rclpy.init()
    node = rclpy.create_node('fault_source')
    message_class = Float64 if kind == 'float' else Odometry
    publisher = node.create_publisher(message_class, topic, QoSProfile(depth=depth))
    deadline = time.monotonic() + 20.0
    while publisher.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            sys.exit('no recorder matched')
        time.sleep(0.02)
    time.sleep(0.5)
    message = message_class()
    times = []
    start = time.monotonic()
    for i in range(count):
        target = start + i / rate
        while time.monotonic() < target:
            pass
        if kind == 'float':
            message.data = float(i)
        else:
            message.header.stamp.sec, message.header.stamp.nanosec = 100 + i // 100, (i % 100) * 10000000
            message.header.frame_id = 'odom'
            message.pose.pose.position.x = float(i)
            message.pose.pose.orientation.w = 1.0
        publisher.publish(message)
        times.append(time.monotonic())
    publisher.wait_for_all_acked(Duration(seconds=5))
    print(json.dumps({'sent': count, 'seconds': times[-1] - start, 'times': times}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
''')


def _recorder(tmp_path, env, bag, topic, preexec_fn=None):
    """bag_record in the background, output in files."""
    return Proc(_cli('bag_record', '-o', bag, '--topics', topic, '--progress-period', 0), env,
                tmp_path, 'rec', preexec_fn=preexec_fn)


def _source(tmp_path, env, kind, topic, rate, count, depth=10):
    script = tmp_path / 'source.py'
    script.write_text(SOURCE)
    return subprocess.Popen([sys.executable, str(script), kind, topic, str(rate), str(count),
                             str(depth)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _finish(source, timeout=60):
    out, err = source.communicate(timeout=timeout)
    assert source.returncode == 0, err
    return json.loads(out)


def _numbers(bag, msgtype=FLOAT64):
    """The message numbers (Float64 data / odometry x) in the bag, in bag order."""
    with BagReader(bag) as reader:
        values = []
        for _, _, data in reader.messages():
            message = reader.deserialize(msgtype, data)
            values.append(message.data if msgtype == FLOAT64 else message.pose.pose.position.x)
    return np.array(values)


def _wait_for(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


# --------------------------------------------------------------------------------------------
# Over DDS
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize('rate, seconds', [(2000, 3.0), (10000, 2.0)])
def test_burst_of_small_messages_is_recorded_complete(tmp_path, ros_env, procs, rate, seconds):
    bag = tmp_path / 'burst'
    recorder = _recorder(tmp_path, ros_env, bag, '/burst')
    procs.append(recorder)
    count = int(rate * seconds)
    # the publisher keeps every message for reliable resends (a KEEP_LAST writer overwrites the
    # ones not yet acknowledged once the recorder lags by its depth), so what is measured is the
    # recorder
    sent = _finish(_source(tmp_path, ros_env, 'float', '/burst', rate, count, depth=count))
    assert sent['sent'] == count
    assert recorder.stop(signal.SIGINT, timeout=20) == 0, recorder.stderr   # at once: no grace period
    assert 'wrote %d messages' % count in recorder.stdout, (recorder.stdout, sent['seconds'])
    np.testing.assert_array_equal(_numbers(bag), np.arange(count))


def test_full_disk_is_a_failure_not_a_success(tmp_path, ros_env, procs):
    limit = 256 * 1024   # bytes the recorder may write into any one file

    def small_disk():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    bag = tmp_path / 'full'
    recorder = _recorder(tmp_path, ros_env, bag, '/burst', preexec_fn=small_disk)
    procs.append(recorder)
    source = _source(tmp_path, ros_env, 'float', '/burst', 2000, 8000)   # ~470 kB of records
    _finish(source)
    code = recorder.stop(signal.SIGINT, timeout=20)
    assert code != 0
    assert 'wrote' not in recorder.stdout, recorder.stdout
    stderr = recorder.stderr
    assert 'Traceback' not in stderr
    errors = [line for line in stderr.splitlines() if line.startswith('bag_record: error')]
    assert len(errors) == 1 and 'File too large' in errors[0], stderr
    assert not (bag / 'metadata.yaml').exists()   # never a bag that claims to be complete
    # what reached the disk before the limit is still readable, a gapless prefix
    numbers = _numbers(bag)
    assert numbers.size > 1000
    np.testing.assert_array_equal(numbers, np.arange(numbers.size))


def test_killed_recorder_leaves_a_bag_the_tools_read(tmp_path, ros_env, procs):
    bag = tmp_path / 'killed'
    recorder = _recorder(tmp_path, ros_env, bag, '/odom')
    procs.append(recorder)
    source = _source(tmp_path, ros_env, 'odom', '/odom', 100, 600)   # 6 s of odometry at 100 Hz
    assert _wait_for(lambda: 'subscribed to /odom' in recorder.stdout, 20), recorder.stdout
    time.sleep(4.0)   # about 3.5 s of messages, several flushes
    recorder.popen.send_signal(signal.SIGKILL)
    killed_at = time.monotonic()
    recorder.popen.wait(10)
    times = np.array(_finish(source)['times'])
    assert not (bag / 'metadata.yaml').exists()
    flushed = int(np.sum(times < killed_at - KILL_LOSS))   # issue 25: all but the last 0.25 s
    assert flushed > 100

    report = subprocess.run(_cli('bag_report', bag, '--json', '--output', tmp_path / 'figures'),
                            env=ros_env, capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    assert 'unfinished recording' in report.stderr and 'Traceback' not in report.stderr
    kept = json.loads(report.stdout)['odom_samples']
    assert flushed <= kept < len(times)
    numbers = _numbers(bag, 'nav_msgs/msg/Odometry')
    np.testing.assert_array_equal(numbers, np.arange(kept))   # a gapless prefix, in order

    play = subprocess.run(_cli('bag_play', bag, '--rate', 20, '--wait-for-subscribers', 0),
                          env=ros_env, capture_output=True, text=True, timeout=120)
    assert play.returncode == 0, play.stderr
    assert 'published %d messages' % kept in play.stdout
    assert 'unfinished' not in play.stderr          # recovered once, now an ordinary bag


def test_killed_recorder_at_1khz_loses_at_most_its_last_quarter_second(tmp_path, ros_env, procs):
    bag = tmp_path / 'killed_1khz'
    recorder = _recorder(tmp_path, ros_env, bag, '/fast')
    procs.append(recorder)
    source = _source(tmp_path, ros_env, 'float', '/fast', 1000, 4000)
    assert _wait_for(lambda: 'subscribed to /fast' in recorder.stdout, 20), recorder.stdout
    time.sleep(2.5)   # the source starts 0.5 s after it matched: 2 s of messages
    recorder.popen.send_signal(signal.SIGKILL)
    killed_at = time.monotonic()
    recorder.popen.wait(10)
    times = np.array(_finish(source)['times'])
    numbers = _numbers(bag)                       # recovered in place
    np.testing.assert_array_equal(numbers, np.arange(numbers.size))
    sent = int(np.sum(times < killed_at))
    assert 1000 < numbers.size <= sent
    lost = killed_at - times[numbers.size] if numbers.size < sent else 0.0
    assert lost <= KILL_LOSS, 'lost the last %.3f s before the kill' % lost


# --------------------------------------------------------------------------------------------
# Storage layer, no ROS
# --------------------------------------------------------------------------------------------

def _float(value):
    return bytes(TS.serialize_cdr(TS.types[FLOAT64](data=float(value)), FLOAT64))


_CHILD_WRITER = textwrap.dedent('''
    import os, sys
    from robust_tracker.bags.storage import BagWriter, jazzy_typestore
    ts = jazzy_typestore()
    writer = BagWriter(sys.argv[1])
    writer.add_topic('/x', 'std_msgs/msg/Float64')
    for i in range(int(sys.argv[2])):
        writer.write('/x', 1000 + i, bytes(ts.serialize_cdr(ts.types['std_msgs/msg/Float64'](data=float(i)), 'std_msgs/msg/Float64')))
        if (i + 1) % 250 == 0:
            writer.flush()
    os._exit(0)   # what SIGKILL leaves: no close, no metadata.yaml, Python buffers lost
''')


def _killed_writer(tmp_path, count):
    bag = tmp_path / 'cut'
    script = tmp_path / 'child.py'
    script.write_text(_CHILD_WRITER)
    subprocess.run([sys.executable, str(script), str(bag), str(count)], check=True, timeout=60,
                   cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return bag


def test_flushed_messages_survive_a_writer_that_never_closes(tmp_path):
    bag = _killed_writer(tmp_path, 1100)   # flushed at 250, 500, 750, 1000
    assert not (bag / 'metadata.yaml').exists()
    with BagReader(bag) as reader:
        assert reader.recovered is not None and reader.recovered.messages == 1000
        assert reader.message_count == 1000 and reader.verify() == {'/x': 1000}
    np.testing.assert_array_equal(_numbers(bag), np.arange(1000))
    with BagReader(bag) as reader:   # the repair is done once; now a normal bag
        assert reader.recovered is None and reader.message_count == 1000


def test_cut_mid_record_keeps_the_tail_and_the_complete_chunks(tmp_path):
    bag = _killed_writer(tmp_path, 1000)
    (mcap,) = bag.glob('*.mcap')
    size = mcap.stat().st_size
    with open(mcap, 'ab') as handle:
        handle.write(b'\x06' + (5000).to_bytes(8, 'little') + b'\x00' * 100)  # a chunk cut short
    with BagReader(bag) as reader:
        assert reader.recovered.tail_bytes == 109 and reader.message_count == 1000
    assert mcap.with_name(mcap.name + '.tail').stat().st_size == 109
    assert mcap.stat().st_size == size + 37 + 13     # the data end record and the footer


def test_recording_in_progress_is_not_repaired(tmp_path):
    bag = tmp_path / 'live'
    writer = BagWriter(bag)
    writer.add_topic('/x', FLOAT64)
    writer.write('/x', 1, _float(1))
    writer.flush()
    with pytest.raises(BagError, match='still being recorded'):
        BagReader(bag)
    writer.close()
    with BagReader(bag) as reader:
        assert reader.recovered is None and reader.message_count == 1


def test_write_failure_is_sticky_and_close_reports_it(tmp_path):
    bag = tmp_path / 'failing'
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    writer = BagWriter(bag)
    writer.add_topic('/x', FLOAT64)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, limit[1]))
    try:
        with pytest.raises(BagError, match='File too large'):
            for i in range(5000):
                writer.write('/x', i + 1, _float(i))
                writer.flush()
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
        signal.signal(signal.SIGXFSZ, previous)
    with pytest.raises(BagError, match='File too large'):
        writer.write('/x', 10**9, _float(0))
    with pytest.raises(BagError, match='File too large'):
        writer.close()
    assert not (bag / 'metadata.yaml').exists()
