"""Conversions between ROS 2 messages and the plain-Python core (no node, no rclpy.init).

The one place where message fields meet the core's tuples and arrays: every node imports its
conversions from here.
"""
import math


def yaw_from_quaternion(q):
    """Heading [rad] of a planar orientation quaternion (geometry_msgs/Quaternion-like)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_from_yaw(yaw):
    """geometry_msgs/Quaternion for a rotation of ``yaw`` [rad] about z."""
    from geometry_msgs.msg import Quaternion
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def stamp_to_seconds(stamp):
    """builtin_interfaces/Time as float seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def seconds_to_stamp(seconds):
    """float seconds as builtin_interfaces/Time."""
    from builtin_interfaces.msg import Time
    sec = int(math.floor(seconds))
    nanosec = int(round((seconds - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=sec, nanosec=nanosec)


def pose_from_odometry(msg):
    """(x, y, theta) of a nav_msgs/Odometry message (not validated: the core checks finiteness)."""
    pose = msg.pose.pose
    return pose.position.x, pose.position.y, yaw_from_quaternion(pose.orientation)


# ---------------------------------------------------------------------------------------------
# nav_msgs/Path <-> Trajectory
# ---------------------------------------------------------------------------------------------
def _is_default_orientation(q):
    """True for the identity (0, 0, 0, 1) or the all-zero quaternion: "no orientation given"."""
    return q.x == 0.0 and q.y == 0.0 and q.z == 0.0 and q.w in (0.0, 1.0)


def path_stamps_are_timed(stamps):
    """Decide whether a path's pose stamps [s] make it a timed trajectory.

    * strictly increasing stamps -> ``True`` (timed: the reference is indexed by time, eq. (54)
      uses the reference at sample n = t / T0). Only the first stamp may be zero, so relative
      stamps 0, 0.1, 0.2, ... are timed as well;
    * all stamps equal (all zero, or every pose carrying the path's header stamp as planners
      do) -> ``False`` (an untimed geometric path, followed in "virtual time");
    * anything else (a stamp going backwards or repeating in a timed path) ->
      :class:`TrajectoryError` naming the first offending pose.
    """
    from ..reference.trajectories import TrajectoryError
    stamps = [float(s) for s in stamps]
    if not all(math.isfinite(s) for s in stamps):
        raise TrajectoryError('path: pose stamps must be finite')
    if len(stamps) < 2 or all(s == stamps[0] for s in stamps):
        return False
    for i in range(1, len(stamps)):
        if not stamps[i] > stamps[i - 1]:
            raise TrajectoryError(
                'path: pose stamps must be strictly increasing (timed path) or all equal/zero '
                '(untimed path); pose %d has stamp %.9f after %.9f' % (i, stamps[i], stamps[i - 1]))
    return True


def path_to_trajectory(msg, name='path', ignore_stamps=False):
    """Convert a nav_msgs/Path into a core :class:`~robust_tracker.reference.trajectories.Trajectory`.

    * Strictly increasing pose stamps (see :func:`path_stamps_are_timed`) give a timed
      trajectory with ``t`` = the stamps in seconds (absolute ROS time: the tracker node decides
      how to align them with its clock).
    * Otherwise (all stamps equal or zero, or ``ignore_stamps``) an untimed geometric path
      (:meth:`Trajectory.from_path`); consecutive duplicate points are dropped first, as an
      untimed path cannot have zero-length segments.
    * Pose orientations become the reference headings theta unless every pose carries the
      identity (or all-zero) quaternion, which planners use for "no orientation": headings are
      then derived from the path geometry.

    Raises :class:`TrajectoryError` for an empty or one-point path, NaN/inf coordinates or
    orientations, a pose whose own ``header.frame_id`` differs from the path's, or bad stamps.
    """
    import numpy as np
    from ..reference.trajectories import Trajectory, TrajectoryError
    poses = list(msg.poses)
    if not poses:
        raise TrajectoryError('path: no poses (an empty path means "stop")')
    frame = msg.header.frame_id
    xs, ys, thetas, stamps = [], [], [], []
    use_theta = not all(_is_default_orientation(p.pose.orientation) for p in poses)
    for i, stamped in enumerate(poses):
        if stamped.header.frame_id and stamped.header.frame_id != frame:
            raise TrajectoryError('path: pose %d is in frame %r, the path in %r'
                                  % (i, stamped.header.frame_id, frame))
        p, q = stamped.pose.position, stamped.pose.orientation
        values = (p.x, p.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in values):
            raise TrajectoryError('path: pose %d holds NaN/inf (position %r, %r; orientation '
                                  '%r, %r, %r, %r)' % ((i,) + values))
        if use_theta and q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w < 1e-12:
            raise TrajectoryError('path: pose %d has a zero quaternion' % i)
        xs.append(float(p.x))
        ys.append(float(p.y))
        thetas.append(yaw_from_quaternion(q))
        stamps.append(stamp_to_seconds(stamped.header.stamp))
    if len(poses) < 2:
        raise TrajectoryError('path: needs at least 2 poses, got 1')
    timed = False if ignore_stamps else path_stamps_are_timed(stamps)
    theta = thetas if use_theta else None
    if timed:
        return Trajectory(name, stamps, xs, ys, theta, timed=True)
    keep = [0] + [i for i in range(1, len(xs)) if xs[i] != xs[i - 1] or ys[i] != ys[i - 1]]
    xs, ys = [xs[i] for i in keep], [ys[i] for i in keep]
    theta = [theta[i] for i in keep] if theta is not None else None
    if len(xs) < 2:
        raise TrajectoryError('path: all %d poses are at the same point (%r, %r)'
                              % (len(poses), xs[0], ys[0]))
    return Trajectory.from_path(name, np.array(xs), np.array(ys), theta)


def trajectory_to_path(trajectory, frame_id, stamp, timed=None):
    """nav_msgs/Path of a :class:`Trajectory` in ``frame_id``.

    ``stamp`` (float seconds or builtin_interfaces/Time) is the header stamp and, for a timed
    path, the start time: pose i is stamped ``stamp + t[i]``. ``timed`` defaults to
    ``trajectory.timed``; an untimed path has all pose stamps zero. Orientations are the
    trajectory's headings (given theta or path direction).
    """
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    start = stamp if isinstance(stamp, (int, float)) else stamp_to_seconds(stamp)
    if not math.isfinite(start):
        raise ValueError('trajectory_to_path: stamp must be finite, got %r' % (start,))
    timed = trajectory.timed if timed is None else bool(timed)
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = seconds_to_stamp(start)
    zero = seconds_to_stamp(0.0)
    headings = trajectory.headings.tolist()
    for t, x, y, theta in zip(trajectory.t.tolist(), trajectory.x.tolist(),
                              trajectory.y.tolist(), headings):
        pose = PoseStamped()
        pose.header.frame_id = frame_id
        pose.header.stamp = seconds_to_stamp(start + t) if timed else zero
        pose.pose.position.x = x
        pose.pose.position.y = y
        pose.pose.orientation = quaternion_from_yaw(theta)
        msg.poses.append(pose)
    return msg


# ---------------------------------------------------------------------------------------------
# commands and errors
# ---------------------------------------------------------------------------------------------
def velocity_command(v, w, stamped=False, stamp=None, frame_id=''):
    """geometry_msgs/Twist (or TwistStamped when ``stamped``) with linear.x = ``v`` [m/s] and
    angular.z = ``w`` [rad/s]. Raises ValueError for a non-finite value: no NaN command is ever
    built."""
    from geometry_msgs.msg import Twist, TwistStamped
    v, w = float(v), float(w)
    if not (math.isfinite(v) and math.isfinite(w)):
        raise ValueError('velocity command must be finite, got v=%r, w=%r' % (v, w))
    twist = Twist()
    twist.linear.x = v
    twist.angular.z = w
    if not stamped:
        return twist
    msg = TwistStamped()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp if not isinstance(stamp, (int, float)) else seconds_to_stamp(stamp)
    msg.twist = twist
    return msg


def tracking_error_message(stamp, frame_id, position_error, cross_track_error, heading_error):
    """geometry_msgs/Vector3Stamped of the tracking errors: x = position error [m] (distance to
    the current reference point), y = signed cross-track error [m] (to the path, positive when
    the robot is left of it), z = heading error [rad] (reference minus robot, wrapped)."""
    from geometry_msgs.msg import Vector3Stamped
    msg = Vector3Stamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.vector.x = float(position_error)
    msg.vector.y = float(cross_track_error)
    msg.vector.z = float(heading_error)
    return msg


def odometry_is_finite(msg):
    """True when the pose of a nav_msgs/Odometry is finite (position and orientation)."""
    pose = msg.pose.pose
    values = (pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
              pose.orientation.y, pose.orientation.z, pose.orientation.w)
    return all(math.isfinite(v) for v in values)
