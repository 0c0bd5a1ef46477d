"""tracker_node's navigation inputs over DDS against a test harness: a map-frame path waits for
a localisation, bad localisations are refused with the reason on /diagnostics, a map-frame path
without a localiser is refused as before, and without a scan the safety stop holds the robot."""
import math
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import PoseWithCovarianceStamped  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from robust_tracker.nodes.conversions import quaternion_from_yaw, seconds_to_stamp  # noqa: E402
from robust_tracker.nodes.tracker_node import frame_problem  # noqa: E402
from test_tracker_node import output, start_tracker, value_of, why  # noqa: E402,F401


def newest(h, key):
    """The value of ``key`` in the newest /diagnostics status that has it."""
    for status in reversed(h.diagnostics):
        value = value_of(status, key)
        if value is not None:
            return value
    return None


def state(h):
    return h.diagnostics[-1].message.split(';')[0] if h.diagnostics else None


def test_frame_problem_with_a_localisation_frame():
    assert frame_problem('map', 'odom', True, map_frame='map') is None
    assert frame_problem('odom', 'odom', True, map_frame='map') is None
    assert 'neither' in frame_problem('world', 'odom', True, map_frame='map')
    assert 'localization_topic' in frame_problem('map', 'odom', True)
    assert 'expected' in frame_problem('map', 'odom2', True, expected='odom', map_frame='map')


def test_map_path_waits_for_a_localisation_and_refuses_bad_ones(start_tracker):
    proc, h = start_tracker('-p', 'localization_topic:=localization')
    publisher = h.node.create_publisher(PoseWithCovarianceStamped, 'localization',
                                        qos_profile_sensor_data)

    def localise(stamp, pose):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = seconds_to_stamp(stamp)
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
        if math.isfinite(pose[2]):
            msg.pose.pose.orientation = quaternion_from_yaw(pose[2])
        else:
            msg.pose.pose.orientation.w = math.nan
        publisher.publish(msg)

    h.simulate = True
    h.publish_line(timed=False, frame='map')
    assert h.spin_until(lambda: state(h) == 'waiting_for_localization', 5.0), why(
        h, proc, 'no waiting_for_localization')
    h.spin_for(0.5)
    assert not h.moving(), why(h, proc, 'moved without a localisation')
    assert 'waiting for a localisation' in newest(h, 'stop reason')
    for stamp, pose, reason in ((h.now(), (1.0, 0.0, math.nan), 'NaN'),
                                (h.now() - 5.0, (1.0, 0.0, 0.0), 'stale')):
        localise(stamp, pose)
        assert h.spin_until(lambda: reason in (newest(h, 'last localization refused') or ''),
                            5.0), why(h, proc, 'no %s refusal' % reason)
        assert not h.moving()
    # a good one: the map->odom correction (1, 0, 0), and the path is tracked
    mark = time.monotonic()
    localise(h.now(), (h.pose[0] + 1.0, h.pose[1], h.pose[2]))
    assert h.spin_until(lambda: h.moving(mark), 5.0), why(h, proc, 'not moving once localised')
    # the diagnostics come at their own period, after the first command
    assert h.spin_until(lambda: newest(h, 'path tracked through the correction') == 'yes',
                        3.0), why(h, proc, 'the diagnostics never say the correction is used')
    assert float(newest(h, 'map->odom x [m]')) == pytest.approx(1.0, abs=0.02)
    localise(h.now() - 0.5, (1.0, 0.0, 0.0))
    assert h.spin_until(lambda: 'out of order' in (newest(h, 'last localization refused') or '')
                        or 'stale' in (newest(h, 'last localization refused') or ''), 5.0)
    assert proc.poll() is None and h.all_finite()
    assert 'not used' in output(proc)


def test_map_path_without_a_localiser_is_refused_with_the_reason(start_tracker):
    proc, h = start_tracker()
    h.publish_line(frame='map')
    assert h.spin_until(lambda: state(h) == 'rejected_path', 5.0), why(h, proc, 'not rejected')
    assert 'localization_topic' in newest(h, 'stop reason')
    assert not h.moving()


def test_safety_stop_holds_the_robot_without_a_scan(start_tracker):
    proc, h = start_tracker('-p', 'safety_scan_topic:=scan')
    h.simulate = True
    h.publish_line(timed=False)
    assert h.spin_until(lambda: state(h) == 'safety_stop', 5.0), why(h, proc, 'no safety_stop')
    assert 'scan stale: none' in newest(h, 'stop reason')
    h.spin_for(1.0)
    assert not h.moving() and proc.poll() is None
