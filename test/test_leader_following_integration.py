"""Leader-robot following end to end (seed paper Sect. 6.1, Fig. 13): the three real processes
``pioneer_sim_node`` (follower + a leader driving a built-in trajectory, the follower's laser),
``leader_follower_node`` (laser -> leader track -> reference) and ``tracker_node`` (the H-infinity
tracker, its ``path`` remapped to ``leader_reference``) over DDS, with a test-side node recording
the ground truth of both robots.

"Distance" here is the Euclidean distance between the two robots' true centres (``ground_truth``
and ``leader/odom``): the "relative distance between the leader and the follower robot" of
Fig. 13b, which the laser measures. The node keeps ``follow_distance`` of *arc length along the
leader's track*; on the leader's curves the chord is shorter than the arc (1 m of arc on the
figure eight's tightest ~1.1 m radius is a 0.96 m chord), which the +-0.15 m band absorbs.
"""
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from robust_tracker.processes import stop_process  # noqa: E402

FOLLOW_DISTANCE = 1.0       # m, config/leader_follower.yaml reference.follow_distance
BAND = 0.15                 # m, settled |distance - FOLLOW_DISTANCE|
LEADER = 'circle'           # config/trajectories.yaml: radius 1 m at 0.3 m/s, one lap in 21 s
START_DELAY = 1.0           # s before the leader drives
FOLLOW_TIME = 18.0          # s after the follower starts: the leader vanishes then, still driving
SETTLE_TIME = 9.0           # s after the follower starts before the band is asserted
STOP_TIMEOUT = 6.0          # s from leader_visible=false to the follower standing still
START_TIMEOUT = 25.0        # s, processes start + DDS discovery


def _yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


@pytest.fixture
def system(ros_env):
    """The three processes and a recording test node; everything cleaned up afterwards."""
    import rclpy
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry, Path
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Float64
    from robust_tracker.nodes.leader_follower_node import PATH_QOS

    commands = {
        'sim': ['robust_tracker.nodes.pioneer_sim_node', '-p', 'leader_mode:=trajectory',
                '-p', 'leader_trajectory:=%s' % LEADER, '-p', 'leader_start_delay:=%.1f' % START_DELAY,
                '-p', 'seed:=7'],
        'follower': ['robust_tracker.nodes.leader_follower_node'],
        'tracker': ['robust_tracker.nodes.tracker_node', '-r', 'path:=leader_reference',
                    '-p', 'shutdown_ack_timeout:=0.2'],
    }
    procs = {}
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('leader_following_test_%d' % os.getpid(), context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    rec = {'truth': [], 'leader': [], 'cmd': [], 'distance': [], 'paths': []}

    def odom_to(key):
        def callback(msg):
            p = msg.pose.pose
            rec[key].append((_seconds(msg.header.stamp), p.position.x, p.position.y,
                             _yaw(p.orientation)))
        return callback

    node.create_subscription(Odometry, 'ground_truth', odom_to('truth'), qos_profile_sensor_data)
    node.create_subscription(Odometry, 'leader/odom', odom_to('leader'), qos_profile_sensor_data)
    node.create_subscription(Twist, 'cmd_vel', lambda m: rec['cmd'].append(
        (time.monotonic(), m.linear.x, m.angular.z)), 50)
    node.create_subscription(Float64, 'leader_distance', lambda m: rec['distance'].append(
        (time.monotonic(), m.data)), 50)
    node.create_subscription(Path, 'leader_reference', lambda m: rec['paths'].append(
        (time.monotonic(), len(m.poses))), PATH_QOS)

    class System:
        pass

    sys_ = System()
    sys_.node, sys_.executor, sys_.rec, sys_.procs = node, executor, rec, procs

    def spin_until(predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
            if predicate():
                return True
        return False

    def logs():
        text = []
        for name, proc in procs.items():
            stop_process(proc)
            text.append('--- %s ---\n%s' % (name, proc.stdout.read()[-4000:]))
        return '\n'.join(text)

    sys_.spin_until, sys_.logs = spin_until, logs
    try:
        # the tracker first, so it is already listening when the first reference comes
        for name in ('tracker', 'follower', 'sim'):
            module, *args = commands[name]
            procs[name] = subprocess.Popen(
                [sys.executable, '-m', module, '--ros-args', *args], env=ros_env,
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        yield sys_
    finally:
        for proc in procs.values():
            stop_process(proc)
            if proc.stdout:
                proc.stdout.close()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def true_distances(rec):
    """(stamp, Euclidean distance between the true robot centres) at the follower's stamps,
    the leader's pose interpolated to them."""
    truth = np.array(rec['truth'])
    leader = np.array(rec['leader'])
    t = truth[:, 0]
    ok = (t >= leader[0, 0]) & (t <= leader[-1, 0])
    lx = np.interp(t[ok], leader[:, 0], leader[:, 1])
    ly = np.interp(t[ok], leader[:, 0], leader[:, 2])
    return t[ok], np.hypot(lx - truth[ok, 1], ly - truth[ok, 2])


def test_follower_keeps_the_distance_then_stops_when_the_leader_vanishes(system):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    rec = system.rec
    assert system.spin_until(lambda: len(rec['truth']) > 5 and len(rec['leader']) > 5
                             and len(rec['cmd']) > 2, START_TIMEOUT), \
        'system did not come up\n' + system.logs()
    start = rec['leader'][0][0]           # the simulation's first stamp
    leader_starts = start + START_DELAY
    # the follower's clock starts when it first moves: it waits for the gap to open (about 1 s), and
    # on a loaded machine DDS discovery has given tracker_node its first odometry 2.6 s after the
    # leader started
    x0, y0 = rec['truth'][0][1:3]

    def follower_moved():
        return math.hypot(rec['truth'][-1][1] - x0, rec['truth'][-1][2] - y0) > 0.01

    assert system.spin_until(follower_moved, START_DELAY + START_TIMEOUT), \
        'the follower never moved\n' + system.logs()
    follower_starts = max(leader_starts, rec['truth'][-1][0])
    system.spin_until(lambda: rec['truth'][-1][0] > follower_starts + FOLLOW_TIME, FOLLOW_TIME + 10.0)
    assert rec['truth'][-1][0] > follower_starts + FOLLOW_TIME, 'simulation stalled\n' + system.logs()

    stamps, distance = true_distances(rec)
    truth = np.array(rec['truth'])
    window = truth[truth[:, 0] >= follower_starts + SETTLE_TIME]
    travelled = float(np.sum(np.hypot(np.diff(window[:, 1]), np.diff(window[:, 2]))))
    settled = stamps >= follower_starts + SETTLE_TIME
    error = distance[settled] - FOLLOW_DISTANCE
    print('\nfollower started %.2f s after the leader, drove %.2f m while settled; settled (%d samples '
          'over %.1f s): distance %.3f..%.3f m, mean error %+.3f m, RMS %.3f m, max |error| %.3f m'
          % (follower_starts - leader_starts, travelled, error.size, stamps[settled][-1] - stamps[settled][0],
             distance[settled].min(), distance[settled].max(), error.mean(),
             math.sqrt(float(np.mean(error ** 2))), np.abs(error).max()))
    # the leader drives 0.3 m/s: so must the follower
    assert travelled > 0.8 * 0.3 * (FOLLOW_TIME - SETTLE_TIME), \
        'the follower did not follow\n' + system.logs()
    assert error.size > 100
    assert np.abs(error).max() <= BAND, (
        'distance left %g +- %g m: %.3f..%.3f m\n%s' % (
            FOLLOW_DISTANCE, BAND, distance[settled].min(), distance[settled].max(), system.logs()))
    # the node's own estimate of the distance agrees with the truth
    estimates = np.array([d for _, d in rec['distance'][-50:]])
    assert estimates.size and abs(float(np.median(estimates)) - float(np.median(distance[-50:]))) < 0.1

    # the leader vanishes from the scan: LOST after lost_timeout, empty path, the follower stops
    client = AsyncParameterClient(system.node, 'pioneer_sim_node')
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters([Parameter('leader_visible', value=False)])
    system.executor.spin_until_future_complete(future, timeout_sec=10.0)
    assert future.done() and future.result().results[0].successful
    vanished = time.monotonic()
    vanished_stamp = rec['truth'][-1][0]

    def standing():
        recent = [c for c in rec['cmd'] if c[0] > vanished]
        return len(recent) >= 5 and all(v == 0.0 and w == 0.0 for _, v, w in recent[-5:])

    assert system.spin_until(standing, STOP_TIMEOUT), \
        'follower still commanded after the leader vanished\n' + system.logs()
    zero_after = next(t for t, v, w in rec['cmd'] if t > vanished and v == 0.0 and w == 0.0) - vanished
    assert any(t > vanished and n == 0 for t, n in rec['paths']), 'no empty path published'
    # ... and the robot itself comes to rest (velocity lag of the base)
    def at_rest():
        recent = [r for r in rec['truth'] if r[0] > rec['truth'][-1][0] - 0.5]
        return len(recent) >= 5 and math.hypot(recent[-1][1] - recent[0][1],
                                                recent[-1][2] - recent[0][2]) < 0.005
    assert system.spin_until(at_rest, 5.0), 'ground truth still moving\n' + system.logs()
    print('leader vanished: zero command after %.2f s, robot at rest %.2f s after it'
          % (zero_after, rec['truth'][-1][0] - vanished_stamp))
