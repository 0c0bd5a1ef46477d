"""Replaying a robot bag's scans through the leader tracker (rosbags through :mod:`.storage`,
no ROS needed)."""
import math
from dataclasses import dataclass

import numpy as np

from ..perception.config import DetectionInputError, load_leader_follower_config
from ..perception.leader_tracker import LeaderState, LeaderTracker


def _yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _stamp(header):
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


@dataclass(frozen=True)
class BagReplay:
    """Result of :func:`replay_bag`: one entry per scan (odom-frame ego poses, tracker outputs)."""

    stamps: np.ndarray          # (n,) s, scan header stamps
    ego_poses: np.ndarray       # (n, 3) odometry pose of the robot at each scan
    estimates: tuple            # (n,) LeaderEstimate
    laser_mount: tuple          # (x, y, yaw) laser in the odometry child frame, from /tf_static


def _laser_mount_from_tf(static, base_frame, laser_frame):
    """Compose the planar transform base_frame -> laser_frame from /tf_static edges."""
    x, y, yaw = 0.0, 0.0, 0.0
    frame = laser_frame
    chain = []
    for _ in range(len(static) + 1):
        if frame == base_frame:
            break
        if frame not in static:
            raise DetectionInputError('no /tf_static path from %r to %r' % (base_frame, laser_frame))
        parent, edge = static[frame]
        chain.append(edge)
        frame = parent
    for ex, ey, eyaw in reversed(chain):      # base -> ... -> laser
        c, s = math.cos(yaw), math.sin(yaw)
        x, y, yaw = x + c * ex - s * ey, y + s * ex + c * ey, yaw + eyaw
    return (x, y, yaw)


@dataclass(frozen=True)
class ScanRecord:
    """One ``LaserScan`` of a bag with the robot's odometry pose at its stamp."""

    stamp: float                # s
    ego_pose: tuple             # (x, y, theta) odometry frame
    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    angle_max: float

    def tracker_args(self):
        """Arguments for :meth:`LeaderTracker.update`."""
        return (self.stamp, self.ego_pose, self.ranges, self.angle_min, self.angle_increment,
                self.range_min, self.range_max, self.angle_max)


SCAN_TYPE = 'sensor_msgs/msg/LaserScan'
POSE_TYPES = ('nav_msgs/msg/Odometry', 'geometry_msgs/msg/PoseStamped')
TF_STATIC = '/tf_static'


def _pose_of(msg, msgtype):
    """(stamp, x, y, yaw, frame, child frame or None) of an Odometry or PoseStamped message."""
    pose = msg.pose.pose if msgtype == POSE_TYPES[0] else msg.pose
    child = msg.child_frame_id if msgtype == POSE_TYPES[0] else None
    return (_stamp(msg.header), pose.position.x, pose.position.y, _yaw(pose.orientation),
            msg.header.frame_id, child)


def read_scan_bag(bag_path, scan_topic='/scan', odom_topic='/odom', scan_latency=0.0, base_frame=None):
    """Scans of a bag with interpolated robot poses, and the laser mounting.

    The bag is read with :class:`.storage.BagReader` (rosbag2 mcap or sqlite3, ROS 1 ``.bag``; no
    ROS needed); only the scan, pose and ``/tf_static`` topics are decoded, so bags with custom
    message types on other topics can be read. ``odom_topic`` carries ``nav_msgs/Odometry`` or
    ``geometry_msgs/PoseStamped``; the robot pose at each scan stamp (minus ``scan_latency`` [s],
    for drivers that stamp a scan when it has been read rather than when it was taken) is
    linearly interpolated from it, heading unwrapped. The laser mounting (x, y, yaw) is the
    static transform from the pose's child frame (Odometry's ``child_frame_id``, or
    ``base_frame``) to the scan's frame. Returns ``(list of ScanRecord, laser_mount or None when
    /tf_static lacks the chain, the pose topic's frame)``; raises :class:`DetectionInputError`
    with a one-line reason for a missing topic, a wrong type or a topic without messages.
    """
    from .storage import BagError, BagReader

    scans, poses, static = [], [], {}
    odom_child = scan_frame = pose_frame = None
    try:
        with BagReader(bag_path) as reader:
            topics = reader.topics
            for topic, types, what in ((scan_topic, (SCAN_TYPE,), 'scan'), (odom_topic, POSE_TYPES, 'pose')):
                if topic not in topics:
                    raise DetectionInputError('%s: no %s topic %s (topics: %s)'
                                              % (bag_path, what, topic, ', '.join(sorted(topics)) or 'none'))
                if topics[topic].msgtype not in types:
                    raise DetectionInputError('%s: %s is %s, the %s topic must be %s'
                                              % (bag_path, topic, topics[topic].msgtype, what, ' or '.join(types)))
            pose_type = topics[odom_topic].msgtype
            wanted = [scan_topic, odom_topic] + ([TF_STATIC] if TF_STATIC in topics else [])
            for topic, _, msg in reader.decoded(wanted):
                if topic == scan_topic:
                    scan_frame = msg.header.frame_id
                    scans.append((_stamp(msg.header), np.asarray(msg.ranges, dtype=float), msg.angle_min,
                                  msg.angle_increment, msg.range_min, msg.range_max, msg.angle_max))
                elif topic == odom_topic:
                    stamp, x, y, yaw, pose_frame, child = _pose_of(msg, pose_type)
                    odom_child = child or odom_child
                    poses.append((stamp, x, y, yaw))
                else:
                    for tf in msg.transforms:
                        t = tf.transform
                        static[tf.child_frame_id] = (tf.header.frame_id,
                                                     (t.translation.x, t.translation.y, _yaw(t.rotation)))
    except BagError as error:
        raise DetectionInputError(str(error)) from None
    if not poses:
        raise DetectionInputError('%s: no messages on %s' % (bag_path, odom_topic))
    if not scans:
        raise DetectionInputError('%s: no messages on %s' % (bag_path, scan_topic))
    mount = None
    base = base_frame or odom_child
    if base is not None and scan_frame is not None:
        try:
            mount = _laser_mount_from_tf(static, base, scan_frame)
        except DetectionInputError:
            mount = None
    odom = np.array(sorted(poses))
    yaw = np.unwrap(odom[:, 3])
    records = []
    for stamp, ranges, angle_min, inc, rmin, rmax, angle_max in scans:
        when = stamp - scan_latency
        pose = (float(np.interp(when, odom[:, 0], odom[:, 1])),
                float(np.interp(when, odom[:, 0], odom[:, 2])),
                float(np.interp(when, odom[:, 0], yaw)))
        records.append(ScanRecord(stamp, pose, ranges, float(angle_min), float(inc), float(rmin),
                                  float(rmax), float(angle_max)))
    return records, mount, pose_frame


def read_truth_topics(bag_path, topics, frame):
    """Ground-truth poses of a bag: for each of ``topics`` (``geometry_msgs/PoseStamped`` or
    ``nav_msgs/Odometry``, e.g. ``/ground_truth/robot_1``) its (stamp, x, y) rows sorted by stamp,
    as ``[(topic, array (n, 3))]``. The poses must be in ``frame`` (the pose topic's). Raises
    :class:`DetectionInputError` with a one-line reason for a missing topic, a wrong type, a topic
    without messages, non-finite poses or another frame."""
    from .storage import BagError, BagReader

    rows = {topic: [] for topic in topics}
    try:
        with BagReader(bag_path) as reader:
            available = reader.topics
            for topic in topics:
                if topic not in available:
                    raise DetectionInputError('%s: no truth topic %s (topics: %s)'
                                              % (bag_path, topic, ', '.join(sorted(available)) or 'none'))
                if available[topic].msgtype not in POSE_TYPES:
                    raise DetectionInputError('%s: %s is %s, a truth topic must be %s'
                                              % (bag_path, topic, available[topic].msgtype, ' or '.join(POSE_TYPES)))
            for topic, _, msg in reader.decoded(list(topics)):
                stamp, x, y, _, msg_frame, _ = _pose_of(msg, available[topic].msgtype)
                if msg_frame != frame:
                    raise DetectionInputError('%s: %s is in frame %r, the pose topic in %r: the truth must be in the '
                                              "pose topic's frame" % (bag_path, topic, msg_frame, frame))
                if not all(math.isfinite(v) for v in (stamp, x, y)):
                    raise DetectionInputError('%s: %s has a non-finite pose at t=%r' % (bag_path, topic, stamp))
                rows[topic].append((stamp, x, y))
    except BagError as error:
        raise DetectionInputError(str(error)) from None
    out = []
    for topic in topics:
        if not rows[topic]:
            raise DetectionInputError('%s: no messages on truth topic %s' % (bag_path, topic))
        table = np.array(sorted(rows[topic]))
        keep = np.concatenate([[True], np.diff(table[:, 0]) > 0.0])     # one pose per stamp
        out.append((topic, table[keep]))
    return out


def replay_bag(bag_path, config=None, scan_topic='/scan', odom_topic='/odom', laser_mount=None,
               scan_latency=0.0):
    """Run :class:`LeaderTracker` over the scans of a rosbag2 folder (see :func:`read_scan_bag`).

    ``config`` defaults to the ``person`` profile (the bags at hand follow a walking person); the
    laser mounting comes from the bag's ``/tf_static`` unless ``laser_mount`` is given.
    """
    config = config or load_leader_follower_config(profile='person')
    records, mount, _ = read_scan_bag(bag_path, scan_topic, odom_topic, scan_latency)
    if laser_mount is None:
        if mount is None:
            raise DetectionInputError('%s: /tf_static has no transform to the scan frame; pass laser_mount'
                                      % bag_path)
        laser_mount = mount
    tracker = LeaderTracker(config, laser_mount=laser_mount)
    estimates = tuple(tracker.update(*record.tracker_args()) for record in records)
    return BagReplay(np.array([r.stamp for r in records]), np.array([r.ego_pose for r in records]),
                     estimates, tuple(laser_mount))


def person_lock_share(bag_path, config=None):
    """Share of the scans of a real bag in which the tracker holds a measured lock on its leader.

    The bag (rosbag2 folder with ``/scan``, ``/odom`` and ``/tf_static``) is replayed through
    :func:`replay_bag` (``config`` defaults to the ``person`` profile). A scan counts as locked
    when the tracker is TRACKING and a cluster was associated with the track in that very scan;
    predicted-only OCCLUDED scans do not count. Returns ``(share, n_scans)``.
    """
    replay = replay_bag(bag_path, config)
    n = len(replay.estimates)
    locked = sum(1 for e in replay.estimates if e.state == LeaderState.TRACKING and e.detected)
    return (locked / n if n else 0.0), n
