"""Planar rigid transforms (SE(2)) and a short history of timed poses, without tf2.

A pose or transform is ``(x [m], y [m], theta [rad])``: the frame it describes, expressed in its
parent frame. :func:`compose` chains two of them, :func:`inverse` undoes one and
:func:`relative_pose` expresses a pose in another pose's frame. :class:`PoseHistory` keeps the
odometry poses of the last seconds and interpolates them at a past stamp (the robot's odometry
at the instant a localiser measured it). Plain Python, no rclpy.
"""
import bisect
import math
from collections import deque

from .angles import wrap_angle


def compose(pose, offset):
    """World pose of ``offset`` = (x, y, theta) given in the frame of ``pose`` = (x, y, theta)."""
    x, y, theta = pose
    ox, oy, oth = offset
    c, s = math.cos(theta), math.sin(theta)
    return x + c * ox - s * oy, y + s * ox + c * oy, wrap_angle(theta + oth)


def relative_pose(reference, pose):
    """``pose`` expressed in the frame of ``reference`` (the inverse of :func:`compose`)."""
    rx, ry, rth = reference
    dx, dy = pose[0] - rx, pose[1] - ry
    c, s = math.cos(rth), math.sin(rth)
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose[2] - rth)


def inverse(transform):
    """The transform that undoes ``transform``: ``compose(inverse(T), compose(T, p)) == p``."""
    return relative_pose(transform, (0.0, 0.0, 0.0))


def interpolate_pose(first, second, fraction):
    """The pose ``fraction`` (0..1) of the way from ``first`` to ``second``: position linear,
    heading along the shorter turn."""
    x0, y0, th0 = first
    x1, y1, th1 = second
    return (x0 + fraction * (x1 - x0), y0 + fraction * (y1 - y0),
            wrap_angle(th0 + fraction * wrap_angle(th1 - th0)))


def is_finite_pose(pose):
    """True when the three numbers of ``pose`` are finite."""
    return all(math.isfinite(value) for value in pose)


class PoseHistory:
    """The poses of the last ``span`` seconds, by stamp, interpolated at a past stamp.

    :meth:`add` keeps a pose whose stamp is newer than the newest kept one (an older or equal
    stamp is refused: odometry out of order); :meth:`at` gives the pose at a stamp inside the
    kept interval, linearly interpolated between its neighbours, or ``None`` outside it (a stamp
    newer than the newest pose by at most ``tolerance`` seconds gets the newest pose).
    """

    def __init__(self, span, tolerance=0.0):
        if not (math.isfinite(span) and span > 0.0):
            raise ValueError('a pose history needs a span > 0 s, got %r' % (span,))
        self.span = float(span)
        self.tolerance = float(tolerance)
        self._stamps = deque()
        self._poses = deque()

    def __len__(self):
        return len(self._stamps)

    def clear(self):
        self._stamps.clear()
        self._poses.clear()

    @property
    def newest(self):
        """Stamp [s] of the newest pose, or None."""
        return self._stamps[-1] if self._stamps else None

    @property
    def oldest(self):
        """Stamp [s] of the oldest pose kept, or None."""
        return self._stamps[0] if self._stamps else None

    def add(self, stamp, pose):
        """Keep ``pose`` at ``stamp`` [s]; False (nothing kept) when the stamp is not newer than
        the newest one or a number is not finite."""
        stamp = float(stamp)
        if not (math.isfinite(stamp) and is_finite_pose(pose)):
            return False
        if self._stamps and stamp <= self._stamps[-1]:
            return False
        self._stamps.append(stamp)
        self._poses.append(tuple(float(v) for v in pose))
        while self._stamps[-1] - self._stamps[0] > self.span:
            self._stamps.popleft()
            self._poses.popleft()
        return True

    def at(self, stamp):
        """The pose at ``stamp`` [s] (interpolated), or None when the stamp lies outside the
        kept interval (older than the oldest pose, or newer than the newest by more than
        ``tolerance``)."""
        stamps = self._stamps
        if not stamps or not math.isfinite(stamp) or stamp < stamps[0]:
            return None
        if stamp >= stamps[-1]:
            return self._poses[-1] if stamp - stamps[-1] <= self.tolerance else None
        i = bisect.bisect_right(stamps, stamp) - 1
        t0, t1 = stamps[i], stamps[i + 1]
        return interpolate_pose(self._poses[i], self._poses[i + 1], (stamp - t0) / (t1 - t0))
