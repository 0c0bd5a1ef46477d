"""The follower's reference (paper, section 6.1; Fig. 13): the point ``follow_distance`` behind
the leader along the leader's own track (breadcrumbs), and the leader-follower distance of
Fig. 13b. No rclpy."""
import math
from dataclasses import dataclass

import numpy as np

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

    def reference(self, follower_pose):
        """The follower's reference given its pose (x, y[, theta]) in the odometry frame."""
        if self._leader is None:
            raise DetectionInputError('no leader position yet: call add_leader() or update() first')
        fx, fy, _ = check_pose(follower_pose, 'follower pose', allow_xy=True)
        cfg = self.config
        pts, arc, head = self._polyline()
        progress = self._project(pts, arc, fx, fy)
        self._progress = min(max(self._progress, progress), head)
        lx, ly = self._leader
        distance = math.hypot(lx - fx, ly - fy)
        target = head - cfg.follow_distance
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

    def update(self, leader_xy, follower_pose):
        """Record the leader's position and return the follower's :class:`FollowReference`."""
        fx, fy, _ = check_pose(follower_pose, 'follower pose', allow_xy=True)
        self.add_leader(leader_xy, (fx, fy))
        return self.reference(follower_pose)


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
        n = len(self._stamps)
        if n < 3 or stamp - self._first < self.config.acceleration_settle:
            return 0.0
        mean_t = sum(self._stamps) / n
        mean_v = sum(self._speeds) / n
        spread = sum((t - mean_t) ** 2 for t in self._stamps)
        if spread <= 0.0:
            return 0.0
        slope = sum((t - mean_t) * (v - mean_v) for t, v in zip(self._stamps, self._speeds)) / spread
        bound = self.config.max_acceleration
        return min(max(slope, -bound), bound)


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
