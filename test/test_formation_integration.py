"""A 4-robot formation over real DDS (issue 14): the diamond of config/formations.yaml on the
formation-scale sinusoid and circle of config/formation_trajectories.yaml.

One ``pioneer_sim_node`` and one ``tracker_node`` per robot, each process in the robot's
namespace (``-r __ns:=/robot_k``), every simulator started on its slot's initial pose, and one
``formation_node`` publishing the slot paths on ``/robot_k/path``. The slot error of each robot
(its ground truth against the slot path it received, at the same time) must meet the issue's
target: RMS <= 50 mm per robot after the settling time of config/formations.yaml."""
import os
import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from robust_tracker.config import config_path  # noqa: E402
from robust_tracker.evaluate.formation import slot_error_metrics  # noqa: E402
from robust_tracker.nodes.conversions import (path_to_trajectory, pose_from_odometry,  # noqa: E402
                                              stamp_to_seconds)
from robust_tracker.nodes.reference_publisher import PATH_QOS  # noqa: E402
from robust_tracker.processes import NodeProcess, stop_all  # noqa: E402
from robust_tracker.reference.formation import load_formation, slot_trajectories  # noqa: E402
from robust_tracker.reference.trajectories import builtin_trajectory  # noqa: E402

FORMATION = 'diamond_1m'
TRAJECTORIES_FILE = config_path('formation_trajectories.yaml')
TARGET_RMS_M = 0.050       # the target: slot error RMS <= 50 mm per robot
START_TIMEOUT = 30.0       # s, nine processes starting on a loaded machine + DDS discovery
AFTER_END = 2.0            # s recorded after the last slot point


def log_of(process):
    with open(process.log_path, encoding='utf-8') as handle:
        return handle.read()


@pytest.fixture(scope='module', params=['sinusoid', 'circle'])
def formation_run(request, tmp_path_factory):
    name = request.param
    env = dict(os.environ, PYTHONUNBUFFERED='1')          # loopback + the run's domain (conftest)
    logs = str(tmp_path_factory.mktemp('formation_%s' % name))
    formation = load_formation(FORMATION)
    expected = slot_trajectories(builtin_trajectory(name, TRAJECTORIES_FILE), formation)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('formation_probe', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    truth = {n: [] for n in formation.names}
    paths = {n: [] for n in formation.names}
    commands = {n: 0 for n in formation.names}

    def subscribe(robot):
        node.create_subscription(Odometry, '/%s/ground_truth' % robot, lambda m: truth[robot].append(
            (stamp_to_seconds(m.header.stamp),) + pose_from_odometry(m)), qos_profile_sensor_data)

        def count(_msg):
            commands[robot] += 1
        node.create_subscription(Twist, '/%s/cmd_vel' % robot, count, 10)

    for robot in formation.names:
        subscribe(robot)
    processes = []
    try:
        for robot in formation.names:
            x, y, theta = expected[robot].initial_pose()
            processes.append(NodeProcess(
                'pioneer_sim_node', name='sim_%s' % robot, env=env, log_dir=logs,
                remaps={'__ns': '/' + robot},
                parameters={'initial_x': repr(x), 'initial_y': repr(y), 'initial_theta': repr(theta),
                            'publish_scan': False}))
            processes.append(NodeProcess('tracker_node', name='tracker_%s' % robot, env=env,
                                         log_dir=logs, remaps={'__ns': '/' + robot}))
        deadline = time.monotonic() + START_TIMEOUT
        while time.monotonic() < deadline and not (all(truth.values()) and all(commands.values())):
            executor.spin_once(timeout_sec=0.1)
        assert all(truth.values()), ('no ground truth from %s' % [r for r, v in truth.items() if not v],
                                     [p.log_tail() for p in processes])
        assert all(commands.values()), ('no cmd_vel from %s' % [r for r, c in commands.items() if not c],
                                        [p.log_tail() for p in processes])
        processes.append(NodeProcess('formation_node', env=env, log_dir=logs, parameters={
            'formation': FORMATION, 'trajectory': name, 'trajectories_file': TRAJECTORIES_FILE}))
        # formation_node stamps the paths once every slot topic has a subscriber (the trackers):
        # this probe subscribes only after that (transient-local: it still gets them)
        deadline = time.monotonic() + START_TIMEOUT
        while time.monotonic() < deadline and 'slot paths published' not in log_of(processes[-1]):
            executor.spin_once(timeout_sec=0.1)
        for robot in formation.names:
            node.create_subscription(Path, '/%s/path' % robot, paths[robot].append, PATH_QOS)
        while time.monotonic() < deadline and not all(paths.values()):
            executor.spin_once(timeout_sec=0.1)
        assert all(paths.values()), ('no slot path for %s' % [r for r, v in paths.items() if not v],
                                     processes[-1].log_tail(10))
        assert 'no subscriber' not in log_of(processes[-1])     # every tracker was listening
        end = max(stamp_to_seconds(p[0].poses[-1].header.stamp) for p in paths.values()) + AFTER_END
        while node.get_clock().now().nanoseconds * 1e-9 < end:
            executor.spin_once(timeout_sec=0.05)
        running = [p.running() for p in processes]
    finally:
        for process in processes:            # SIGINT to all at once, then wait for each
            if process.running():
                process.process.send_signal(signal.SIGINT)
        # eight nodes leaving Fast DDS at once on two loaded cores: a grace period of 20 s each (one
        # CI run had a tracker still running 10 s after SIGINT, killed)
        codes = stop_all(processes, timeout=20.0)
        logs_text = '\n'.join('--- %s (exit %s)\n%s' % (p.name, codes[p.name], p.log_tail(6)) for p in processes)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert all(running), logs_text
    return name, formation, expected, truth, paths, codes, logs_text


def test_every_robot_meets_the_slot_error_target(formation_run):
    name, formation, _, truth, paths, _, logs_text = formation_run
    report, results = [], []
    for robot in formation.names:
        slot = path_to_trajectory(paths[robot][0], name=robot)
        samples = np.array(truth[robot])
        metrics = slot_error_metrics(samples[:, 0], samples[:, 1], samples[:, 2], slot)
        report.append('%s %s: slot error RMS %.1f mm, max %.1f mm over %d samples' % (
            name, robot, 1e3 * metrics['slot_error_rms_m'], 1e3 * metrics['slot_error_max_m'],
            metrics['samples']))
        results.append((robot, metrics, slot))
    print('\n'.join(report))
    for robot, metrics, slot in results:
        # 20 Hz ground truth over the path after the settling time: no gap in the record
        assert metrics['samples'] >= 0.9 * 20.0 * (slot.duration - metrics['settling_time_s'])
        assert metrics['slot_error_rms_m'] <= TARGET_RMS_M, '\n'.join(report) + '\n' + logs_text


def test_each_robot_received_its_own_slot_path(formation_run):
    """The paths on /robot_k/path are the core's slot trajectories (stamps: one start + t)."""
    _, formation, expected, truth, paths, _, _ = formation_run
    starts = []
    for robot in formation.names:
        assert len(paths[robot]) == 1      # published once, not re-sent
        message = paths[robot][0]
        assert message.header.frame_id == 'odom'
        received = path_to_trajectory(message, name=robot)
        assert np.allclose(received.x, expected[robot].x, atol=1e-9)
        assert np.allclose(received.y, expected[robot].y, atol=1e-9)
        starts.append(received.t - expected[robot].t)
        # it started on that slot: first ground truth at the slot's initial pose
        first = truth[robot][0]
        assert np.allclose(first[1:3], expected[robot].initial_pose()[:2], atol=1e-6)
    starts = np.array(starts)
    assert np.ptp(starts) < 1e-6        # one common start for all slots


def test_every_process_finished_cleanly(formation_run):
    _, _, _, _, _, codes, logs_text = formation_run
    assert set(codes.values()) == {0}, '%s\n%s' % (codes, logs_text)
    assert 'Traceback' not in logs_text
