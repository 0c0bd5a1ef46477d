"""The closed loop across processes over real DDS: pioneer_sim_node + tracker_node +
reference_publisher, compared with the evaluator's offline closed loop on the same trajectory."""
import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402

from robust_tracker.evaluate.closed_loop import evaluate  # noqa: E402
from robust_tracker.evaluate.metrics import tracking_metrics  # noqa: E402
from robust_tracker.processes import NodeProcess, stop_all  # noqa: E402
from robust_tracker.nodes.conversions import pose_from_odometry, stamp_to_seconds  # noqa: E402
from robust_tracker.reference.trajectories import builtin_trajectory  # noqa: E402

TRAJECTORY = 'abrupt'   # the paper's path; starts on it, so no start transient for timing to amplify
START_DELAY = 5.0       # s from publication to the first pose: longer than the tracker's preview
#                         horizon, so it sees the start coming exactly as the evaluator's lead, and
#                         than a new publisher's discovery on a loaded machine (with 2 s a fresh
#                         clone's run measured RMS 0.32 m against 0.03 m: a ~1.5 s along-track lag,
#                         as when the path arrives after its first stamp and is shifted to now)


@pytest.fixture(scope='module')
def ros_run(tmp_path_factory):
    import os
    # loopback discovery (conftest) and a domain of this test's own, so that no process another
    # test of the run may have left behind can talk to this loop
    domain = (int(os.environ['ROS_DOMAIN_ID']) - 10 + 45) % 90 + 10   # != the run's, in 10..99
    env = dict(os.environ, PYTHONUNBUFFERED='1', ROS_DOMAIN_ID=str(domain))
    logs = tmp_path_factory.mktemp('logs')
    trajectory = builtin_trajectory(TRAJECTORY)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('integration_probe', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    truth, paths, commands = [], [], []
    node.create_subscription(Twist, 'cmd_vel', commands.append, 10)
    node.create_subscription(Odometry, 'ground_truth', lambda m: truth.append(
        (stamp_to_seconds(m.header.stamp),) + pose_from_odometry(m)), qos_profile_sensor_data)
    node.create_subscription(Path, 'path', paths.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    processes = [NodeProcess('pioneer_sim_node', parameters={'start_at_trajectory': TRAJECTORY},
                             env=env, log_dir=str(logs)),
                 NodeProcess('tracker_node', env=env, log_dir=str(logs))]
    try:
        deadline = time.monotonic() + 20.0
        while not truth and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert truth, 'no ground truth from pioneer_sim_node'
        deadline = time.monotonic() + 20.0   # tracker_node up: it publishes zeros while waiting
        while not commands and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert commands, 'no cmd_vel from tracker_node'
        processes.append(NodeProcess('reference_publisher', parameters={
            'trajectory': TRAJECTORY, 'start_delay': START_DELAY}, env=env, log_dir=str(logs)))
        end = time.monotonic() + trajectory.duration + 20.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert all(p.running() for p in processes), [p.log_tail() for p in processes]
    finally:
        codes = stop_all(processes)
        logs_text = '\n'.join('--- %s\n%s' % (p.name, p.log_tail(8)) for p in processes)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert paths, 'the path never arrived'
    start = stamp_to_seconds(paths[0].poses[0].header.stamp)
    samples = np.array([row for row in truth if row[0] >= start])
    return trajectory, samples, start, codes, logs_text


def test_closed_loop_over_dds_reaches_the_goal(ros_run):
    trajectory, samples, _, codes, logs_text = ros_run
    assert set(codes.values()) == {0}, codes
    xf, yf, _ = trajectory.final_pose()
    assert math.hypot(samples[-1, 1] - xf, samples[-1, 2] - yf) <= 0.010, logs_text


def test_errors_match_the_evaluator_within_20_percent(ros_run):
    """The ROS loop's control instants fall at an uncontrolled phase of the trajectory's clock
    (the reference is stamped at publication, the tracker's timer runs from its own start), and
    the cross-track RMS on the abrupt path moves by ~40 % with that phase alone (8.9-13.0 mm).
    So the ROS figures must lie within 20 % of the offline envelope over the phase."""
    trajectory, samples, start, _, logs_text = ros_run
    times = samples[:, 0] - start + trajectory.t[0]
    ros = tracking_metrics(times, samples[:, 1], samples[:, 2], trajectory)
    first_run, first = evaluate('hinf', trajectory, lead_time=START_DELAY)
    period = float(first_run.times[1] - first_run.times[0])
    offline = [first] + [evaluate('hinf', trajectory, lead_time=START_DELAY + period * k / 5)[1]
                         for k in range(1, 5)]
    for key in ('rms_position_error_m', 'rms_cross_track_error_m'):
        low = min(run[key] for run in offline)
        high = max(run[key] for run in offline)
        assert 0.8 * low <= ros[key] <= 1.2 * high, (key, ros[key], (low, high), logs_text)
