"""Conversions between ROS 2 messages and the plain-Python core (no node, no rclpy.init).

The one place where message fields meet the core's tuples and arrays: every node imports its
conversions from here.
"""
import math

import numpy as np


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
    """(x, y, theta) of a nav_msgs/Odometry message, or of any message with its ``pose.pose``
    (geometry_msgs/PoseWithCovarianceStamped); not validated: the core checks finiteness."""
    pose = msg.pose.pose
    return pose.position.x, pose.position.y, yaw_from_quaternion(pose.orientation)


# ---------------------------------------------------------------------------------------------
# nav_msgs/Path <-> Trajectory
# ---------------------------------------------------------------------------------------------
class PathArrays:
    """The fields of a nav_msgs/Path the core needs, as numpy arrays (one entry per pose):
    ``frame_id`` (the path's), ``stamps`` [s], ``x``, ``y`` [m], ``q`` ((n, 4) quaternions x, y,
    z, w). Built from a message (:meth:`from_message`) or straight from its CDR bytes
    (:meth:`from_cdr`, no Python object per pose)."""

    def __init__(self, frame_id, stamps, x, y, q):
        self.frame_id = frame_id
        self.stamps = np.asarray(stamps, dtype=float)
        self.x = np.asarray(x, dtype=float)
        self.y = np.asarray(y, dtype=float)
        self.q = np.asarray(q, dtype=float).reshape(-1, 4)

    def __len__(self):
        return int(self.x.size)

    @classmethod
    def from_message(cls, msg):
        """From a nav_msgs/Path message; a pose in another (non-empty) frame than the path's
        raises :class:`TrajectoryError` naming it."""
        from ..reference.trajectories import TrajectoryError
        frame = msg.header.frame_id
        n = len(msg.poses)
        stamps, x, y, q = np.empty(n), np.empty(n), np.empty(n), np.empty((n, 4))
        for i, stamped in enumerate(msg.poses):
            if stamped.header.frame_id and stamped.header.frame_id != frame:
                raise TrajectoryError('path: pose %d is in frame %r, the path in %r'
                                      % (i, stamped.header.frame_id, frame))
            p, o = stamped.pose.position, stamped.pose.orientation
            stamps[i] = stamp_to_seconds(stamped.header.stamp)
            x[i], y[i] = p.x, p.y
            q[i] = (o.x, o.y, o.z, o.w)
        return cls(frame, stamps, x, y, q)

    @classmethod
    def from_cdr(cls, data, max_poses=None):
        """From the serialized (CDR, as ``raw=True`` subscriptions deliver it) nav_msgs/Path.

        Reads the pose count first, so a path of more than ``max_poses`` poses is refused
        (:class:`TrajectoryError`) before anything is converted. The poses are read as strided
        numpy views when every pose's frame_id has the same length (always, in practice);
        otherwise returns None and the caller deserializes the message the ordinary way (which
        also judges data too short for its pose count).
        """
        import struct
        from ..reference.trajectories import TrajectoryError
        data = bytes(data)
        if len(data) < 20 or data[0] != 0 or data[1] not in (0, 1, 2, 3):
            raise TrajectoryError('path: not a CDR-encoded nav_msgs/Path (%d bytes)' % len(data))
        e = '<' if data[1] & 1 else '>'
        body = memoryview(data)[4:]       # CDR alignment counts from after the 4-byte header
        size = len(body)
        try:
            length = struct.unpack_from(e + 'I', body, 8)[0]
            frame = bytes(body[12:12 + max(length - 1, 0)]).decode('utf-8')
            offset = _align(12 + length, 4)
            n = struct.unpack_from(e + 'I', body, offset)[0]
            offset += 4
            if max_poses is not None and n > max_poses:
                raise TrajectoryError('path: %d poses, more than max_path_poses = %d' % (n, max_poses))
            if n == 0:
                return cls(frame, [], [], [], np.empty((0, 4)))
            # the first pose may start 4 bytes off the 8-byte grid; every later one starts on it
            first_len = struct.unpack_from(e + 'I', body, offset + 8)[0]
            first_values = _align(offset + 12 + first_len, 8)
            rest = first_values + 56
            if n == 1:
                names_len, stride = first_len, 0
            else:
                names_len = struct.unpack_from(e + 'I', body, rest + 8)[0]
                stride = _align(12 + names_len, 8) + 56
            if first_values + 56 > size:
                raise TrajectoryError('path: CDR data shorter than its %d poses' % n)
            if rest + (n - 1) * stride > size:
                return None   # not a constant stride (pose frame_ids of different lengths)
        except (struct.error, UnicodeDecodeError) as error:
            raise TrajectoryError('path: malformed CDR data (%s)' % error) from None
        buffer = np.frombuffer(data, dtype=np.uint8)

        def view(dtype, start, shape, strides):
            return np.ndarray(shape, dtype=np.dtype(dtype).newbyteorder(e), buffer=buffer,
                              offset=4 + start, strides=strides)

        m = n - 1
        if m and not np.all(view('u4', rest + 8, (m,), (stride,)) == names_len):
            return None   # pose frame_ids of different lengths: not a constant stride
        frame_bytes = np.frombuffer(frame.encode('utf-8'), dtype=np.uint8)
        for i, (start, name_len, count) in enumerate(((offset, first_len, 1), (rest, names_len, m))):
            if not count or name_len <= 1:
                continue     # no pose, or poses with an empty frame_id
            names = view('u1', start + 12, (count, name_len - 1), (max(stride, 1), 1))
            if name_len - 1 != frame_bytes.size:
                bad = 0
            else:
                wrong = np.flatnonzero(np.any(names != frame_bytes, axis=1))
                bad = int(wrong[0]) if wrong.size else None
            if bad is not None:
                index = bad + i   # i = 0: the first pose; i = 1: poses 1..n-1
                raise TrajectoryError('path: pose %d is in frame %r, the path in %r' % (
                    index, bytes(names[bad]).decode('utf-8', 'replace'), frame))
        sec = np.empty(n, dtype=np.int64)
        nsec = np.empty(n, dtype=np.int64)
        values = np.empty((n, 7))
        sec[0], nsec[0] = struct.unpack_from(e + 'iI', body, offset)
        values[0] = struct.unpack_from(e + '7d', body, first_values)
        if m:
            sec[1:] = view('i4', rest, (m,), (stride,))
            nsec[1:] = view('u4', rest + 4, (m,), (stride,))
            values[1:] = view('f8', rest + _align(12 + names_len, 8), (m, 7), (stride, 8))
        return cls(frame, sec + 1e-9 * nsec, values[:, 0], values[:, 1], values[:, 3:7])


def _align(offset, size):
    return (offset + size - 1) // size * size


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
    stamps = np.asarray(stamps, dtype=float).ravel()
    if not np.all(np.isfinite(stamps)):
        raise TrajectoryError('path: pose stamps must be finite')
    if stamps.size < 2 or np.all(stamps == stamps[0]):
        return False
    bad = np.flatnonzero(~(np.diff(stamps) > 0.0))
    if bad.size:
        i = int(bad[0]) + 1
        raise TrajectoryError(
            'path: pose stamps must be strictly increasing (timed path) or all equal/zero '
            '(untimed path); pose %d has stamp %.9f after %.9f' % (i, stamps[i], stamps[i - 1]))
    return True


def path_to_trajectory(msg, name='path', ignore_stamps=False, max_coordinate=None):
    """Convert a nav_msgs/Path (or its :class:`PathArrays`) into a core
    :class:`~robust_tracker.reference.trajectories.Trajectory`.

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
    orientations, a coordinate farther than ``max_coordinate`` [m] from the origin (when given),
    a pose whose own ``header.frame_id`` differs from the path's, or bad stamps.
    """
    from ..reference.trajectories import Trajectory, TrajectoryError, check_max_coordinate
    arrays = msg if isinstance(msg, PathArrays) else PathArrays.from_message(msg)
    n = len(arrays)
    if not n:
        raise TrajectoryError('path: no poses (an empty path means "stop")')
    xs, ys, q = arrays.x, arrays.y, arrays.q
    values = np.column_stack((xs, ys, q))
    bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
    if bad.size:
        i = int(bad[0])
        raise TrajectoryError('path: pose %d holds NaN/inf (position %r, %r; orientation '
                              '%r, %r, %r, %r)' % ((i,) + tuple(float(v) for v in values[i])))
    if max_coordinate is not None:
        check_max_coordinate(xs, ys, max_coordinate, lambda i: 'path: pose %d' % i)
    default = np.all(q[:, :3] == 0.0, axis=1) & ((q[:, 3] == 0.0) | (q[:, 3] == 1.0))
    use_theta = not bool(np.all(default))
    if use_theta:
        zero = np.flatnonzero(np.sum(q * q, axis=1) < 1e-12)
        if zero.size:
            raise TrajectoryError('path: pose %d has a zero quaternion' % int(zero[0]))
    if n < 2:
        raise TrajectoryError('path: needs at least 2 poses, got 1')
    qx, qy, qz, qw = q.T
    thetas = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    timed = False if ignore_stamps else path_stamps_are_timed(arrays.stamps)
    theta = thetas if use_theta else None
    if timed:
        return Trajectory(name, arrays.stamps, xs, ys, theta, timed=True)
    keep = np.concatenate(([True], (np.diff(xs) != 0.0) | (np.diff(ys) != 0.0)))
    xs, ys = xs[keep], ys[keep]
    theta = theta[keep] if theta is not None else None
    if xs.size < 2:
        raise TrajectoryError('path: all %d poses are at the same point (%r, %r)'
                              % (n, float(xs[0]), float(ys[0])))
    return Trajectory.from_path(name, xs, ys, theta)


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


def pose_problem(pose, quaternion_tolerance):
    """Why a geometry_msgs/Pose cannot be used as a planar pose, or None when it can: a NaN/inf,
    or an orientation quaternion whose norm is not 1 within ``quaternion_tolerance`` (a zero
    quaternion: a driver that never fills the orientation; its yaw would be atan2(0, 1) = 0
    whatever the robot's heading)."""
    q = pose.orientation
    values = (pose.position.x, pose.position.y, pose.position.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return 'pose holds NaN/inf (position %r, %r, %r; orientation %r, %r, %r, %r)' % values
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not abs(norm - 1.0) <= quaternion_tolerance:
        return ('orientation quaternion (%g, %g, %g, %g) has norm %g, not 1 within %g'
                % (q.x, q.y, q.z, q.w, norm, quaternion_tolerance))
    return None


def odometry_problem(msg, quaternion_tolerance):
    """Why a nav_msgs/Odometry cannot be used as the robot's state, or None when it can: its
    pose (:func:`pose_problem`), or a NaN/inf in its twist."""
    problem = pose_problem(msg.pose.pose, quaternion_tolerance)
    if problem is not None:
        return problem
    twist = msg.twist.twist
    rates = (twist.linear.x, twist.angular.z)
    if not all(math.isfinite(v) for v in rates):
        return 'twist holds NaN/inf (linear.x %r, angular.z %r)' % rates
    return None
