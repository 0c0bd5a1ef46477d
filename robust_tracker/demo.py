"""The package's main job (README's first command).

Runs the offline design with its report and figures into ``output/``, then closes the loop of
the designed controller with the simulated Pioneer on the paper's abrupt path and on the Fig. 12
sinusoid, against both baselines, and writes the paper-style figures and a metrics table; then
the scenarios over real DDS (loopback, a domain of the run's own, each node its own process):
``tracking`` (the abrupt path), ``leader`` (§6.1 leader following), ``convoy`` (three robots on
the figure-eight, each following the one ahead: cooperative, its laser giving the gap and the
robot ahead's odometry and command the feed-forward, docs/convoy.md; ``--laser-only``: the laser
alone) and ``formation`` (four robots in a diamond, each tracking its slot's path).

    python -m robust_tracker.demo [--scenario all|tracking|leader|convoy|formation] [--json]
                                  [--laser-only]

``--scenario NAME`` runs just that scenario (no design, no offline loop; ``formation`` on the
sinusoid and the circle, the whole demo on the sinusoid only); ``--json`` ends the output with one
JSON object: the scenario's figures (for ``all``: one entry per scenario): ``convoy``
``{"followers": [{"name", "spacing_min_m", "spacing_mean_m", "spacing_max_m",
"wrong_target_scans", "string_stability_ratio"}, ...]}``, ``formation`` ``{"robots": [{"name",
"slot_error_rms_m", "slot_error_max_m"}, ...]}``, ``tracking`` and ``leader`` bag_report's summary.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

from .design.cli import main as design_main
from .evaluate.metrics import json_ready

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = ('tracking', 'leader', 'convoy', 'formation')


def main(args=None):
    parser = argparse.ArgumentParser(prog='robust_tracker demo', description=__doc__.split('\n\n')[0])
    parser.add_argument('--output-dir', default=os.path.join(REPO, 'output'),
                        help='folder for the report, plots and bags (default: ./output)')
    parser.add_argument('--skip-nodes', action='store_true',
                        help='only the design and the offline closed loop (no ROS processes)')
    parser.add_argument('--scenario', choices=('all',) + SCENARIOS, default='all',
                        help='run only this scenario over ROS 2 (default: all, after the design '
                             'and the offline closed loop)')
    parser.add_argument('--json', action='store_true',
                        help='end with one JSON object of the scenario\'s figures')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID of the run (default: one of the run\'s own)')
    parser.add_argument('--laser-only', action='store_true',
                        help='convoy: each follower sees the robot ahead with its laser alone '
                             '(default: cooperative, the robot ahead\'s odometry and command too)')
    options = parser.parse_args(args)
    if options.domain_id is not None and not 0 <= options.domain_id <= 232:
        parser.error('--domain-id must be in 0..232')
    os.makedirs(options.output_dir, exist_ok=True)
    results = {}
    if options.scenario == 'all':
        status = run_offline(options.output_dir)
        if status != 0:
            return status
        scenarios = () if options.skip_nodes else SCENARIOS
    else:
        scenarios = (options.scenario,)
    runners = {'tracking': lambda: run_tracking_over_ros(options.output_dir, 'abrupt',
                                                         domain_id=options.domain_id),
               'leader': lambda: run_leader_following_over_ros(options.output_dir,
                                                               domain_id=options.domain_id),
               'convoy': lambda: run_convoy_over_ros(options.output_dir, domain_id=options.domain_id,
                                                     cooperative=not options.laser_only),
               # the whole demo stays under 4 minutes with the formation on the sinusoid only
               'formation': lambda: run_formation_over_ros(
                   options.output_dir, domain_id=options.domain_id,
                   paths=FORMATION_PATHS if options.scenario == 'formation' else FORMATION_PATHS[:1])}
    for name in scenarios:
        status, summary = runners[name]()
        results[name] = summary
        if status != 0:
            return status
    print('\nOutputs in %s' % options.output_dir, flush=True)
    if options.json:
        print(json.dumps(json_ready(results[scenarios[0]] if len(scenarios) == 1 else results),
                         sort_keys=True))
    return 0


def run_offline(output_dir):
    """The offline design (report and figures) and the offline closed loop of every controller
    on the abrupt path and the sinusoid. Returns an exit status."""
    controller = os.path.join(output_dir, 'controller.yaml')
    print('== Offline H-infinity design (paper §2-5) ==', flush=True)
    status = design_main(['--output', controller, '--plot-dir', output_dir])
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
            png = os.path.join(output_dir, '%s_%s.png' % (name, controller_name))
            plot_run(run, trajectory, png, '%s on %s' % (controller_name, name))
            print('  %-9s %-13s RMS %6.1f mm  max cross-track %6.1f mm  final %5.1f mm  -> %s' % (
                name, controller_name, 1e3 * metrics['rms_position_error_m'],
                1e3 * metrics['max_cross_track_error_m'],
                1e3 * metrics['final_position_error_m'], png), flush=True)
    return 0


def _environment(domain_id):
    """The loopback environment of the scenario's processes, also set for this process (the
    demo's own monitor node joins the same domain)."""
    from .processes import loopback_environment
    env = loopback_environment(domain_id)
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID')})
    os.environ.pop('ROS_STATIC_PEERS', None)
    return env


def _report(bag, output, extra=()):
    """``bag_report`` on ``bag`` (its lines printed, figures into ``output``):
    ``(status, summary)``."""
    from .bags import report as bag_report
    print('\n== bag_report %s ==' % bag, flush=True)
    return bag_report.report([bag, '--output', output] + list(extra))


def run_tracking_over_ros(output_dir, trajectory_name, timeout_margin=40.0, domain_id=None):
    """pioneer_sim_node + tracker_node + reference_publisher + bag_record as separate processes
    on loopback; then bag_report on the recorded bag. Returns ``(exit status, report summary)``."""
    import time
    from .processes import NodeProcess, stop_all
    from .reference.trajectories import builtin_trajectory
    trajectory = builtin_trajectory(trajectory_name)
    env = _environment(domain_id)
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
    return _report(bag, os.path.join(output_dir, 'report_%s' % trajectory_name))


def run_leader_following_over_ros(output_dir, leader_trajectory='figure_eight', seconds=30.0,
                                  domain_id=None):
    """§6.1: pioneer_sim_node with a leader robot and the follower's laser, leader_follower_node
    (scan -> leader track -> reference) and tracker_node following that reference, recorded and
    reported (with the leader-follower distance of Fig. 13b). Returns ``(exit status, summary)``."""
    import shutil
    import time
    from .perception.config import load_leader_follower_config
    from .processes import NodeProcess, stop_all
    env = _environment(domain_id)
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
    return _report(bag, os.path.join(output_dir, 'report_leader_following'),
                   ['--odom-topic', '/odom', '--distance-topic', '/leader_distance'])


def convoy_processes(names, env, log_dir, trajectory, spacing, seed=1, cooperative=True,
                     relayed=False):
    """Start a convoy's processes (all but robot 0's reference): one ``pioneer_sim_node`` with a
    robot per namespace of ``names`` in a column ``spacing`` apart behind ``trajectory``'s start
    (every laser sees the other robots), ``tracker_node`` in ``names[0]`` (it will track the
    path), and ``leader_follower_node`` + ``tracker_node`` (following ``leader_reference``) in
    every other namespace. ``cooperative``: each leader_follower_node also takes the robot
    ahead's ``odom`` and ``cmd_vel`` (its ``predecessor/odom`` and ``predecessor/cmd_vel``
    remapped to them, as launch/convoy_sim.launch.py does; ``relayed``: not remapped, for a
    :class:`RobotsMonitor` with ``relay`` to carry them). Returns the
    :class:`~robust_tracker.processes.NodeProcess` list."""
    from .processes import NodeProcess
    processes = []
    for k, name in enumerate(names):
        if k:
            remaps = None if relayed or not cooperative else {
                'predecessor/odom': '/%s/odom' % names[k - 1],
                'predecessor/cmd_vel': '/%s/cmd_vel' % names[k - 1]}
            processes.append(NodeProcess('leader_follower_node', namespace=name, env=env,
                                         log_dir=log_dir, parameters={'cooperative': cooperative},
                                         remaps=remaps))
        processes.append(NodeProcess('tracker_node', namespace=name, env=env, log_dir=log_dir,
                                     remaps={'path': 'leader_reference'} if k else None))
    sim = {'robots': '[%s]' % ', '.join(names), 'start_at_trajectory': trajectory, 'robot_spacing': spacing,
           'seed': seed}
    from .evaluate.convoy import load_convoy_config
    walls = load_convoy_config().walls(trajectory)
    if walls:                                      # the lab of config/convoy.yaml's rooms
        sim['walls'] = '[%s]' % ', '.join('%r' % v for segment in walls for v in segment)
    processes.append(NodeProcess('pioneer_sim_node', parameters=sim, env=env, log_dir=log_dir,
                                 name='pioneer_sim_node_convoy'))
    return processes


def convoy_reference(name, env, log_dir, trajectory, delay):
    """``reference_publisher`` of robot 0 (namespace ``name``): ``trajectory``, first point
    ``delay`` s after publication."""
    from .processes import NodeProcess
    return NodeProcess('reference_publisher', namespace=name, parameters={
        'trajectory': trajectory, 'start_delay': delay}, env=env, log_dir=log_dir)


class RobotsMonitor:
    """A node of its own context recording, per robot namespace, ``ground_truth`` and ``odom``
    rows (stamp, x, y, theta), ``leader_pose`` rows (stamp, x, y), ``follow_gap`` rows (time of
    receipt, gap) and the first robot's ``path`` (for the demo, the convoy/formation tests and
    their metrics).

    ``relay``: it also carries each robot's ``odom`` and ``cmd_vel`` to the next robot's
    ``predecessor/odom`` and ``predecessor/cmd_vel`` (the convoy's network link, see
    :func:`convoy_processes`' ``relayed``), except while :attr:`link_down` is true: a link
    loss."""

    def __init__(self, names, paths=(), relay=False):
        import rclpy
        from geometry_msgs.msg import PointStamped, Twist
        from nav_msgs.msg import Odometry, Path
        from rclpy.qos import qos_profile_sensor_data
        from std_msgs.msg import Float64
        from .nodes.conversions import pose_from_odometry, stamp_to_seconds
        from .nodes.reference_publisher import PATH_QOS
        self._rclpy = rclpy
        self._context = rclpy.context.Context()
        rclpy.init(context=self._context)
        self.node = rclpy.create_node('robots_monitor_%d' % os.getpid(), context=self._context)
        self._executor = rclpy.executors.SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self.names = list(names)
        self.truth = {name: [] for name in names}
        self.odom = {name: [] for name in names}
        self.estimates = {name: [] for name in names}
        self.gaps = {name: [] for name in names}
        self.paths = {}
        self.link_down = False

        def odometry_into(rows):
            def callback(msg):
                rows.append((stamp_to_seconds(msg.header.stamp),) + tuple(pose_from_odometry(msg)))
            return callback

        def estimate_into(rows):
            def callback(msg):
                rows.append((stamp_to_seconds(msg.header.stamp), msg.point.x, msg.point.y))
            return callback

        def path_into(name):
            def callback(msg):
                self.paths[name] = msg
            return callback

        def gap_into(rows):
            def callback(msg):
                rows.append((self.node.get_clock().now().nanoseconds * 1e-9, msg.data))
            return callback

        def relay_to(publisher):
            def callback(msg):
                if not self.link_down:
                    publisher.publish(msg)
            return callback

        for name in names:
            self.node.create_subscription(Odometry, '/%s/ground_truth' % name,
                                          odometry_into(self.truth[name]), qos_profile_sensor_data)
            self.node.create_subscription(Odometry, '/%s/odom' % name, odometry_into(self.odom[name]),
                                          qos_profile_sensor_data)
            self.node.create_subscription(PointStamped, '/%s/leader_pose' % name,
                                          estimate_into(self.estimates[name]), 50)
            self.node.create_subscription(Float64, '/%s/follow_gap' % name,
                                          gap_into(self.gaps[name]), 50)
        for ahead, name in zip(names[:-1], names[1:]) if relay else ():
            odom = self.node.create_publisher(Odometry, '/%s/predecessor/odom' % name,
                                              qos_profile_sensor_data)
            command = self.node.create_publisher(Twist, '/%s/predecessor/cmd_vel' % name, 10)
            self.node.create_subscription(Odometry, '/%s/odom' % ahead, relay_to(odom),
                                          qos_profile_sensor_data)
            self.node.create_subscription(Twist, '/%s/cmd_vel' % ahead, relay_to(command), 10)
        for name in paths:
            self.node.create_subscription(Path, '/%s/path' % name, path_into(name), PATH_QOS)

    def spin_once(self, timeout):
        self._executor.spin_once(timeout_sec=timeout)

    def spin_until(self, predicate, timeout):
        """Spin until ``predicate()`` is true or ``timeout`` s pass; returns its last value."""
        import time
        deadline = time.monotonic() + timeout
        while not predicate() and time.monotonic() < deadline:
            self.spin_once(0.05)
        return predicate()

    def publishers(self, topic):
        return self.node.count_publishers(topic)

    def latest(self, name):
        rows = self.truth[name]
        return rows[-1] if rows else None

    def reference_rows(self, name):
        """The timed path of ``name`` as rows (t, x, y), or ``None``."""
        from .nodes.conversions import path_to_trajectory
        import numpy as np
        msg = self.paths.get(name)
        if msg is None or not msg.poses:
            return None
        trajectory = path_to_trajectory(msg)
        return np.column_stack([trajectory.t, trajectory.x, trajectory.y]) if trajectory.timed else None

    def close(self):
        self._executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self._context)


def convoy_ready(monitor, names):
    """True once every robot's ground truth arrives and every node of the convoy is up (each
    robot's cmd_vel has its tracker, each follower's leader_reference its leader_follower_node)."""
    return (all(monitor.truth[name] for name in names)
            and all(monitor.publishers('/%s/cmd_vel' % name) >= 1 for name in names)
            and all(monitor.publishers('/%s/leader_reference' % name) >= 1 for name in names[1:]))


def run_convoy_over_ros(output_dir, domain_id=None, robots=None, start_timeout=60.0,
                        cooperative=True):
    """The convoy (issues 14, 21): ``robots`` (default ``config/convoy.yaml``: 3) Pioneers in one
    simulator, robot 0 tracking the figure-eight with the leader speed step, each other robot
    following the one ahead (leader_follower_node + tracker_node in its namespace): its own
    laser for the gap and, ``cooperative``, the robot ahead's odometry and command for the
    feed-forward; recorded, reported (all robots in the xy-plane, spacing errors) and measured
    (spacing, wrong-target scans, string stability). Returns ``(exit status, JSON summary)``."""
    import shutil
    import time
    from .evaluate.convoy import convoy_metrics, json_summary, load_convoy_config, within_band
    from .processes import NodeProcess, stop_all
    from .reference.trajectories import builtin_trajectory
    config = load_convoy_config()
    names = config.names(robots)
    trajectory = builtin_trajectory(config.trajectory)
    env = _environment(domain_id)
    bag = os.path.join(output_dir, 'convoy_bag')
    if os.path.exists(bag):
        shutil.rmtree(bag)
    logs = os.path.join(output_dir, 'logs')
    print('\n== Convoy over ROS 2 (domain %s): %d robots, %s on %s, each follower %.2f m behind '
          'the robot ahead, %s ==' % (
              env['ROS_DOMAIN_ID'], len(names), names[0], config.trajectory,
              config.metrics.follow_distance,
              'cooperative (its laser for the gap, the robot ahead\'s odometry and command for the '
              'feed-forward)' if cooperative else 'laser-only'), flush=True)
    topics = [leaf % name for name in names for leaf in ('%s/ground_truth', '%s/odom', '%s/cmd_vel')]
    topics += [leaf % name for name in names[1:]
               for leaf in ('%s/leader_pose', '%s/leader_distance', '%s/follow_gap')]
    topics += ['%s/path' % names[0]]
    processes, monitor = [], None
    try:
        processes.append(NodeProcess('bag_record', arguments=['-o', bag, '--topics'] + topics,
                                     env=env, log_dir=logs, name='bag_record_convoy'))
        processes += convoy_processes(names, env, logs, config.trajectory, config.spacing,
                                      cooperative=cooperative)
        monitor = RobotsMonitor(names, paths=names[:1])
        if not monitor.spin_until(lambda: convoy_ready(monitor, names), start_timeout):
            print('  the convoy did not come up within %.0f s; logs in %s' % (start_timeout, logs),
                  flush=True)
            return 1, None
        processes.append(convoy_reference(names[0], env, logs, config.trajectory,
                                          config.reference_delay))
        seconds = config.reference_delay + trajectory.duration + config.hold_after_end
        started = time.monotonic()
        last_print = -5.0
        while time.monotonic() - started < seconds:
            monitor.spin_once(0.05)
            now = time.monotonic() - started
            if now - last_print >= 5.0:
                last_print = now
                poses = [monitor.latest(name) for name in names]
                gaps = ['%.2f' % math.hypot(a[1] - b[1], a[2] - b[2])
                        for a, b in zip(poses[:-1], poses[1:]) if a and b]
                print('  t = %5.1f s  %s (%.2f, %.2f) m  spacings %s m' % (
                    now, names[0], poses[0][1], poses[0][2], ', '.join(gaps)), flush=True)
        reference = monitor.reference_rows(names[0])
        result = convoy_metrics(names, monitor.truth, monitor.estimates, config.metrics,
                                reference=reference, odoms=monitor.odom, gaps=monitor.gaps)
    finally:
        if monitor is not None:
            monitor.close()
        codes = stop_all(processes)
        print('  processes stopped: %s' % ', '.join('%s=%s' % item for item in codes.items()))
    print('  convoy (from the ground truth over DDS; band +-%.2f m):' % config.metrics.band)
    for f in result['followers']:
        print('  %-8s spacing min/mean/max %s / %s / %s m (caught up at %s s), wrong-target scans '
              '%d of %d, peak error after the speed step %s m, string-stability ratio %s' % (
                  f['name'], _fmt(f['spacing_min_m']), _fmt(f['spacing_mean_m']),
                  _fmt(f['spacing_max_m']), _fmt(f['caught_up_s'], 1), f['wrong_target_scans'],
                  f['judged_scans'], _fmt(f['peak_error_after_step_m']),
                  _fmt(f['string_stability_ratio'])), flush=True)
    print('  every follower within the band once caught up: %s' % (
        'yes' if within_band(result, config.metrics.band) else 'NO'), flush=True)
    status, _ = _report(bag, os.path.join(output_dir, 'report_convoy'))
    return status, json_summary(result)


FORMATION = 'diamond_1m'                          # config/formations.yaml
FORMATION_PATHS = ('sinusoid', 'circle')          # built-ins of config/formation_trajectories.yaml
FORMATION_TRAJECTORIES = 'formation_trajectories.yaml'


def run_formation_over_ros(output_dir, domain_id=None, paths=FORMATION_PATHS, start_timeout=60.0,
                           end_margin=1.0):
    """The formation (issue 14): four Pioneers in one simulator (no lasers), each with its own
    ``tracker_node`` in its namespace, and ``formation_node`` laying the ``diamond_1m`` formation
    on each path of ``paths`` (one run per path); each robot's slot error over DDS (its ground
    truth against its slot path). Returns ``(exit status, {"robots": [...]})`` (one entry per
    robot and path, named ``robot_k`` for one path, ``robot_k/PATH`` for several)."""
    import time
    from .config import config_path
    from .evaluate.formation import (default_settling_time, draw_formation_figure,
                                     formation_summary, slot_error_metrics)
    from .nodes.conversions import path_to_trajectory
    from .processes import NodeProcess, stop_all
    from .reference.formation import load_formation, slot_trajectories
    from .reference.trajectories import builtin_trajectory
    env = _environment(domain_id)
    logs = os.path.join(output_dir, 'logs')
    formation = load_formation(FORMATION)
    names = [slot.name for slot in formation.slots]
    trajectories_file = config_path(FORMATION_TRAJECTORIES)
    settling = default_settling_time()
    entries = []
    for path_name in paths:
        reference = builtin_trajectory(path_name, trajectories_file)
        starts = [slot.initial_pose() for slot in slot_trajectories(reference, formation).values()]
        print('\n== Formation over ROS 2 (domain %s): %s of %d robots on the %s (%.0f s), each '
              'tracking its slot ==' % (env['ROS_DOMAIN_ID'], FORMATION, len(names), path_name,
                                        reference.duration), flush=True)
        processes, monitor = [], None
        try:
            for name in names:
                processes.append(NodeProcess('tracker_node', namespace=name, env=env, log_dir=logs))
            processes.append(NodeProcess('pioneer_sim_node', parameters={
                'robots': '[%s]' % ', '.join(names),
                'robot_poses': '[%s]' % ', '.join('%.6f' % v for pose in starts for v in pose),
                'publish_scan': False, 'seed': 1}, env=env, log_dir=logs,
                name='pioneer_sim_node_formation'))
            monitor = RobotsMonitor(names, paths=names)
            ready = lambda: (all(monitor.truth[n] for n in names)  # noqa: E731
                             and all(monitor.publishers('/%s/cmd_vel' % n) >= 1 for n in names))
            if not monitor.spin_until(ready, start_timeout):
                print('  the robots did not come up within %.0f s; logs in %s' % (start_timeout, logs))
                return 1, None
            processes.append(NodeProcess('formation_node', parameters={
                'formation': FORMATION, 'trajectory': path_name,
                'trajectories_file': trajectories_file}, env=env, log_dir=logs,
                name='formation_node_%s' % path_name))
            if not monitor.spin_until(lambda: all(n in monitor.paths for n in names), start_timeout):
                print('  formation_node published no slot paths (see %s)' % logs, flush=True)
                return 1, None
            slots = {n: path_to_trajectory(monitor.paths[n], name=n) for n in names}
            end = max(float(slot.t[-1]) for slot in slots.values()) + end_margin
            last_print = time.monotonic()
            while not all(monitor.truth[n][-1][0] > end for n in names):
                monitor.spin_once(0.05)
                if time.monotonic() - last_print >= 5.0:
                    last_print = time.monotonic()
                    row = monitor.latest(names[0])
                    print('  %.1f s to go  %s (%.2f, %.2f) m' % (end - row[0], names[0], row[1],
                                                                row[2]), flush=True)
            runs = []
            for n in names:
                rows = np.asarray(monitor.truth[n])
                metrics = slot_error_metrics(rows[:, 0], rows[:, 1], rows[:, 2], slots[n], settling)
                entries.append((n if len(paths) == 1 else '%s/%s' % (n, path_name), metrics))
                runs.append((n, rows[:, 0], rows[:, 1], rows[:, 2], slots[n]))
                print('  %-8s slot error RMS %5.1f mm  max %5.1f mm  (%d samples from %.0f s after '
                      'the start)' % (n, 1e3 * metrics['slot_error_rms_m'],
                                      1e3 * metrics['slot_error_max_m'], metrics['samples'],
                                      settling), flush=True)
            figure = os.path.join(output_dir, 'formation_%s.png' % path_name)
            draw_formation_figure(runs, figure, '%s on the %s' % (FORMATION, path_name), settling)
            print('  figure %s' % figure, flush=True)
        finally:
            if monitor is not None:
                monitor.close()
            codes = stop_all(processes)
            print('  processes stopped: %s' % ', '.join('%s=%s' % item for item in codes.items()))
    return 0, formation_summary(entries)


def _fmt(value, digits=3):
    return 'n/a' if value is None else '%.*f' % (digits, value)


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
