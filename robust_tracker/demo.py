"""The package's main job (README's first command).

Runs the offline design with its report and figures into ``output/``, then closes the loop of
the designed controller with the simulated Pioneer on the paper's abrupt path and on the Fig. 12
sinusoid, against both baselines, and writes the paper-style figures and a metrics table.
"""
import argparse
import os
import sys

from .design.cli import main as design_main

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main(args=None):
    parser = argparse.ArgumentParser(prog='robust_tracker demo', description=__doc__)
    parser.add_argument('--output-dir', default=os.path.join(REPO, 'output'),
                        help='folder for the report, plots and bags (default: ./output)')
    parser.add_argument('--skip-nodes', action='store_true',
                        help='only the design and the offline closed loop (no ROS processes)')
    options = parser.parse_args(args)
    os.makedirs(options.output_dir, exist_ok=True)
    controller = os.path.join(options.output_dir, 'controller.yaml')
    print('== Offline H-infinity design (paper §2-5) ==', flush=True)
    status = design_main(['--output', controller, '--plot-dir', options.output_dir])
    if status != 0:
        return status
    from .evaluate.closed_loop import CONTROLLERS, evaluate, plot_run
    from .sim.robot import load_robot_limits
    from .reference.trajectories import builtin_trajectory
    limits = load_robot_limits()
    print('\n== Closed loop in the Pioneer 2DX simulator: the tracker as configured (config/tracker.yaml)'
          ' against both baselines ==', flush=True)
    for name in ('abrupt', 'sinusoid'):
        trajectory = builtin_trajectory(name)
        for controller_name in CONTROLLERS:
            run, metrics = evaluate(controller_name, trajectory, limits)
            png = os.path.join(options.output_dir, '%s_%s.png' % (name, controller_name))
            plot_run(run, trajectory, png, '%s on %s' % (controller_name, name))
            print('  %-9s %-13s RMS %6.1f mm  max cross-track %6.1f mm  final %5.1f mm  -> %s' % (
                name, controller_name, 1e3 * metrics['rms_position_error_m'],
                1e3 * metrics['max_cross_track_error_m'],
                1e3 * metrics['final_position_error_m'], png), flush=True)
    if not options.skip_nodes:
        status = run_tracking_over_ros(options.output_dir, 'abrupt')
        if status != 0:
            return status
        status = run_leader_following_over_ros(options.output_dir)
        if status != 0:
            return status
    print('\nOutputs in %s' % options.output_dir)
    return 0


def run_tracking_over_ros(output_dir, trajectory_name, timeout_margin=40.0):
    """pioneer_sim_node + tracker_node + reference_publisher + bag_record as separate processes
    on loopback; then bag_report on the recorded bag. Returns an exit status."""
    import math
    import time
    from .bags import report as bag_report
    from .processes import NodeProcess, loopback_environment, stop_all
    from .reference.trajectories import builtin_trajectory
    trajectory = builtin_trajectory(trajectory_name)
    env = loopback_environment()
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID')})
    bag = os.path.join(output_dir, 'tracking_%s_bag' % trajectory_name)
    if os.path.exists(bag):
        import shutil
        shutil.rmtree(bag)
    logs = os.path.join(output_dir, 'logs')
    print('\n== Closed loop over ROS 2 (Fast DDS on loopback, domain %s): %s path ==' % (
        env['ROS_DOMAIN_ID'], trajectory_name), flush=True)
    processes = []
    try:
        processes.append(NodeProcess('pioneer_sim_node', parameters={
            'start_at_trajectory': trajectory_name}, env=env, log_dir=logs))
        processes.append(NodeProcess('tracker_node', env=env, log_dir=logs))
        processes.append(NodeProcess('bag_record', arguments=[
            '-o', bag, '--topics', 'odom', 'cmd_vel', 'path', 'tracking_error', 'ground_truth'],
            env=env, log_dir=logs))
        time.sleep(2.0)
        processes.append(NodeProcess('reference_publisher', parameters={
            'trajectory': trajectory_name, 'start_delay': 1.0}, env=env, log_dir=logs))
        monitor = _GroundTruthMonitor()
        xf, yf, _ = trajectory.final_pose()
        started = time.monotonic()
        deadline = started + trajectory.duration + timeout_margin
        last_print = 0.0
        still_since = None
        while time.monotonic() < deadline:
            monitor.spin_once(0.1)
            now = time.monotonic() - started
            pose = monitor.pose
            if pose is None:
                continue
            to_goal = math.hypot(pose[0] - xf, pose[1] - yf)
            if now - last_print >= 5.0:
                last_print = now
                print('  t = %5.1f s  robot (%.2f, %.2f) m  %.2f m from the goal' % (
                    now, pose[0], pose[1], to_goal), flush=True)
            if now > trajectory.duration and to_goal < 0.02 and monitor.speed < 0.005:
                still_since = still_since or now
                if now - still_since > 3.0:
                    print('  goal reached and holding still at t = %.1f s' % now, flush=True)
                    break
            else:
                still_since = None
        else:
            print('  (stopped after %.0f s without settling at the goal)' % (
                time.monotonic() - started), flush=True)
        monitor.close()
    finally:
        codes = stop_all(processes)
    print('  processes stopped: %s' % ', '.join('%s=%s' % item for item in codes.items()))
    print('\n== bag_report %s ==' % bag, flush=True)
    return bag_report.main([bag, '--output', os.path.join(output_dir, 'report_%s' %
                                                           trajectory_name)])


def run_leader_following_over_ros(output_dir, leader_trajectory='figure_eight', seconds=30.0):
    """§6.1: pioneer_sim_node with a leader robot and the follower's laser, leader_follower_node
    (scan -> leader track -> reference) and tracker_node following that reference, recorded and
    reported (with the leader-follower distance of Fig. 13b)."""
    import math
    import shutil
    import time
    from .bags import report as bag_report
    from .perception.config import load_leader_follower_config
    from .processes import NodeProcess, loopback_environment, stop_all
    env = loopback_environment()
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID')})
    bag = os.path.join(output_dir, 'leader_following_bag')
    if os.path.exists(bag):
        shutil.rmtree(bag)
    logs = os.path.join(output_dir, 'logs')
    follow = load_leader_follower_config().reference.follow_distance
    print('\n== Leader following over ROS 2 (paper §6.1): leader on %s, follow distance %.2f m ==' % (
        leader_trajectory, follow), flush=True)
    processes = []
    try:
        processes.append(NodeProcess('bag_record', arguments=[
            '-o', bag, '--topics', 'odom', 'scan', 'leader_reference', 'leader_distance',
            'leader_pose', 'cmd_vel', 'leader/odom', 'ground_truth'], env=env, log_dir=logs,
            name='bag_record_leader'))
        processes.append(NodeProcess('leader_follower_node', env=env, log_dir=logs))
        processes.append(NodeProcess('tracker_node', remaps={'path': 'leader_reference'}, env=env,
                                     log_dir=logs, name='tracker_node_follower'))
        time.sleep(2.0)
        processes.append(NodeProcess('pioneer_sim_node', parameters={
            'leader_mode': 'trajectory', 'leader_trajectory': leader_trajectory,
            'leader_start_delay': 3.0, 'seed': 1}, env=env, log_dir=logs,
            name='pioneer_sim_node_leader'))
        monitor = _GroundTruthMonitor(leader=True)
        started = time.monotonic()
        last_print = 0.0
        while time.monotonic() - started < seconds:
            monitor.spin_once(0.1)
            now = time.monotonic() - started
            if now - last_print >= 5.0 and monitor.pose and monitor.leader:
                last_print = now
                print('  t = %5.1f s  follower (%.2f, %.2f) m  leader (%.2f, %.2f) m  distance %.2f m'
                      % (now, monitor.pose[0], monitor.pose[1], monitor.leader[0],
                         monitor.leader[1], math.hypot(monitor.pose[0] - monitor.leader[0],
                                                       monitor.pose[1] - monitor.leader[1])),
                      flush=True)
        monitor.close()
    finally:
        codes = stop_all(processes)
    print('  processes stopped: %s' % ', '.join('%s=%s' % item for item in codes.items()))
    print('\n== bag_report %s ==' % bag, flush=True)
    return bag_report.main([bag, '--odom-topic', '/odom', '--distance-topic', '/leader_distance',
                            '--output', os.path.join(output_dir, 'report_leader_following')])


class _GroundTruthMonitor:
    """Subscribes the simulator's ground truth so the demo can show progress and see arrival."""

    def __init__(self, leader=False):
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        from .nodes.conversions import pose_from_odometry
        self._rclpy = rclpy
        self._context = rclpy.context.Context()
        rclpy.init(context=self._context)
        self._node = rclpy.create_node('demo_monitor', context=self._context)
        self._executor = rclpy.executors.SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self.pose = None
        self.leader = None
        self.speed = float('inf')

        def on_truth(msg):
            self.pose = pose_from_odometry(msg)
            twist = msg.twist.twist
            self.speed = abs(twist.linear.x) + abs(twist.angular.z)

        self._node.create_subscription(Odometry, 'ground_truth', on_truth, qos_profile_sensor_data)
        if leader:
            def on_leader(msg):
                self.leader = pose_from_odometry(msg)
            self._node.create_subscription(Odometry, 'leader/odom', on_leader,
                                           qos_profile_sensor_data)

    def spin_once(self, timeout):
        self._executor.spin_once(timeout_sec=timeout)

    def close(self):
        self._executor.shutdown()
        self._node.destroy_node()
        self._rclpy.shutdown(context=self._context)


if __name__ == '__main__':
    sys.exit(main())
