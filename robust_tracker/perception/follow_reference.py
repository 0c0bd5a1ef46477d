"""The follower's reference (paper, section 6.1; Fig. 13): the point ``follow_distance`` behind
the leader along the leader's own track (breadcrumbs), and the leader-follower distance of
Fig. 13b. No rclpy."""
import bisect
import collections
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..reference.frames import PoseHistory
from .config import (DetectionInputError, LeaderFollowerConfig, ReferenceConfig, check_point,
                     check_pose, load_leader_follower_config)


def reference_config(config=None):
    """The ``reference:`` section from ``config`` (a ReferenceConfig, a LeaderFollowerConfig, or
    ``None``: the packaged file's)."""
    if config is None:
        return load_leader_follower_config().reference
    if isinstance(config, LeaderFollowerConfig):
        return config.reference
    if not isinstance(config, ReferenceConfig):
        raise DetectionInputError('config must be a ReferenceConfig or LeaderFollowerConfig, got %r'
                                  % (type(config).__name__,))
    return config


@dataclass(frozen=True)
class FollowReference:
    """Reference for the follower at one instant (odometry frame).

    ``x, y``: the point to track [m]; ``heading``: direction of the leader's track there [rad];
    ``arc_gap``: arc length along the leader's track from that point to the leader [m];
    ``distance``: Euclidean leader-follower distance [m] (the quantity of the paper's Fig. 13b);
    ``holding``: the follower is already within ``follow_distance`` of the leader along the track
    (or nearer than ``min_separation``), so the reference is its stop point rather than a point
    ahead of it; ``track_length``: arc length of the stored leader track [m].
    """

    x: float
    y: float
    heading: float
    arc_gap: float
    distance: float
    holding: bool
    track_length: float


class BreadcrumbReference:
    """The point ``follow_distance`` (arc length) behind the leader along the leader's own track.

    Section 6.1 of the paper: the follower must "follow a leader, keeping a predetermined
    distance". Following the leader's *track* rather than aiming at the leader itself makes the
    follower drive where the leader drove (around the same corners) instead of cutting them.
    Leader positions are stored as breadcrumbs at least ``crumb_spacing`` apart; the first
    update seeds the track with the follower's own position, so the follower first approaches
    the leader along the straight line between them and then follows its path.

    The follower's progress along the track is the arc coordinate of its nearest point on the
    track (searched only forwards from the previous progress, so a track that loops back past
    the follower is not confused with the part already driven). The reference is the track point
    at ``max(leader arc - follow_distance, follower progress)``: when the follower is already
    within ``follow_distance`` (the leader stopped or backed up), the reference is the follower's
    own place on the track, i.e. it stops there, neither backing away nor driving into the
    leader; it also holds when nearer to the leader than ``min_separation`` (Euclidean). A holding
    follower moves again only once the leader is ``resume_distance`` farther than
    ``follow_distance`` ahead, so the jitter of a stopped leader's estimate does not make it creep.
    Breadcrumbs the follower has passed are dropped.
    """

    def __init__(self, config=None):
        self.config = reference_config(config)
        self.reset()

    def reset(self):
        """Forget the leader's track (e.g. after the leader was LOST)."""
        self._xs, self._ys, self._arc = [], [], []   # crumbs and their cumulative arc length
        self._leader = None
        self._progress = 0.0
        self._holding = False

    @property
    def crumbs(self):
        """Stored breadcrumbs, oldest first, shape (n, 2) [m]."""
        return np.column_stack([self._xs, self._ys]) if self._xs else np.zeros((0, 2))

    def add_leader(self, leader_xy, follower_xy=None):
        """Record the leader's position; returns True when a breadcrumb was added.

        On an empty track, ``follower_xy`` (if given) becomes the first crumb.
        """
        lx, ly = check_point(leader_xy, 'leader position')
        if not self._xs and follower_xy is not None:
            fx, fy = check_point(follower_xy, 'follower position')
            self._append(fx, fy)
        self._leader = (lx, ly)
        if not self._xs or math.hypot(lx - self._xs[-1], ly - self._ys[-1]) >= self.config.crumb_spacing:
            self._append(lx, ly)
            return True
        return False

    def _append(self, x, y):
        arc = 0.0 if not self._xs else self._arc[-1] + math.hypot(x - self._xs[-1], y - self._ys[-1])
        self._xs.append(x)
        self._ys.append(y)
        self._arc.append(arc)
        excess = len(self._xs) - self.config.max_crumbs
        if excess > 0:
            del self._xs[:excess], self._ys[:excess], self._arc[:excess]

    def _polyline(self):
        """The track as (points (n, 2), arc (n,), leader arc coordinate).

        The current leader position extends the crumbs when it lies beyond the last crumb; when
        it lies behind it (a stopped leader whose newest crumb was a jittery sample slightly
        ahead), its arc coordinate is its projection on the last segment, so the track never folds
        back on itself.
        """
        pts = self.crumbs
        arc = np.asarray(self._arc, dtype=float)
        lx, ly = self._leader
        if pts.shape[0] >= 2:
            d = pts[-1] - pts[-2]
            length = math.hypot(d[0], d[1])
            if length > 0.0:
                u = ((lx - pts[-2, 0]) * d[0] + (ly - pts[-2, 1]) * d[1]) / (length * length)
                if u <= 1.0:
                    return pts, arc, float(arc[-2] + max(u, 0.0) * length)
        tail = math.hypot(lx - pts[-1, 0], ly - pts[-1, 1])
        if tail > 1e-9:
            pts = np.vstack([pts, [lx, ly]])
            arc = np.append(arc, arc[-1] + tail)
        return pts, arc, float(arc[-1])

    @staticmethod
    def _point_at(pts, arc, s):
        """Point and tangent heading of the polyline at arc coordinate ``s``."""
        if pts.shape[0] == 1:
            return float(pts[0, 0]), float(pts[0, 1]), 0.0
        s = min(max(s, arc[0]), arc[-1])
        j = int(np.searchsorted(arc, s, side='right')) - 1
        j = min(max(j, 0), pts.shape[0] - 2)
        seg = arc[j + 1] - arc[j]
        u = 0.0 if seg <= 0.0 else (s - arc[j]) / seg
        d = pts[j + 1] - pts[j]
        return (float(pts[j, 0] + u * d[0]), float(pts[j, 1] + u * d[1]), math.atan2(d[1], d[0]))

    def _project(self, pts, arc, fx, fy):
        """Arc coordinate of the follower's nearest track point at or after the current progress."""
        if pts.shape[0] == 1:
            return float(arc[0])
        a, b = pts[:-1], pts[1:]
        d = b - a
        length2 = np.einsum('ij,ij->i', d, d)
        with np.errstate(invalid='ignore', divide='ignore'):
            u = np.where(length2 > 0.0, ((fx - a[:, 0]) * d[:, 0] + (fy - a[:, 1]) * d[:, 1]) / length2, 0.0)
        seg_len = arc[1:] - arc[:-1]
        lo = np.where(seg_len > 0.0, (self._progress - arc[:-1]) / np.where(seg_len > 0.0, seg_len, 1.0), 0.0)
        u = np.clip(np.maximum(u, lo), 0.0, 1.0)
        ok = arc[1:] >= self._progress                   # segments not entirely behind the progress
        px, py = a[:, 0] + u * d[:, 0], a[:, 1] + u * d[:, 1]
        dist = np.where(ok, np.hypot(px - fx, py - fy), np.inf)
        j = int(np.argmin(dist))
        return float(arc[j] + u[j] * seg_len[j])

    def reference(self, follower_pose, follow_distance=None):
        """The follower's reference given its pose (x, y[, theta]) in the odometry frame, keeping
        ``follow_distance`` [m] (default: the configuration's; a convoy's gap, :class:`FollowGap`)."""
        if self._leader is None:
            raise DetectionInputError('no leader position yet: call add_leader() or update() first')
        fx, fy, _ = check_pose(follower_pose, 'follower pose', allow_xy=True)
        cfg = self.config
        follow = cfg.follow_distance if follow_distance is None else float(follow_distance)
        pts, arc, head = self._polyline()
        progress = self._project(pts, arc, fx, fy)
        self._progress = min(max(self._progress, progress), head)
        lx, ly = self._leader
        distance = math.hypot(lx - fx, ly - fy)
        target = head - follow
        # hysteresis: once holding, move again only when the leader is resume_distance farther away
        margin = cfg.resume_distance if self._holding else 0.0
        holding = self._progress + margin >= target or distance < cfg.min_separation
        self._holding = holding
        s = self._progress if holding else target
        x, y, heading = self._point_at(pts, arc, s)
        self._prune()
        return FollowReference(x=x, y=y, heading=heading, arc_gap=head - s, distance=distance,
                               holding=holding, track_length=head - float(arc[0]))

    def _prune(self):
        """Drop crumbs wholly behind the follower's progress (keep one segment behind it)."""
        arc = self._arc
        k = int(np.searchsorted(arc, self._progress, side='right')) - 2
        if k > 0:
            del self._xs[:k], self._ys[:k], self._arc[:k]

    def update(self, leader_xy, follower_pose, follow_distance=None):
        """Record the leader's position and return the follower's :class:`FollowReference`
        (keeping ``follow_distance``, as :meth:`reference`)."""
        fx, fy, _ = check_pose(follower_pose, 'follower pose', allow_xy=True)
        self.add_leader(leader_xy, (fx, fy))
        return self.reference(follower_pose, follow_distance)


def point_at_distance(track, leader_xy, follow_distance):
    """The point of the leader's track at straight-line distance ``follow_distance`` from the leader.

    The paper's Fig. 13b keeps the *Euclidean* leader-follower distance; this is the reference
    for that mode (``distance_mode: euclidean``). ``track``: the leader's positions, oldest first,
    shape (n, 2) [m] (e.g. :attr:`BreadcrumbReference.crumbs`); ``leader_xy``: the leader now.
    Walking back along the track from the leader, the first point whose distance from the leader
    reaches ``follow_distance`` is returned (on a track that loops back near the leader the
    nearest such point along the track, never an older pass). Returns ``(x, y, heading, arc_gap)``
    with ``heading`` the track's direction there [rad] and ``arc_gap`` the arc length from that
    point to the leader [m], or ``None`` when the whole track lies within ``follow_distance`` of
    the leader (the follower should then hold). Raises :class:`DetectionInputError` for bad input.
    """
    lx, ly = check_point(leader_xy, 'leader position')
    distance = float(follow_distance)
    if not (math.isfinite(distance) and distance > 0.0):
        raise DetectionInputError('follow_distance must be a finite number > 0 m, got %r' % (follow_distance,))
    pts = np.asarray(track, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(pts)):
        raise DetectionInputError('track must hold finite (x, y) points')
    if pts.shape[0] == 0 or math.hypot(pts[-1, 0] - lx, pts[-1, 1] - ly) > 1e-9:
        pts = np.vstack([pts, [lx, ly]])
    d = np.hypot(pts[:, 0] - lx, pts[:, 1] - ly)
    far = np.flatnonzero(d >= distance)
    if far.shape[0] == 0:
        return None
    i = int(far[-1])                      # newest point at or beyond the distance; i + 1 is within
    a, b = pts[i], pts[i + 1]
    e = b - a
    f = a - (lx, ly)
    # |f + u e|^2 - distance^2 is convex in u, >= 0 at u = 0 and < 0 at u = 1: its smaller root
    qa, qb, qc = float(e @ e), 2.0 * float(f @ e), float(f @ f) - distance * distance
    disc = max(qb * qb - 4.0 * qa * qc, 0.0)
    u = 0.0 if qa <= 0.0 else min(max((-qb - math.sqrt(disc)) / (2.0 * qa), 0.0), 1.0)
    x, y = a + u * e
    seg = np.hypot(*np.diff(pts[i:], axis=0).T)
    arc_gap = float((1.0 - u) * seg[0] + seg[1:].sum())
    return float(x), float(y), math.atan2(e[1], e[0]), arc_gap


class LeaderSpeedTrend:
    """The leader's acceleration along its track [m/s^2]: the least-squares slope of its estimated
    speed (``|velocity|`` of each valid LeaderEstimate) over the last ``acceleration_window`` s,
    within +-``max_acceleration`` (what the follower's base can follow; a walking person's
    estimated speed is noisy: on the Neato person_follower bag the unbounded slope over 0.5 s is
    1.5 m/s^2 or more in a tenth of the scans). Fewer than three speeds in the window (a zero
    window, or a laser slower than the window allows) give 0: constant speed. For the first ``acceleration_settle`` s of a
    track it is 0: the velocity estimate of a leader acquired on the move is still settling
    (it overshoots a steady 0.3 m/s by 0.03 m/s), and extrapolating that would be the filter's
    trend, not the leader's.

    The timed reference predicts the leader over its horizon with it (:func:`predicted_travel`).
    Predicted at constant speed, a leader that speeds up is only ever seen at its latest speed, so
    a follower whose base lags takes each new speed late and falls behind for as long as the
    leader accelerates; in a convoy that lag is what the next follower sees. Reset it whenever
    the leader's track is reset.
    """

    def __init__(self, config=None):
        self.config = reference_config(config)
        self.reset()

    def reset(self):
        """Forget the speeds seen (the leader was lost, or tracking restarted)."""
        self._stamps, self._speeds = [], []
        self._first = None            # stamp of the first speed since the reset

    def update(self, stamp, velocity):
        """Add the leader's estimated ``velocity`` (vx, vy) [m/s] at ``stamp`` [s]; return the
        acceleration [m/s^2] (0 until three speeds lie in the window and the history is
        ``acceleration_settle`` s old). A stamp earlier than the newest one restarts the history."""
        stamp = float(stamp)
        speed = math.hypot(float(velocity[0]), float(velocity[1]))
        if not (math.isfinite(stamp) and math.isfinite(speed)):
            raise DetectionInputError('LeaderSpeedTrend.update: stamp and velocity must be finite')
        if self._stamps and stamp < self._stamps[-1]:
            self.reset()
        self._stamps.append(stamp)
        self._speeds.append(speed)
        if self._first is None:
            self._first = stamp
        start = stamp - self.config.acceleration_window - 1e-9
        while self._stamps[0] < start:
            del self._stamps[0], self._speeds[0]
        if stamp - self._first < self.config.acceleration_settle:
            return 0.0
        bound = self.config.max_acceleration
        return min(max(speed_slope(self._stamps, self._speeds), -bound), bound)


def speed_slope(stamps, speeds):
    """Least-squares slope [m/s^2] of ``speeds`` [m/s] over ``stamps`` [s]; 0 for fewer than
    three samples or no spread in time."""
    n = len(stamps)
    if n < 3:
        return 0.0
    mean_t = sum(stamps) / n
    mean_v = sum(speeds) / n
    spread = sum((t - mean_t) ** 2 for t in stamps)
    if spread <= 0.0:
        return 0.0
    return sum((t - mean_t) * (v - mean_v) for t, v in zip(stamps, speeds)) / spread


def predicted_travel(speed, acceleration, t, max_speed):
    """Arc length [m] a leader covers by each time ``t`` [s] (array, from 0) starting at ``speed``
    [m/s] with constant ``acceleration`` [m/s^2], its speed held within [0, ``max_speed``] once it
    reaches either bound: the integral of ``clip(speed + acceleration * t, 0, max_speed)``."""
    t = np.asarray(t, dtype=float)
    speed = min(max(float(speed), 0.0), float(max_speed))
    acceleration = float(acceleration)
    if acceleration == 0.0:
        return speed * t
    if acceleration > 0.0 and not math.isfinite(float(max_speed)):
        return speed * t + 0.5 * acceleration * t * t
    bound = float(max_speed) if acceleration > 0.0 else 0.0
    reach = (bound - speed) / acceleration          # >= 0: when the speed reaches its bound
    ramp = np.minimum(t, reach)
    return speed * ramp + 0.5 * acceleration * ramp * ramp + bound * (t - ramp)


def horizon_times(horizon, step):
    """Times [s] from 0 to ``horizon`` in steps of at most ``step`` (at least two)."""
    n = max(2, int(math.ceil(horizon / step - 1e-9)) + 1)
    return np.arange(n) * (horizon / (n - 1))


class PoseBuffer(PoseHistory):
    """Recent odometry poses (stamp [s], x, y, theta), for the pose at a scan's stamp: a
    :class:`~robust_tracker.reference.frames.PoseHistory` whose clock may restart (an older stamp
    than the newest clears it) and which answers just outside what it keeps, within a timeout."""

    def __init__(self, span=2.0):
        super().__init__(span)

    @property
    def latest_stamp(self):
        return self.newest

    def add(self, stamp, pose):
        """Keep a pose; an older stamp than the newest one (a restarted clock) clears the buffer
        first. False when nothing was kept (the newest stamp again, or a number not finite)."""
        if self._stamps and float(stamp) < self._stamps[-1]:
            self.clear()
        return super().add(stamp, pose)

    def pose_at(self, stamp, timeout):
        """Pose at ``stamp``: interpolated between the bracketing poses (heading along the shorter
        turn); outside the buffer the nearest pose, but only if it is at most ``timeout`` s away,
        and inside it only if a pose lies within ``timeout`` s, else None (stale odometry)."""
        stamps = self._stamps
        if not stamps:
            return None
        if stamp >= stamps[-1]:
            return self._poses[-1] if stamp - stamps[-1] <= timeout else None
        if stamp <= stamps[0]:
            return self._poses[0] if stamps[0] - stamp <= timeout else None
        i = bisect.bisect_right(stamps, stamp)
        if min(stamp - stamps[i - 1], stamps[i] - stamp) > timeout:
            return None
        return self.at(stamp)


# ---------------------------------------------------------------------------------------------
# A cooperative convoy (CACC): the predecessor's own motion over the network, the gap it keeps
# ---------------------------------------------------------------------------------------------
CONVOY_MODES = ('cooperative', 'laser-only', 'fallback')
SPACING_POLICIES = ('constant', 'time_headway')


def spacing_target(follow_distance, time_headway, speed):
    """The gap [m] a spacing policy asks for at the follower's own ``speed`` [m/s]:
    ``follow_distance + time_headway * speed`` (``time_headway`` 0: constant spacing)."""
    return float(follow_distance) + float(time_headway) * max(float(speed), 0.0)


def gap_profile(gap, target, rate, t):
    """The gap [m] at each time ``t`` [s] (array, from 0) of one moving from ``gap`` towards
    ``target`` at ``rate`` [m/s] and holding it there."""
    t = np.asarray(t, dtype=float)
    change = float(target) - float(gap)
    return float(gap) + np.clip(change, -float(rate) * t, float(rate) * t)


class FollowGap:
    """The gap kept to the predecessor [m]: ``d0 + h * v`` for the time headway ``h`` [s] of the
    policy in force and the follower's own speed ``v`` [m/s], ``d0`` the standstill gap.

    ``d0`` is ``follow_distance`` [m] except after a change of ``h`` (the link dropping or
    returning): it then takes the value that keeps the gap where it was, and, unless ``hold``
    is given (a fallback: only the follower's speed changes its gap), moves back to
    ``follow_distance`` at ``ramp_rate`` [m/s]. So a change of policy moves the reference
    smoothly, never by a jump, while the time headway itself acts at once (rate-limiting
    ``h * v`` too would take the damping out of it). The first update after :meth:`reset`
    starts at ``follow_distance``.
    """

    def __init__(self, follow_distance, ramp_rate):
        self.follow_distance = float(follow_distance)
        self.ramp_rate = float(ramp_rate)
        self.reset()

    def reset(self):
        self.standstill = None
        self.gap = None
        self._headway = None
        self._stamp = None

    def update(self, stamp, headway, speed, hold=False):
        """The gap [m] at ``stamp`` [s] for the time headway ``headway`` [s] at ``speed`` [m/s];
        ``hold``: keep the standstill gap where it is."""
        stamp, headway, speed = float(stamp), float(headway), max(float(speed), 0.0)
        if not (math.isfinite(stamp) and math.isfinite(headway) and math.isfinite(speed)):
            raise DetectionInputError('FollowGap.update: stamp, headway and speed must be finite')
        if self.standstill is None or stamp < self._stamp:
            standstill = self.follow_distance
        else:
            standstill = self.standstill + (self._headway - headway) * speed
            if not hold:
                standstill = float(gap_profile(standstill, self.follow_distance, self.ramp_rate,
                                               stamp - self._stamp))
        self.standstill, self._headway, self._stamp = standstill, headway, stamp
        self.gap = standstill + headway * speed
        return self.gap


@dataclass(frozen=True)
class PredecessorMotion:
    """The predecessor's own motion at a scan's stamp, from its odometry over the network (and
    its velocity command when that is fresh): ``speed`` [m/s], ``acceleration`` [m/s^2],
    ``age`` of the newest odometry at the stamp [s], ``offset``: how far its odometry disagrees
    with the laser's view of it [m] (:meth:`PredecessorLink.motion`), ``command_age``: of the
    command the acceleration came from [s] (``None``: from the odometry's speeds)."""

    speed: float
    acceleration: float
    age: float
    offset: float
    command_age: Optional[float] = None


class PredecessorLink:
    """The predecessor's odometry (``nav_msgs/Odometry`` of the robot ahead) and velocity command,
    checked before a follower uses them as feed-forward.

    A message with a NaN/inf field, or stamped no later than the newest one (out of order), is
    refused (:meth:`add_odometry`, :meth:`add_command` return why). At a scan
    (:meth:`motion`) the data are not used when the newest odometry is more than ``timeout`` [s]
    from the scan's stamp (the link is down, or the clocks differ), or when it disagrees with
    the laser by more than ``max_offset`` [m]. The predecessor's odometry frame is its own, so the
    comparison is :func:`rigid_offset`: its positions at the consistent scans of the last
    ``window`` [s] are laid onto the laser's estimates of it by the best rigid motion, and the
    offset is how far its position now then lies from the laser's estimate now. A laser that
    jumped to another robot, odometry of the wrong robot on a curve, or odometry that slips all
    show. After ``window`` s of disagreement the history starts over (the predecessor's
    odometry may have been reset).

    Used, the predecessor's speed is its odometry's, carried to the scan's stamp with its
    acceleration. The acceleration is the base's lag model (config/pioneer2dx.yaml) applied to
    its command, ``(v_cmd - v) / lag`` within +-``max_acceleration``, while the command is fresh
    (a command leads the motion by the lag); otherwise the least-squares slope of its odometry's
    speeds over ``acceleration_window`` [s].
    """

    def __init__(self, timeout, max_offset, window, lag, max_acceleration, acceleration_window):
        self.timeout = float(timeout)
        self.max_offset = float(max_offset)
        self.window = float(window)
        self.lag = float(lag)
        self.max_acceleration = float(max_acceleration)
        self.acceleration_window = float(acceleration_window)
        self._poses = PoseBuffer(span=max(2.0, 2.0 * self.timeout))
        self.reset()

    def reset(self):
        """Forget everything the link said."""
        self._poses.clear()
        self._speeds = collections.deque()     # (stamp, speed) of the odometry
        self._command = None                   # (stamp, speed)
        self._pairs = collections.deque()      # (stamp, laser x, laser y, odometry x, odometry y)
        self._disagreeing = None               # stamp since which every pair disagreed
        self.offset = None                     # m, the last offset computed

    @property
    def latest_stamp(self):
        return self._poses.latest_stamp

    def add_odometry(self, stamp, pose, speed):
        """Take the predecessor's odometry: ``pose`` (x, y, theta) in its own odometry frame and
        ``speed`` [m/s] along its heading at ``stamp`` [s]. Returns None, or why it was refused."""
        values = (stamp, speed) + tuple(pose)
        if len(values) != 5 or not all(math.isfinite(float(v)) for v in values):
            return 'NaN/inf in the predecessor\'s odometry'
        latest = self._poses.latest_stamp
        if latest is not None and float(stamp) <= latest:
            return 'predecessor odometry out of order (stamp %.3f s, newest %.3f s)' % (stamp, latest)
        stamp, speed = float(stamp), float(speed)
        self._poses.add(stamp, pose)
        self._speeds.append((stamp, speed))
        while self._speeds[0][0] < stamp - self.acceleration_window - 1e-9:
            self._speeds.popleft()
        return None

    def add_command(self, stamp, speed):
        """Take the predecessor's velocity command ``speed`` [m/s] received at ``stamp`` [s].
        Returns None, or why it was refused."""
        if not (math.isfinite(float(stamp)) and math.isfinite(float(speed))):
            return 'NaN/inf in the predecessor\'s velocity command'
        if self._command is not None and float(stamp) <= self._command[0]:
            return 'predecessor command out of order (stamp %.3f s, newest %.3f s)' % (
                stamp, self._command[0])
        self._command = (float(stamp), float(speed))
        return None

    def motion(self, stamp, leader_xy):
        """``(PredecessorMotion, reason)`` at the scan ``stamp`` [s] whose laser sees the
        predecessor at ``leader_xy`` (the follower's odometry frame), or ``(None, reason)`` when
        the data must not be used."""
        stamp = float(stamp)
        latest = self._poses.latest_stamp
        if latest is None:
            return None, 'no odometry from the predecessor yet'
        age = stamp - latest
        if abs(age) > self.timeout:
            return None, ('the predecessor\'s odometry is %.2f s %s the scan (> predecessor_timeout '
                          '%g s)' % (abs(age), 'older than' if age > 0 else 'ahead of', self.timeout))
        lx, ly = check_point(leader_xy, 'leader position')
        px, py, _ = self._poses.pose_at(stamp, self.timeout)
        while self._pairs and self._pairs[0][0] < stamp - self.window:
            self._pairs.popleft()
        offset = 0.0 if not self._pairs else rigid_offset(
            np.asarray(self._pairs)[:, 3:5], np.asarray(self._pairs)[:, 1:3], (px, py), (lx, ly),
            self.max_offset)
        self.offset = offset
        if offset > self.max_offset:
            if self._disagreeing is None:
                self._disagreeing = stamp
            elif stamp - self._disagreeing > self.window:
                self._pairs.clear()            # the predecessor's odometry frame may have moved
                self._disagreeing = None
            return None, ('the predecessor\'s odometry disagrees with the laser by %.2f m '
                          '(> predecessor_max_offset %g m)' % (offset, self.max_offset))
        self._disagreeing = None
        self._pairs.append((stamp, lx, ly, px, py))
        speed = self._speeds[-1][1]
        command, command_age = self._command, None
        if command is not None and abs(stamp - command[0]) <= self.timeout:
            command_age = stamp - command[0]
            acceleration = (command[1] - speed) / self.lag if self.lag > 0.0 else 0.0
        else:
            acceleration = speed_slope([t for t, _ in self._speeds], [v for _, v in self._speeds])
        bound = self.max_acceleration
        acceleration = min(max(acceleration, -bound), bound)
        return PredecessorMotion(speed=max(0.0, speed + acceleration * max(age, 0.0)),
                                 acceleration=acceleration, age=age, offset=offset,
                                 command_age=command_age), 'fresh'


def rigid_offset(told, seen, told_now, seen_now, min_spread):
    """How far [m] a position ``told_now`` in one frame lies from ``seen_now`` in another, the
    frames related by the rigid motion (rotation and translation, least squares: 2-D Procrustes)
    that best lays the earlier positions ``told`` (n, 2) onto ``seen`` (n, 2). When ``told``
    spreads less than ``min_spread`` [m] (RMS about its mean: a predecessor standing still, whose
    rotation the points cannot tell) only distances from the means are compared,
    ``| |told_now - mean| - |seen_now - mean| |``."""
    told, seen = np.asarray(told, dtype=float), np.asarray(seen, dtype=float)
    p, q = np.asarray(told_now, dtype=float), np.asarray(seen_now, dtype=float)
    p0, q0 = told.mean(axis=0), seen.mean(axis=0)
    a, b = told - p0, seen - q0
    if told.shape[0] < 3 or math.sqrt(float(np.mean(np.sum(a * a, axis=1)))) < min_spread:
        return abs(float(np.hypot(*(p - p0))) - float(np.hypot(*(q - q0))))
    angle = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])),
                       float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))
    c, s_ = math.cos(angle), math.sin(angle)
    d = p - p0
    return float(np.hypot(q0[0] + c * d[0] - s_ * d[1] - q[0], q0[1] + s_ * d[0] + c * d[1] - q[1]))


@dataclass(frozen=True)
class ConvoyPlan:
    """What a follower keeps at one scan: ``mode`` (one of :data:`CONVOY_MODES`) and why,
    the predecessor's ``motion`` to feed forward (``None``: the laser estimate's), the ``gap``
    kept now [m], the policy's ``gap_target`` [m] it moves to at ``gap_rate`` [m/s], and the
    ``time_headway`` [s] of the policy in force."""

    mode: str
    reason: str
    motion: Optional[PredecessorMotion]
    gap: float
    gap_target: float
    gap_rate: float
    time_headway: float

    def gaps(self, t):
        """The gap [m] at the horizon times ``t`` [s] of a timed reference."""
        return gap_profile(self.gap, self.gap_target, self.gap_rate, t)


class ConvoyFollower:
    """The convoy side of a follower: which data drive its reference, and the gap it keeps.

    ``cooperative`` off: **laser-only**, the spacing ``policy`` (``constant``: ``follow_distance``;
    ``time_headway``: ``follow_distance + time_headway * v``, v the follower's own speed).
    Cooperative, with the predecessor's data usable (:class:`PredecessorLink`):
    **cooperative**, the same policy, the predecessor's speed and acceleration as feed-forward.
    Cooperative with the data unusable: **fallback**, laser-only with a time headway of at
    least ``reference.fallback_time_headway`` (string stable without communication for this
    base: docs/convoy.md). :class:`FollowGap` keeps the gap continuous at every change: the
    fallback's headway starts from the gap there is and changes it only as the follower's speed
    changes; back in cooperative (or laser-only) mode the gap returns to the policy's at
    ``reference.gap_ramp_rate``.
    """

    def __init__(self, config, cooperative=False, policy='constant', time_headway=0.0,
                 timeout=0.3, max_offset=0.3, lag=0.0, max_acceleration=math.inf):
        self.config = reference_config(config)
        if policy not in SPACING_POLICIES:
            raise DetectionInputError('spacing policy must be one of %s, got %r'
                                      % (', '.join(SPACING_POLICIES), policy))
        self.policy = policy
        self.time_headway = float(time_headway) if policy == 'time_headway' else 0.0
        self.link = PredecessorLink(timeout, max_offset, self.config.predecessor_window, lag,
                                    max_acceleration, self.config.acceleration_window) \
            if cooperative else None
        self.follow_gap = FollowGap(self.config.follow_distance, self.config.gap_ramp_rate)

    def reset(self):
        """The leader's track was reset: the next gap is the policy's at follow_distance."""
        self.follow_gap.reset()

    def plan(self, stamp, leader_xy, own_speed):
        """The :class:`ConvoyPlan` at the scan ``stamp`` [s], the laser seeing the predecessor at
        ``leader_xy``, the follower moving at ``own_speed`` [m/s]."""
        motion = None
        if self.link is None:
            mode, reason = 'laser-only', 'cooperative is off'
            headway = self.time_headway
        else:
            motion, why = self.link.motion(stamp, leader_xy)
            if motion is None:
                mode, reason = 'fallback', why
                headway = max(self.time_headway, self.config.fallback_time_headway)
            else:
                mode = 'cooperative'
                reason = 'predecessor data %.2f s old, %.2f m from the laser\'s view' % (
                    motion.age, motion.offset)
                headway = self.time_headway
        self.follow_gap.follow_distance = self.config.follow_distance
        gap = self.follow_gap.update(stamp, headway, own_speed, hold=mode == 'fallback')
        target = (gap if mode == 'fallback'
                  else spacing_target(self.config.follow_distance, headway, own_speed))
        return ConvoyPlan(mode=mode, reason=reason, motion=motion, gap=gap, gap_target=target,
                          gap_rate=self.follow_gap.ramp_rate, time_headway=headway)
