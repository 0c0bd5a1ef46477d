#!/usr/bin/env python3
"""(Re)record the bags shipped in bags/ from the package's own nodes.

    .venv/bin/python bags/record_bags.py [NAME ...] [--domain N] [--output-dir DIR] [--quiet]

NAME is one or more of the bags below (default: all). Every bag is recorded by starting the nodes
and ``python -m robust_tracker.bags.record`` as subprocesses with loopback-only discovery
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and a private ``ROS_DOMAIN_ID`` (``--domain``,
default 64), so nothing leaves this machine and nothing else on the machine is recorded. A bag is
recorded into a temporary folder and moves into place only when it holds what it should, so a
failed run never leaves a half-written bag where a good one was.

Bags (mcap, rosbag2 metadata version 9, Jazzy message types):

* ``reference_abrupt``, ``reference_sinusoid``: the ``path`` (nav_msgs/Path) of
  ``reference_publisher`` for the paper's abrupt-orientation path (Figs. 10-11) and the Fig. 12
  sinusoid: one timed, transient-local message each.
* ``closed_loop_abrupt``: ``pioneer_sim_node`` (started on the path, ``start_at_trajectory``) +
  ``tracker_node`` + ``reference_publisher`` on the abrupt path; ``odom`` (at 50 Hz, see
  ``CLOSED_LOOP_ODOM_RATE``), ``cmd_vel``, ``path``, ``tracking_error`` from before the path is published until
  ``HOLD_AFTER_GOAL_S`` after the tracker reports the goal (the evaluator's ``hold_time``, so
  ``bag_report`` and ``evaluate`` average over the same span).
* ``leader_following``: ``pioneer_sim_node`` with a leader driving a built-in trajectory 1.5 m
  ahead + ``leader_follower_node`` + ``tracker_node`` following ``leader_reference``; ``odom``,
  ``scan``, ``leader_reference``, ``leader_distance``, ``leader_pose``, ``cmd_vel``,
  ``leader/odom``. Needs ``robust_tracker.nodes.leader_follower_node``.
* ``convoy_3_robots``: the cooperative convoy of ``config/convoy.yaml`` (issues 14, 21), in its lab: one ``pioneer_sim_node``
  with robot_0..robot_2, robot_0 tracking ``figure_eight_step``, robot_1 and robot_2 each
  following the robot ahead with its own laser; every robot's ``ground_truth``, the followers'
  ``leader_pose`` and robot_0's ``path``.

Progress goes to stdout, one line per step; each node's output is kept in the temporary folder
and its last lines are printed when something fails. Exit status 0, or 1 with the reason.
"""
import argparse
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, REPO)

CONFIG = os.path.join(REPO, 'config')
HOLD_AFTER_GOAL_S = 5.0     # s, = robust_tracker.evaluate.run_closed_loop(hold_time=5.0)
GOAL_MARGIN_S = 30.0        # s, beyond the trajectory's duration before a run is declared failed
LEADER_TRAJECTORY = 'figure_eight'   # as the leader-follower launch file: turns both ways
LEADER_START_DELAY = 3.0    # s the leader stands before driving: longer than the follower's
                            #    acquire_window (2 s), so the scans sent before the recorder
                            #    matched can never take part in acquiring the leader
LEADER_DURATION_S = 25.0    # s of leader-following recorded

CLOSED_LOOP_TOPICS = ['odom', 'cmd_vel', 'path', 'tracking_error']
# Odometry rate of the closed-loop run [Hz]. The evaluator's controller sees the pose of the very
# instant it samples; on the graph the tracker's 10 Hz timer takes the latest odom, which is up to
# 1/odom_rate old. At the simulator's default 20 Hz that age (0-50 ms) raises the abrupt path's RMS
# position error from 0.228 m to 0.289 m (+27 %, recorded once): the loop saturates at every
# corner and K_rd is sensitive to the delay. 50 Hz (the publish_rate default of Jazzy's
# diff_drive_controller) keeps the age under 20 ms; ground_truth is left out, as it equals odom
# without odometry noise.
CLOSED_LOOP_ODOM_RATE = 50.0
LEADER_TOPICS = ['odom', 'scan', 'leader_reference', 'leader_distance', 'leader_pose', 'cmd_vel',
                 'leader/odom']


def log(message):
    print('record_bags: %s' % message, flush=True)


class RecordingError(RuntimeError):
    """A recording did not produce what it should (the message says what)."""


def ros_environment(domain):
    """os.environ for a child ROS process: loopback discovery, the private domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain)
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    env['PYTHONPATH'] = REPO + os.pathsep + env.get('PYTHONPATH', '')
    return env


class Child:
    """One subprocess (``python -m MODULE ARGS``) whose output is logged and can be waited on."""

    def __init__(self, name, module, args, env, log_dir):
        self.name = name
        self.lines = []
        self._cond = threading.Condition()
        self._log = open(os.path.join(log_dir, '%s.log' % name), 'w')
        self.proc = subprocess.Popen(
            [sys.executable, '-m', module] + list(args), cwd=REPO, env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self._log.write(line)
            self._log.flush()
            with self._cond:
                self.lines.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for(self, *fragments, timeout, fail=()):
        """Wait until a line contains any of ``fragments``; returns it. Raises RecordingError on
        timeout, on exit, or on a line containing one of ``fail``."""
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    if any(f in line for f in fail):
                        raise RecordingError('%s: %s' % (self.name, line))
                    if any(f in line for f in fragments):
                        return line
                seen = len(self.lines)
                if self.proc.poll() is not None and not self._reader.is_alive():
                    raise RecordingError('%s exited (status %s) before %r' % (
                        self.name, self.proc.returncode, fragments[0]))
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise RecordingError('%s: no %r within %.0f s' % (
                        self.name, fragments[0], timeout))
                self._cond.wait(min(remaining, 0.5))

    def stop(self, timeout=15.0):
        """SIGINT, then SIGTERM, then SIGKILL (this process only); returns the exit status."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            self.proc.send_signal(sig)
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        self._reader.join(5.0)
        self._log.close()
        return self.proc.returncode

    def tail(self, count=15):
        return '\n'.join('    %s| %s' % (self.name, line) for line in self.lines[-count:])


class Session:
    """The children of one recording; all are stopped (in reverse order) on exit."""

    def __init__(self, env, log_dir):
        self.env, self.log_dir, self.children = env, log_dir, []

    def start(self, name, module, *args):
        log('  start %s' % name)
        child = Child(name, module, args, self.env, self.log_dir)
        self.children.append(child)
        return child

    def __enter__(self):
        return self

    def __exit__(self, kind, error, trace):
        for child in reversed(self.children):
            if child.proc.poll() is None:
                child.stop()
        if kind is not None:
            for child in self.children:
                print(child.tail(), file=sys.stderr, flush=True)
        return False


def node_args(params_file=None, **params):
    args = ['--ros-args']
    if params_file:
        args += ['--params-file', os.path.join(CONFIG, params_file)]
    for key, value in params.items():
        if isinstance(value, bool):
            value = 'true' if value else 'false'
        args += ['-p', '%s:=%s' % (key, value)]
    return args


def recorder(session, bag, topics):
    child = session.start('bag_record', 'robust_tracker.bags.record', '-o', bag, '--topics',
                          *topics, '--progress-period', '5')
    child.wait_for('recording', timeout=30.0)
    return child


def wait_subscribed(child, topics, timeout=30.0):
    for topic in topics:
        name = topic if topic.startswith('/') else '/' + topic
        child.wait_for('subscribed to %s ' % name, timeout=timeout)


def finish_recording(child):
    code = child.stop()
    line = next((l for l in reversed(child.lines) if 'wrote' in l), None)
    if code != 0 or line is None:
        raise RecordingError('bag_record exited with status %s' % code)
    log('  %s' % line.split(': ', 1)[-1])


# --------------------------------------------------------------------------------------------
# the bags
# --------------------------------------------------------------------------------------------
def record_reference(trajectory):
    def record(session, bag):
        rec = recorder(session, bag, ['path'])
        session.start('reference_publisher', 'robust_tracker.nodes.reference_publisher',
                      *node_args('reference_publisher.yaml', trajectory=trajectory))
        wait_subscribed(rec, ['path'])
        time.sleep(1.5)   # transient-local: the one message follows the match within ms
        finish_recording(rec)
    return record


def record_closed_loop(session, bag):
    from robust_tracker.reference.trajectories import builtin_trajectory
    trajectory = 'abrupt'
    duration = builtin_trajectory(trajectory).duration
    session.start('pioneer_sim_node', 'robust_tracker.nodes.pioneer_sim_node',
                        *node_args('pioneer_sim_node.yaml', start_at_trajectory=trajectory,
                                   publish_scan=False, seed=1, odom_rate=CLOSED_LOOP_ODOM_RATE))
    tracker = session.start('tracker_node', 'robust_tracker.nodes.tracker_node',
                            *node_args('tracker_node.yaml'))
    rec = recorder(session, bag, CLOSED_LOOP_TOPICS)
    wait_subscribed(rec, ['odom', 'cmd_vel', 'tracking_error'])
    tracker.wait_for('waiting for a path', timeout=30.0)
    session.start('reference_publisher', 'robust_tracker.nodes.reference_publisher',
                  *node_args('reference_publisher.yaml', trajectory=trajectory))
    wait_subscribed(rec, ['path'])
    tracker.wait_for('tracking timed path', timeout=30.0)
    log('  tracking %s (%.0f s of reference); waiting for the goal' % (trajectory, duration))
    line = tracker.wait_for('goal reached', timeout=duration + GOAL_MARGIN_S,
                            fail=('gave_up', 'goal was not reached', 'rejected path'))
    log('  %s' % line.split(': ', 1)[-1] if ': ' in line else line)
    time.sleep(HOLD_AFTER_GOAL_S)
    finish_recording(rec)


def leader_follower_available():
    return importlib.util.find_spec('robust_tracker.nodes.leader_follower_node') is not None


def record_leader(session, bag):
    if not leader_follower_available():
        raise RecordingError('robust_tracker.nodes.leader_follower_node does not exist yet')
    # recorder and follower nodes first, the simulator last: the bag then holds every scan and
    # odometry message from the simulation's start (but the few sent before the recorder has
    # matched the new publishers), so a replay feeds leader_follower_node what it saw live
    rec = recorder(session, bag, LEADER_TOPICS)
    session.start('leader_follower_node', 'robust_tracker.nodes.leader_follower_node',
                  *node_args('leader_follower_node.yaml'))
    session.start('tracker_node', 'robust_tracker.nodes.tracker_node',
                  *(node_args('tracker_node.yaml') + ['-r', 'path:=leader_reference']))
    wait_subscribed(rec, ['leader_reference', 'leader_distance', 'leader_pose', 'cmd_vel'])
    session.start('pioneer_sim_node', 'robust_tracker.nodes.pioneer_sim_node',
                  *node_args('pioneer_sim_node.yaml', leader_mode='trajectory',
                             leader_trajectory=LEADER_TRAJECTORY,
                             leader_start_delay=LEADER_START_DELAY, seed=1))
    wait_subscribed(rec, ['odom', 'scan', 'leader/odom'])
    log('  recording %.0f s of leader following (%s, leader starts after %.0f s)' % (
        LEADER_DURATION_S, LEADER_TRAJECTORY, LEADER_START_DELAY))
    time.sleep(LEADER_DURATION_S)
    finish_recording(rec)


CONVOY_ROBOTS = 3            # robot_0 tracks the path, robot_1 and robot_2 follow with their lasers
CONVOY_END_MARGIN_S = 1.0    # s recorded after robot_0's reference ends
CONVOY_LEAD_IN_S = 2.0       # s before the reference's first point at which the recorder starts
# ground truth of every robot (the convoy figures), each follower's leader estimate, robot_0's
# path: about 2 MB for the 40 s run (odom, cmd_vel and scans are left out to keep it small;
# without odometry noise odom equals ground_truth)
CONVOY_LEAVES = ('ground_truth',)
CONVOY_FOLLOWER_LEAVES = ('leader_pose',)


def convoy_topics(names):
    return (['%s/%s' % (n, leaf) for n in names for leaf in CONVOY_LEAVES]
            + ['%s/%s' % (n, leaf) for n in names[1:] for leaf in CONVOY_FOLLOWER_LEAVES]
            + ['%s/path' % names[0]])


def record_convoy(session, bag):
    """config/convoy.yaml's convoy: one pioneer_sim_node with robot_0..robot_2 in a column,
    robot_0's tracker_node + reference_publisher (figure_eight_step), leader_follower_node
    (cooperative: the robot ahead's odom and cmd_vel as its predecessor/odom and
    predecessor/cmd_vel) + tracker_node (leader_reference) in robot_1 and robot_2, in the lab of
    config/convoy.yaml's rooms; recorded from the reference's publication to just after its end."""
    if not leader_follower_available():
        raise RecordingError('robust_tracker.nodes.leader_follower_node does not exist yet')
    from robust_tracker.evaluate.convoy import load_convoy_config
    from robust_tracker.reference.trajectories import builtin_trajectory
    config = load_convoy_config()
    names = config.names(CONVOY_ROBOTS)
    trackers, followers = [], []
    for k, name in enumerate(names):
        ns = ['-r', '__ns:=/%s' % name]
        if k:                       # cooperative: the robot ahead's odometry and command over the network
            link = ['-r', 'predecessor/odom:=/%s/odom' % names[k - 1],
                    '-r', 'predecessor/cmd_vel:=/%s/cmd_vel' % names[k - 1]]
            followers.append(session.start('%s_leader_follower_node' % name,
                                           'robust_tracker.nodes.leader_follower_node',
                                           *(node_args('leader_follower_node.yaml', cooperative=True) + ns + link)))
        remap = ['-r', 'path:=leader_reference'] if k else []
        trackers.append(session.start('%s_tracker_node' % name, 'robust_tracker.nodes.tracker_node',
                                      *(node_args('tracker_node.yaml') + ns + remap)))
    walls = {}
    if config.walls():              # the lab of config/convoy.yaml's rooms
        walls['walls'] = '[%s]' % ', '.join('%r' % v for segment in config.walls() for v in segment)
    sim = session.start('pioneer_sim_node', 'robust_tracker.nodes.pioneer_sim_node',
                        *node_args('pioneer_sim_node.yaml', robots='[%s]' % ', '.join(names),
                                   start_at_trajectory=config.trajectory,
                                   robot_spacing=config.spacing, seed=1, **walls))
    sim.wait_for('simulating', timeout=30.0)
    for child in trackers:
        child.wait_for('waiting for a path', timeout=30.0)
    for child in followers:
        child.wait_for('following the leader seen in', timeout=30.0)
    session.start('%s_reference_publisher' % names[0], 'robust_tracker.nodes.reference_publisher',
                  *(node_args('reference_publisher.yaml', trajectory=config.trajectory,
                              start_delay=config.reference_delay)
                    + ['-r', '__ns:=/%s' % names[0]]))
    published = time.monotonic()
    trackers[0].wait_for('tracking timed path', timeout=30.0)
    # the robots stand still until the reference's first point: the recording starts shortly before
    time.sleep(max(0.0, config.reference_delay - CONVOY_LEAD_IN_S - (time.monotonic() - published)))
    topics = convoy_topics(names)
    rec = recorder(session, bag, topics)
    wait_subscribed(rec, topics)
    end = published + config.reference_delay + builtin_trajectory(config.trajectory).duration
    log('  recording the convoy of %d robots on %s (%.0f s)' % (
        len(names), config.trajectory, end + CONVOY_END_MARGIN_S - time.monotonic()))
    time.sleep(max(0.0, end + CONVOY_END_MARGIN_S - time.monotonic()))
    finish_recording(rec)


BAGS = {
    'reference_abrupt': (record_reference('abrupt'), {'/path': 1}),
    'reference_sinusoid': (record_reference('sinusoid'), {'/path': 1}),
    'closed_loop_abrupt': (record_closed_loop, {'/odom': 2500, '/cmd_vel': 500, '/path': 1,
                                                 '/tracking_error': 400}),
    'leader_following': (record_leader, {'/odom': 300, '/scan': 150, '/leader_reference': 50,
                                         '/leader_distance': 50, '/cmd_vel': 150,
                                         '/leader/odom': 300}),
    'convoy_3_robots': (record_convoy, dict(
        [('/robot_%d/ground_truth' % k, 700) for k in range(CONVOY_ROBOTS)]
        + [('/robot_%d/leader_pose' % k, 250) for k in range(1, CONVOY_ROBOTS)]
        + [('/robot_0/path', 1)])),
}


def check_bag(path, minimum):
    """Raise RecordingError unless the bag opens and holds at least ``minimum`` per topic."""
    from robust_tracker.bags import storage as bag_io
    with bag_io.open_bag(path) as reader:
        counts = {name: info.count for name, info in reader.topics.items()}
    short = ['%s: %d < %d' % (t, counts.get(t, 0), n) for t, n in minimum.items()
             if counts.get(t, 0) < n]
    if short:
        raise RecordingError('%s is short of messages (%s)' % (path, ', '.join(short)))
    return counts


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('names', nargs='*', metavar='NAME', help='bags to record: %s (default: all)' % ', '.join(BAGS))
    parser.add_argument('--domain', type=int, default=64,
                        help='private ROS_DOMAIN_ID of the recording (default 64)')
    parser.add_argument('--output-dir', default=HERE, help='where the bags go (default: bags/)')
    options = parser.parse_args(argv)
    if not 0 <= options.domain <= 232:
        parser.error('--domain must be 0..232')
    unknown = [n for n in options.names if n not in BAGS]
    if unknown:
        parser.error('unknown bag(s) %s (choose from %s)' % (', '.join(unknown), ', '.join(BAGS)))
    names = options.names or list(BAGS)
    env = ros_environment(options.domain)
    os.makedirs(options.output_dir, exist_ok=True)
    failed = []
    for name in names:
        record, minimum = BAGS[name]
        target = os.path.join(options.output_dir, name)
        work = tempfile.mkdtemp(prefix='record_%s_' % name)
        started = time.monotonic()
        log('%s: recording (domain %d, logs in %s)' % (name, options.domain, work))
        try:
            bag = os.path.join(work, name)
            with Session(env, work) as session:
                record(session, bag)
            counts = check_bag(bag, minimum)
        except RecordingError as error:
            log('%s: FAILED: %s' % (name, error))
            failed.append(name)
            continue
        if os.path.exists(target):
            shutil.rmtree(target)
        shutil.move(bag, target)
        shutil.rmtree(work, ignore_errors=True)
        size = sum(os.path.getsize(os.path.join(target, f)) for f in os.listdir(target))
        log('%s: done in %.0f s, %.0f kB, %s' % (
            name, time.monotonic() - started, size / 1024.0,
            ', '.join('%s %d' % (t, counts[t]) for t in sorted(counts))))
    if failed:
        log('failed: %s' % ', '.join(failed))
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
