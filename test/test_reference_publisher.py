"""reference_publisher over real DDS: a late-joining subscriber still gets the path
(transient-local), timed/untimed stamping, CSV input, and the one-line error exit."""
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from robust_tracker.processes import stop_process
from robust_tracker.nodes.conversions import path_to_trajectory, stamp_to_seconds
from robust_tracker.reference.trajectories import builtin_trajectory


@pytest.fixture
def start_publisher(ros_env):
    started = []

    def _start(*ros_args):
        proc = subprocess.Popen(
            [sys.executable, '-m', 'robust_tracker.nodes.reference_publisher', '--ros-args', *ros_args],
            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        started.append(proc)
        return proc

    yield _start
    for proc in started:
        stop_process(proc)


def wait_for_log(proc, text, timeout):
    """Read the child's output until a line holds ``text`` (True) or the timeout (False)."""
    import selectors
    selector = selectors.DefaultSelector()
    selector.register(proc.stdout, selectors.EVENT_READ)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if selector.select(timeout=0.1):
            line = proc.stdout.readline()
            if text in line:
                return True
            if not line and proc.poll() is not None:
                return False
    return False


def receive_path(context, timeout=10.0, count=1):
    """Subscribe now (a late joiner) and return the paths received within ``timeout``."""
    import rclpy
    from nav_msgs.msg import Path
    from rclpy.executors import SingleThreadedExecutor
    from robust_tracker.nodes.reference_publisher import PATH_QOS
    node = rclpy.create_node('late_subscriber', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received = []
    node.create_subscription(Path, 'path', lambda msg: received.append((time.monotonic(), msg)),
                             PATH_QOS)
    try:
        end = time.monotonic() + timeout
        while time.monotonic() < end and len(received) < count:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
    return received


def test_late_subscriber_gets_timed_path(start_publisher, ros_context):
    proc = start_publisher('-p', 'trajectory:=abrupt', '-p', 'start_delay:=2.0')
    assert wait_for_log(proc, 'published timed path', 10.0)
    published_at = time.time()
    time.sleep(0.5)             # the publication is over before the subscriber exists
    [(_, msg)] = receive_path(ros_context)
    reference = builtin_trajectory('abrupt')
    assert msg.header.frame_id == 'odom' and len(msg.poses) == len(reference)
    trajectory = path_to_trajectory(msg)
    assert trajectory.timed
    start = stamp_to_seconds(msg.header.stamp)
    # start = publication time + start_delay (same host clock); stamps = start + t
    assert start - published_at == pytest.approx(2.0, abs=0.5)
    np.testing.assert_allclose(trajectory.t - start, reference.t, atol=2e-6)
    np.testing.assert_allclose(trajectory.x, reference.x)
    assert proc.poll() is None


def test_untimed_csv_republished_with_same_stamps(start_publisher, ros_context, tmp_path):
    csv = tmp_path / 'square.csv'
    csv.write_text('t,x,y\n0,0,0\n1,1,0\n2,1,1\n3,0,1\n')
    proc = start_publisher('-p', 'trajectory_file:=%s' % csv, '-p', 'timed:=false',
                           '-p', 'frame_id:=map', '-p', 'republish_period:=0.2')
    assert wait_for_log(proc, 'published untimed path', 10.0)
    received = receive_path(ros_context, timeout=5.0, count=3)
    assert len(received) >= 3, 'republish_period did not republish'
    first = received[0][1]
    assert first.header.frame_id == 'map'
    assert all(p.header.stamp.sec == 0 and p.header.stamp.nanosec == 0 for p in first.poses)
    trajectory = path_to_trajectory(first)
    assert not trajectory.timed and trajectory.length == pytest.approx(3.0)
    assert all(m.header.stamp == first.header.stamp for _, m in received)
    yaws = [2.0 * math.atan2(p.pose.orientation.z, p.pose.orientation.w) for p in first.poses]
    assert yaws[1] == pytest.approx(math.pi / 4)      # mean of the adjacent directions


@pytest.mark.parametrize('args, words', [
    (('-p', 'trajectory:=spiral'), 'unknown trajectory'),
    (('-p', 'trajectory_file:=/nonexistent/ref.csv'), 'file not found'),
])
def test_bad_input_one_error_line_nonzero_exit(start_publisher, args, words):
    proc = start_publisher(*args)
    out, _ = proc.communicate(timeout=20)
    assert proc.returncode != 0
    assert words in out and 'Traceback' not in out
    assert len([line for line in out.splitlines() if 'ERROR' in line]) == 1, out
