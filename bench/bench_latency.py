"""Latency and CPU share of tracker_node through real DDS.

Starts ``python -m robust_tracker.nodes.tracker_node`` (TwistStamped commands, so each command carries
its publication time), publishes odometry at ``--rate`` Hz from a simulated unicycle driven by the
received commands (so the node keeps tracking a long timed line), and prints:

* odom -> cmd_vel [ms]: receipt time of each command minus the stamp of the newest odometry
  published before that command was stamped, i.e. the age of the freshest pose the tracker could
  have used when the command reaches the robot. The tracker computes on its own timer at T0, not
  on odometry arrival, so this includes the wait for the next tick (up to min(T0, odom period)).
* DDS transport [ms]: command receipt minus the command's header stamp (one way, same host clock).
* compute per cycle [ms]: the node's timer callback (HinfTracker.step, eqs. (54)-(55), the error
  message, the conversions and the publish calls) timed in this process on a TrackerNode fed
  directly through its callbacks.
* CPU share: the child's user+system CPU time (/proc/<pid>/stat) over the wall time of the
  tracking window, in % of one core.

Run: ``.venv/bin/python bench/bench_latency.py [--rate 20] [--seconds 15]``. Every ROS process here
runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and its own ROS_DOMAIN_ID (set below before
rclpy is imported; override with ROBUST_TRACKER_BENCH_DOMAIN).
"""
import argparse
import math
import os
import subprocess
import sys
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ['ROS_DOMAIN_ID'] = os.environ.get('ROBUST_TRACKER_BENCH_DOMAIN',
                                             str(10 + os.getpid() % 90))

import numpy as np  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from robust_tracker.processes import stop_process  # noqa: E402


def percentiles(values_s):
    values = np.asarray(values_s) * 1e3
    return 'p50 %7.3f  p99 %7.3f  max %7.3f ms  (n=%d)' % (
        np.percentile(values, 50), np.percentile(values, 99), values.max(), values.size)


def cpu_seconds(pid):
    """utime + stime [s] of a running process, from /proc/<pid>/stat."""
    with open('/proc/%d/stat' % pid) as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def line_path(now, speed=0.2, length=40.0):
    from robust_tracker.nodes.conversions import trajectory_to_path
    from robust_tracker.reference.trajectories import Trajectory
    x = np.arange(0.0, length, 0.1)
    return trajectory_to_path(Trajectory('line', x / speed, x, np.zeros(x.size)), 'odom', now)


def odometry(stamp, pose):
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.frame_id = 'odom'
    msg.header.stamp = stamp
    msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
    msg.pose.pose.orientation.z = math.sin(0.5 * pose[2])
    msg.pose.pose.orientation.w = math.cos(0.5 * pose[2])
    return msg


def measure_dds(rate, seconds):
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from nav_msgs.msg import Odometry, Path
    from robust_tracker.nodes.conversions import stamp_to_seconds
    from robust_tracker.nodes.tracker_node import PATH_QOS

    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = subprocess.Popen([sys.executable, '-m', 'robust_tracker.nodes.tracker_node', '--ros-args',
                             '-p', 'use_stamped_cmd_vel:=true', '-p', 'shutdown_ack_timeout:=0.2',
                             '--log-level', 'warn'], env=env, cwd=REPO)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_latency', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    clock = node.get_clock()
    state = {'pose': (0.0, 0.0, 0.0), 'cmd': (0.0, 0.0), 'odom_stamps': [], 'cmds': []}
    odom_pub = node.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
    path_pub = node.create_publisher(Path, 'path', PATH_QOS)
    period = 1.0 / rate

    def on_cmd(msg):
        received = clock.now().nanoseconds * 1e-9
        state['cmd'] = (msg.twist.linear.x, msg.twist.angular.z)
        state['cmds'].append((received, stamp_to_seconds(msg.header.stamp), msg.twist.linear.x))

    def publish_odom():
        v, w = state['cmd']
        x, y, theta = state['pose']
        state['pose'] = (x + period * v * math.cos(theta), y + period * v * math.sin(theta),
                         theta + period * w)
        now = clock.now()
        odom_pub.publish(odometry(now.to_msg(), state['pose']))
        state['odom_stamps'].append(now.nanoseconds * 1e-9)

    node.create_subscription(TwistStamped, 'cmd_vel', on_cmd, 50)
    node.create_timer(period, publish_odom)
    try:
        end = time.monotonic() + 20.0
        while not state['cmds'] and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        if not state['cmds']:
            raise RuntimeError('tracker_node did not come up within 20 s')
        path_pub.publish(line_path(clock.now().nanoseconds * 1e-9))
        end = time.monotonic() + 10.0
        while not any(abs(c[2]) > 1e-3 for c in state['cmds']) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        state['cmds'].clear()
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        end = wall0 + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        cpu1, wall1 = cpu_seconds(proc.pid), time.monotonic()
    finally:
        stop_process(proc)
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    odom = np.array(state['odom_stamps'])
    cmds = [c for c in state['cmds'] if abs(c[2]) > 0.0]   # while tracking (non-zero commands)
    end_to_end, transport = [], []
    for received, stamped, _ in cmds:
        index = np.searchsorted(odom, stamped, side='right') - 1
        if index >= 0:
            end_to_end.append(received - odom[index])
        transport.append(received - stamped)
    return end_to_end, transport, (cpu1 - cpu0) / (wall1 - wall0), len(cmds) / (wall1 - wall0)


def measure_compute(cycles):
    """Wall time of TrackerNode._on_timer in this process (callbacks fed directly)."""
    import rclpy
    from robust_tracker.nodes.tracker_node import TrackerNode
    rclpy.init(args=['--ros-args', '--log-level', 'warn'])
    node = TrackerNode()
    try:
        now = node.get_clock().now().nanoseconds * 1e-9
        node._on_path(line_path(now))
        pose = (0.0, 0.0, 0.0)
        times = []
        for k in range(cycles):
            node._on_odom(odometry(node.get_clock().now().to_msg(), pose))
            start = time.perf_counter()
            node._on_timer()
            times.append(time.perf_counter() - start)
            pose = (pose[0] + 0.002, 0.0, 0.0)
        return times[10:], node._controller.sample_time
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rate', type=float, default=20.0, help='odometry rate [Hz] (10-50)')
    parser.add_argument('--seconds', type=float, default=15.0, help='measurement window [s]')
    parser.add_argument('--cycles', type=int, default=2000, help='in-process compute cycles')
    args = parser.parse_args()
    if not 1.0 <= args.rate <= 200.0:
        parser.error('--rate must be in [1, 200] Hz')
    compute, t0 = measure_compute(args.cycles)
    end_to_end, transport, cpu, command_rate = measure_dds(args.rate, args.seconds)
    print('tracker_node latency, odometry at %g Hz, T0 = %g s, %.1f s window (ROS_DOMAIN_ID=%s)'
          % (args.rate, t0, args.seconds, os.environ['ROS_DOMAIN_ID']))
    print('  odom stamp -> cmd_vel receipt : %s' % percentiles(end_to_end))
    print('  cmd_vel stamp -> receipt (DDS): %s' % percentiles(transport))
    print('  compute per cycle (in-process): %s' % percentiles(compute))
    print('  commands received             : %.2f Hz (1/T0 = %.2f Hz)' % (command_rate, 1.0 / t0))
    print('  CPU share while tracking      : %.2f %% of one core (%.3f ms CPU per T0)' % (
        100.0 * cpu, 1e3 * cpu * t0))


if __name__ == '__main__':
    main()
