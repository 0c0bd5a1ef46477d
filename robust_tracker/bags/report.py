"""bag_report: tracking metrics and paper-style figures from a recorded bag (no ROS needed).

    bag_report BAG [--output DIR] [--json] [--odom-topic T] [--path-topic T] [--cmd-topic T]
                   [--error-topic T] [--distance-topic T] [--goal-tolerance M]

From the robot's odometry (nav_msgs/Odometry) and the reference (nav_msgs/Path) in BAG, prints the
metrics of :func:`robust_tracker.evaluate.metrics.tracking_metrics` in the evaluator's format (``--json``:
one JSON object, infinities as null) and writes PNG figures (matplotlib Agg) in the layout of the
paper's Figs. 10-13 into DIR (default ``output/report_<bag name>``):

- ``xy_plane.png``: reference and robot in the xy-plane (Figs. 10a, 12a, 13a);
- ``xy_time.png``: x(t) and y(t), reference against robot (Figs. 10b, 11);
- ``error.png``: position error and cross-track error over time (with a path);
- ``distance.png``: leader-follower distance over time (Fig. 13b, when the bag has one).

Topics are found by type, preferring the names ``odom``, ``path``, ``cmd_vel`` and
``tracking_error`` (any namespace); the options choose others. The reference is the last Path
message, converted as the tracker node does (:func:`robust_tracker.nodes.conversions.path_to_trajectory`):
strictly increasing pose stamps make it *timed*. The tracker starts a timed path at
``max(first pose stamp, the time it accepted the path)``; the report takes the acceptance time
from the tracker's first ``tracking_error`` message, else from the Path's arrival in the bag, and
compares the odometry samples from that start on with ``trajectory.sample(t - start)``. An
untimed path is geometry only (position error = cross-track error), measured from its arrival.
Odometry times are header stamps (receive times when zero). The tracker's own ``tracking_error``
(geometry_msgs/Vector3Stamped: x position error, y signed cross-track error) is drawn in the
error figure beside the errors recomputed from odometry.

The leader-follower distance is read from ``--distance-topic``, else from a topic named
``leader_distance``, when its type is std_msgs/Float64 or Float32 (the value),
geometry_msgs/Point or PointStamped (its norm: the leader relative to the follower) or
std_msgs/Float64MultiArray with a layout dimension labelled ``distance`` or ``leader_distance``
(that element).

A bag without a Path (the real Neato bags) gets the odometry figures and a note that metrics need
a path. An unfinished recording (``bag_record`` killed, no ``metadata.yaml``) is recovered first
(:func:`robust_tracker.bags.storage.recover_bag`, one warning line). A missing, truncated or
corrupted bag exits with status 2 and one line on stderr.
"""
import json
import math
import os
import sys

import numpy as np

from . import storage
from .record import OneLineParser, finite_number
from ..evaluate.metrics import json_ready
from ..evaluate.plotting import RunTrace, write_figure_files

PROG = 'bag_report'
ODOMETRY = 'nav_msgs/msg/Odometry'
PATH = 'nav_msgs/msg/Path'
TWISTS = ('geometry_msgs/msg/Twist', 'geometry_msgs/msg/TwistStamped')
TRACKING_ERROR = 'geometry_msgs/msg/Vector3Stamped'
DISTANCE_TYPES = ('std_msgs/msg/Float64', 'std_msgs/msg/Float32', 'geometry_msgs/msg/Point',
                  'geometry_msgs/msg/PointStamped', 'std_msgs/msg/Float64MultiArray')
_DISTANCE_LABELS = ('distance', 'leader_distance')


class ReportError(ValueError):
    """The bag lacks what the report needs (the message says what)."""


def _stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def _pick_topic(topics, types, preferred, explicit, what):
    """The topic to use: ``explicit`` (checked), else one named ``preferred``, else the first."""
    if explicit:
        name = explicit if explicit.startswith('/') else '/' + explicit
        if name not in topics:
            raise ReportError('no topic %s in the bag' % name)
        if topics[name].msgtype not in types:
            raise ReportError('%s is %s, not %s' % (name, topics[name].msgtype, ' or '.join(types)))
        return name
    candidates = sorted(name for name, info in topics.items() if info.msgtype in types)
    if preferred and '/' + preferred in candidates:
        return '/' + preferred       # /odom before /leader/odom
    for name in candidates:
        if name.rsplit('/', 1)[-1] == preferred:
            return name
    return candidates[0] if candidates else None


# --------------------------------------------------------------------------------------------
# Reading the bag
# --------------------------------------------------------------------------------------------

class RunData:
    """Series read from a bag: odometry, reference path, commands, leader-follower distance."""

    def __init__(self):
        self.odom_topic = self.path_topic = self.cmd_topic = self.distance_topic = None
        self.error_topic = None
        self.odom_t = self.odom_x = self.odom_y = None          # absolute s, m, m
        self.path_msg = None
        self.path_arrival = None   # receive time [s] of the first copy of the last path
        self.path_count = 0
        self.cmd_t = self.cmd_v = self.cmd_w = None
        self.error_t = self.error_position = self.error_cross = None   # tracker's own, s, m, m
        self.distance_t = self.distance = None
        self.leader_topic = None
        self.leader_x = self.leader_y = None   # the leader's own odometry (Fig. 13a), m
        self.frames = set()
        self.clock_offset = 0.0    # receive clock minus the odometry stamps' clock [s]


def _distance_value(message, msgtype):
    if msgtype in ('std_msgs/msg/Float64', 'std_msgs/msg/Float32'):
        return float(message.data)
    if msgtype == 'geometry_msgs/msg/Point':
        return math.hypot(message.x, message.y)
    if msgtype == 'geometry_msgs/msg/PointStamped':
        return math.hypot(message.point.x, message.point.y)
    labels = [dim.label for dim in message.layout.dim]
    for label in _DISTANCE_LABELS:
        if label in labels:
            index = labels.index(label) + message.layout.data_offset
            return float(message.data[index]) if index < len(message.data) else None
    return None


def read_run(reader, odom_topic=None, path_topic=None, cmd_topic=None, distance_topic=None,
             error_topic=None):
    """Read the series of a run from an open :class:`~robust_tracker.storage.BagReader`."""
    topics = reader.topics
    data = RunData()
    data.odom_topic = _pick_topic(topics, (ODOMETRY,), 'odom', odom_topic, 'odometry')
    if data.odom_topic is None:
        raise ReportError('no nav_msgs/msg/Odometry topic in the bag')
    data.path_topic = _pick_topic(topics, (PATH,), 'path', path_topic, 'path')
    data.cmd_topic = _pick_topic(topics, TWISTS, 'cmd_vel', cmd_topic, 'command')
    found = _pick_topic(topics, (TRACKING_ERROR,), 'tracking_error', error_topic, 'error')
    if error_topic or (found and found.rsplit('/', 1)[-1] == 'tracking_error'):
        data.error_topic = found
    if distance_topic:
        data.distance_topic = _pick_topic(topics, DISTANCE_TYPES, None, distance_topic, 'distance')
    else:
        found = [t for t in sorted(topics)
                 if t.rsplit('/', 1)[-1] == 'leader_distance' and topics[t].msgtype in DISTANCE_TYPES]
        data.distance_topic = found[0] if found else None
    leaders = [t for t in sorted(topics) if t.endswith('/leader/odom') and t != data.odom_topic
               and topics[t].msgtype == ODOMETRY]
    data.leader_topic = leaders[0] if leaders else None
    wanted = [t for t in (data.odom_topic, data.path_topic, data.cmd_topic, data.distance_topic,
                          data.error_topic, data.leader_topic) if t]
    types = {name: info.msgtype for name, info in topics.items()}
    # rows are (header stamp or NaN, receive time, values...): stamps and the recorder's receive
    # times may run on different clocks (sim time, a robot's clock), see _to_stamp_clock
    odom, cmd, distance, errors, leader = [], [], [], [], []
    last_path_bytes = None
    for topic, received_ns, raw in reader.messages(wanted):
        received = received_ns * 1e-9
        if topic == data.path_topic:
            data.path_count += 1
            if raw != last_path_bytes:   # a republished identical path keeps its first arrival
                last_path_bytes = raw
                data.path_msg, data.path_arrival = reader.deserialize(PATH, raw), received
            continue
        message = reader.deserialize(types[topic], raw)
        header = getattr(message, 'header', None)
        stamp = (_stamp_s(header.stamp) or math.nan) if header is not None else math.nan
        if topic == data.leader_topic:
            position = message.pose.pose.position
            leader.append((position.x, position.y))
            continue
        if topic == data.odom_topic:
            position = message.pose.pose.position
            odom.append((stamp, received, position.x, position.y))
            data.frames.add(header.frame_id)
        elif topic == data.error_topic:
            errors.append((stamp, received, message.vector.x, message.vector.y))
        elif topic == data.cmd_topic:
            twist = message.twist if hasattr(message, 'twist') else message
            cmd.append((stamp, received, twist.linear.x, twist.angular.z))
        elif topic == data.distance_topic:
            value = _distance_value(message, topics[topic].msgtype)
            if value is not None and math.isfinite(value):
                distance.append((stamp, received, value))
    if not odom:
        raise ReportError('%s has no messages' % data.odom_topic)
    rows = np.array(odom, dtype=float)
    stamped = np.isfinite(rows[:, 0])
    # offset of the receive clock from the odometry stamps' clock (a latency when they agree)
    data.clock_offset = float(np.median(rows[stamped, 1] - rows[stamped, 0])) if stamped.any() else 0.0
    rows = _to_stamp_clock(rows, data.clock_offset)
    rows = rows[np.isfinite(rows).all(axis=1)]
    if rows.shape[0] == 0:
        raise ReportError('%s has no finite odometry sample' % data.odom_topic)
    data.odom_t, data.odom_x, data.odom_y = rows[:, 0], rows[:, 1], rows[:, 2]
    if data.path_arrival is not None:
        data.path_arrival -= data.clock_offset
    if cmd:
        arr = _to_stamp_clock(np.array(cmd, dtype=float), data.clock_offset)
        data.cmd_t, data.cmd_v, data.cmd_w = arr[:, 0], arr[:, 1], arr[:, 2]
    if errors:
        arr = _to_stamp_clock(np.array(errors, dtype=float), data.clock_offset)
        arr = arr[np.isfinite(arr).all(axis=1)]
        if arr.size:
            data.error_t, data.error_position, data.error_cross = arr[:, 0], arr[:, 1], arr[:, 2]
    if leader:
        arr = np.array(leader, dtype=float)
        arr = arr[np.isfinite(arr).all(axis=1)]
        data.leader_x, data.leader_y = arr[:, 0], arr[:, 1]
    if distance:
        arr = _to_stamp_clock(np.array(distance, dtype=float), data.clock_offset)
        data.distance_t, data.distance = arr[:, 0], arr[:, 1]
    elif distance_topic:
        raise ReportError('%s holds no leader-follower distance' % data.distance_topic)
    return data


def _to_stamp_clock(rows, offset):
    """Rows (stamp or NaN, receive time, values...) as (time, values...) sorted by time: the
    stamp, or the receive time moved to the stamps' clock when a message has no stamp."""
    times = np.where(np.isfinite(rows[:, 0]), rows[:, 0], rows[:, 1] - offset)
    out = np.column_stack([times, rows[:, 2:]])
    return out[np.argsort(out[:, 0], kind='stable')]


def path_trajectory(data):
    """The reference of a run: ``(trajectory, start_s)``.

    The last Path message as the tracker node converts it; a timed trajectory is returned with
    its time origin moved to its first point (``t - t[0]``) and ``start_s`` the clock time [s]
    at which the tracker made that point the reference: ``max(t[0], acceptance)``, acceptance
    being the tracker's first ``tracking_error`` stamp after the path arrived, else the arrival.
    For an untimed path ``start_s`` is the acceptance time.
    """
    from ..nodes.conversions import path_to_trajectory
    from ..reference.trajectories import Trajectory
    trajectory = path_to_trajectory(data.path_msg)
    accepted = data.path_arrival
    if data.error_t is not None:
        after = data.error_t[data.error_t >= data.path_arrival - 1.0]
        if after.size:
            accepted = float(after[0])
    if not trajectory.timed:
        return trajectory, float(accepted)
    first = float(trajectory.t[0])
    shifted = Trajectory(trajectory.name, trajectory.t - first, trajectory.x, trajectory.y,
                         trajectory.theta, timed=True)
    return shifted, max(first, float(accepted))


# --------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------

def run_metrics(data, goal_tolerance=None):
    """``(metrics, trajectory, start_s, note)``; metrics is None (with a note) without a path."""
    from ..evaluate.metrics import MetricsError, tracking_metrics
    from ..reference.trajectories import TrajectoryError
    if data.path_msg is None:
        return None, None, None, 'no nav_msgs/Path message in the bag: tracking metrics need a path'
    try:
        trajectory, start = path_trajectory(data)
    except TrajectoryError as error:
        return None, None, None, 'the path is unusable (%s): tracking metrics need a path' % error
    keep = data.odom_t >= start
    if not np.any(keep):
        return None, trajectory, start, 'no odometry after the reference starts: no metrics'
    times = data.odom_t[keep] - start
    v_cmd = w_cmd = None
    if data.cmd_t is not None:
        in_run = data.cmd_t >= start
        if np.any(in_run):
            v_cmd, w_cmd = data.cmd_v[in_run], data.cmd_w[in_run]
    try:
        metrics = tracking_metrics(times, data.odom_x[keep], data.odom_y[keep], trajectory,
                                   v_cmd=v_cmd, w_cmd=w_cmd, goal_tolerance=goal_tolerance)
    except MetricsError as error:
        raise ReportError('cannot compute metrics: %s' % error) from None
    return metrics, trajectory, start, None


def leader_following_metrics(data, join_distance=None):
    """Figures of a leader-following run (paper §6.1, Fig. 13), or None without a leader track:
    the follower's distance to the leader's own track (Fig. 13a) from the first time it came
    within ``join_distance`` [m] of it (default: ``reference.crumb_spacing`` of the leader
    follower's config), and the spread of the leader-follower distance (Fig. 13b)."""
    if data.leader_x is None or data.leader_x.size < 2 or data.odom_x is None:
        return None
    from ..perception.config import load_leader_follower_config
    from ..reference.trajectories import Trajectory, TrajectoryError
    if join_distance is None:
        join_distance = load_leader_follower_config().reference.crumb_spacing
    track = np.column_stack([data.leader_x, data.leader_y])
    keep = np.concatenate([[True], np.hypot(*np.diff(track, axis=0).T) > 1e-6])
    metrics = {}
    try:
        path = Trajectory.from_path('leader', track[keep, 0], track[keep, 1])
    except TrajectoryError:
        path = None
    if path is not None:
        cross = np.asarray(path.project(data.odom_x, data.odom_y)[1])
        joined = np.flatnonzero(cross <= join_distance)
        if joined.size:
            after = cross[joined[0]:]
            metrics['follower_rms_distance_to_leader_track_m'] = float(np.sqrt(np.mean(after ** 2)))
            metrics['follower_max_distance_to_leader_track_m'] = float(np.max(after))
            metrics['follower_joined_leader_track_s'] = float(
                data.odom_t[joined[0]] - data.odom_t[0])
    if data.distance is not None and data.distance.size:
        metrics['leader_distance_p5_m'] = float(np.percentile(data.distance, 5))
        metrics['leader_distance_p95_m'] = float(np.percentile(data.distance, 95))
        metrics['leader_distance_std_m'] = float(np.std(data.distance))
    return metrics or None


# --------------------------------------------------------------------------------------------
# Several robots (a convoy or a formation: <ns>/ground_truth for each)
# --------------------------------------------------------------------------------------------

class RobotsData:
    """Series of every robot of a multi-robot bag, keyed by namespace, in namespace order:
    ground truth and odometry rows (t, x, y, theta), leader estimates (t, x, y) of followers
    (``<ns>/leader_pose``), and the first robot's reference rows (t, x, y) (``<ns>/path``)."""

    def __init__(self, names):
        self.names = names
        self.truths, self.odoms, self.estimates = {}, {}, {}
        self.reference = None


def _natural_key(name):
    head = name.rstrip('0123456789')
    tail = name[len(head):]
    return (head, int(tail) if tail else -1)


def read_robots(reader):
    """A :class:`RobotsData` when the bag holds the ground truth of two or more namespaced
    robots (``/<ns>/ground_truth``, nav_msgs/Odometry), else ``None``."""
    from ..nodes.conversions import path_to_trajectory
    from ..reference.trajectories import TrajectoryError
    topics = reader.topics
    names = sorted((name[1:-len('/ground_truth')] for name, info in topics.items()
                    if name.endswith('/ground_truth') and name.count('/') == 2
                    and info.msgtype == ODOMETRY), key=_natural_key)
    if len(names) < 2:
        return None
    robots = RobotsData(names)
    wanted = {}
    for name in names:
        for leaf, key in (('ground_truth', 'truth'), ('odom', 'odom'), ('leader_pose', 'estimate'),
                          ('path', 'path')):
            topic = '/%s/%s' % (name, leaf)
            if topic in topics:
                wanted[topic] = (name, key, topics[topic].msgtype)
    rows = {(name, key): [] for name, key, _ in wanted.values()}
    last_path = None
    for topic, _received, raw in reader.messages(list(wanted)):
        name, key, msgtype = wanted[topic]
        if key == 'path':
            if name == names[0]:
                last_path = reader.deserialize(msgtype, raw)
            continue
        message = reader.deserialize(msgtype, raw)
        stamp = _stamp_s(message.header.stamp)
        if key == 'estimate':
            if msgtype == 'geometry_msgs/msg/PointStamped':
                rows[name, key].append((stamp, message.point.x, message.point.y))
            continue
        pose = message.pose.pose
        q = pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        rows[name, key].append((stamp, pose.position.x, pose.position.y, yaw))
    for (name, key), values in rows.items():
        if not values:
            continue
        target = {'truth': robots.truths, 'odom': robots.odoms, 'estimate': robots.estimates}[key]
        target[name] = np.array(values, dtype=float)
    if len(robots.truths) < 2:
        return None
    robots.names = [name for name in names if name in robots.truths]
    if last_path is not None and last_path.poses:
        try:
            trajectory = path_to_trajectory(last_path)
        except TrajectoryError:
            trajectory = None
        if trajectory is not None and trajectory.timed:
            robots.reference = np.column_stack([trajectory.t, trajectory.x, trajectory.y])
    return robots


def convoy_metrics_of(robots):
    """The convoy figures of :func:`robust_tracker.evaluate.convoy.convoy_metrics` for the robots
    of a bag (in namespace order, each following the one before; ``config/convoy.yaml``), or
    ``None`` when no follower published a leader estimate (not a convoy: e.g. a formation)."""
    from ..evaluate.convoy import convoy_metrics, load_convoy_config
    if not robots.estimates:
        return None
    config = load_convoy_config().metrics
    return convoy_metrics(robots.names, robots.truths, robots.estimates, config,
                          reference=robots.reference, odoms=robots.odoms or None)


def draw_robot_figures(robots, convoy, directory, title):
    """All robots in the xy-plane and, for a convoy, each follower's spacing error over time."""
    from ..evaluate.convoy import draw_convoy_figures, load_convoy_config, spacing_errors
    config = load_convoy_config().metrics
    errors = (spacing_errors(robots.names, robots.truths, config.follow_distance)
              if convoy is not None else [])
    return draw_convoy_figures(robots.names, robots.truths, errors, directory, title,
                               config.follow_distance, band=config.band, reference=robots.reference)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------

def draw_figures(data, trajectory, start, directory, title):
    """The paper's figure layout of a recorded run as separate PNGs (:mod:`..evaluate.plotting`);
    returns their paths."""
    origin = start if start is not None else data.odom_t[0]
    trace = RunTrace(data.odom_t - origin, data.odom_x, data.odom_y, trajectory,
                     robot_label='robot (odometry)',
                     time_note=' (from the reference start)' if start is not None else '')
    if data.leader_x is not None and data.leader_x.size:
        trace.leader_xy = (data.leader_x, data.leader_y)
        trace.leader_label = 'leader (%s)' % data.leader_topic
    if data.error_t is not None:
        trace.tracker_error = (data.error_t - origin, data.error_position, data.error_cross)
    distance_label = 't [s]'
    if data.distance is not None:
        # a follower's reference is a stream of short paths: time from the bag's start instead
        first = data.odom_t[0] if data.path_count > 1 else origin
        trace.distance = (data.distance_t - first, data.distance)
        trace.distance_label = data.distance_topic
        if data.path_count > 1:
            distance_label = 't [s] (from the first odometry)'
    return write_figure_files(trace, directory, title, distance_label)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

def _fmt(value, scale=1.0, unit=''):
    return 'n/a' if value is None else '%.3f%s' % (value * scale, unit)


def _print_convoy(convoy):
    print('convoy (follow distance %.2f m, leader speed step at %s s):'
          % (convoy['follow_distance_m'], _fmt(convoy['speed_step_s'])))
    for f in convoy['followers']:
        print('  %-10s behind %-10s spacing min %s  mean %s  max %s m  caught up at %s s  '
              'wrong-target scans %d/%d  peak error after step %s m  string stability %s'
              % (f['name'], f['predecessor'], _fmt(f['spacing_min_m']), _fmt(f['spacing_mean_m']),
                 _fmt(f['spacing_max_m']), _fmt(f['caught_up_s']), f['wrong_target_scans'],
                 f['judged_scans'], _fmt(f['peak_error_after_step_m']),
                 _fmt(f['string_stability_ratio'])))


def build_parser():
    parser = OneLineParser(
        prog=PROG, description='Tracking metrics and paper-style figures from a recorded bag.')
    parser.add_argument('bag', help='rosbag2 folder, .mcap/.db3 file or ROS 1 .bag')
    parser.add_argument('--output', metavar='DIR', default=None,
                        help='folder for the PNG figures (default: output/report_<bag name>)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--odom-topic', metavar='T', help='nav_msgs/Odometry topic (default: odom)')
    parser.add_argument('--path-topic', metavar='T', help='nav_msgs/Path topic (default: path)')
    parser.add_argument('--cmd-topic', metavar='T', help='Twist command topic (default: cmd_vel)')
    parser.add_argument('--error-topic', metavar='T', help='the tracker\'s Vector3Stamped errors '
                        '(default: tracking_error)')
    parser.add_argument('--distance-topic', metavar='T',
                        help='leader-follower distance topic (std_msgs/Float64; default: '
                        'leader_distance or tracking_error when present)')
    parser.add_argument('--goal-tolerance', type=finite_number, metavar='M', default=None,
                        help='"at the goal" radius [m] (default: config/trajectories.yaml)')
    return parser


def _fail(message):
    print('%s: error: %s' % (PROG, message), file=sys.stderr, flush=True)
    return 2


def summarize(options, draw=True):
    """The report of the bag named in ``options`` (parsed :func:`build_parser` arguments): its
    summary dict (metrics, topics, figure paths; ``convoy`` for a bag of several robots), the
    figures written when ``draw``. Raises the errors :func:`report` turns into status 2."""
    bag_name = os.path.basename(os.path.normpath(options.bag)) or 'bag'
    directory = options.output or os.path.join('output', 'report_%s' % os.path.splitext(bag_name)[0])
    with storage.open_bag(options.bag) as reader:
        if reader.recovered is not None:
            print('%s: warning: %s' % (PROG, reader.recovered.describe()), file=sys.stderr,
                  flush=True)
        data = read_run(reader, options.odom_topic, options.path_topic, options.cmd_topic,
                        options.distance_topic, options.error_topic)
        robots = read_robots(reader)
    metrics, trajectory, start, note = run_metrics(data, options.goal_tolerance)
    figures = draw_figures(data, trajectory, start, directory, bag_name) if draw else []
    summary = {
        'bag': options.bag,
        'odom_topic': data.odom_topic,
        'odom_samples': int(data.odom_t.size),
        'path_topic': data.path_topic,
        'tracking_error_topic': data.error_topic,
        'distance_topic': data.distance_topic if data.distance is not None else None,
    }
    if data.distance is not None:
        summary['min_leader_distance_m'] = float(np.min(data.distance))
        summary['mean_leader_distance_m'] = float(np.mean(data.distance))
    following = leader_following_metrics(data) if data.path_count > 1 else None
    if metrics is not None:
        summary.update(metrics)
    elif following is None:
        summary['note'] = note
    if following is not None:
        summary.update(following)
    if robots is not None:
        summary['convoy'] = convoy_metrics_of(robots)
        if draw:
            figures = figures + draw_robot_figures(robots, summary['convoy'], directory, bag_name)
    summary['figures'] = figures
    summary['_frames'] = data.frames
    return summary


def report(args=None):
    """``(exit status, summary or None)`` of ``bag_report`` with the argument list ``args``; the
    summary is printed (``--json``: one JSON object)."""
    from ..config import ConfigError
    from ..evaluate.metrics import MetricsError
    from ..evaluate.convoy import ConvoyError
    options = build_parser().parse_args(sys.argv[1:] if args is None else args)
    if options.goal_tolerance is not None and not options.goal_tolerance > 0:
        return _fail('--goal-tolerance must be > 0 m'), None
    try:
        summary = summarize(options)
    except (storage.BagError, ReportError, ConfigError, MetricsError, ConvoyError) as error:
        return _fail(error), None
    except OSError as error:
        return _fail('cannot write the figures (%s)' % (error.strerror or error)), None
    frames = summary.pop('_frames')
    if options.json:
        print(json.dumps(json_ready(summary), sort_keys=True))
    else:
        for key, value in summary.items():
            if key == 'figures':
                for path in value:
                    print('%-28s %s' % ('figure', path))
            elif key == 'convoy':
                if value is not None:
                    _print_convoy(value)
            else:
                print('%-28s %s' % (key, '%.4f' % value if isinstance(value, float) else value))
    if len(frames - {''}) > 1:
        print('%s: warning: odometry in several frames: %s' % (PROG, ', '.join(sorted(frames))),
              file=sys.stderr)
    return 0, summary


def main(args=None):
    """Entry point; ``args`` is the argument list without the program name."""
    return report(args)[0]


if __name__ == '__main__':
    sys.exit(main())
