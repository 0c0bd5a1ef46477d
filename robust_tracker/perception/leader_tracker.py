"""Leader tracking (paper, section 6.1: the leader's relative position "obtained through an
external laser sensor"): the returns that are not static :mod:`.background` are clustered
(:mod:`.segmentation`), every moving object is tracked, and the leader, acquired among them in a
gate ahead of the robot, is followed with a constant-velocity Kalman filter in the odometry frame
through brief occlusions, with the state machine SEARCHING -> TRACKING -> OCCLUDED -> LOST. All numbers live in
``config/leader_follower.yaml`` (:func:`.config.load_leader_follower_config`). No rclpy.
"""
import enum
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .background import BackgroundMap
from .config import (DetectionInputError, LeaderFollowerConfig, check_pose, finite_number,
                     load_leader_follower_config)
from .segmentation import Cluster, beam_layout, check_scan, segment_points

_TWO_PI = 2.0 * math.pi


class LeaderState(str, enum.Enum):
    """Tracker states: no leader yet, leader seen this scan, leader briefly unseen, leader lost."""

    SEARCHING = 'SEARCHING'
    TRACKING = 'TRACKING'
    OCCLUDED = 'OCCLUDED'
    LOST = 'LOST'

    def __str__(self):
        return self.value


@dataclass(frozen=True)
class StateChange:
    """A tracker state transition, ready for a log line (``str(event)``)."""

    stamp: float
    previous: LeaderState
    current: LeaderState
    track_id: int
    reason: str

    def __str__(self):
        return 'leader %s -> %s at t=%.3f s (track %d): %s' % (
            self.previous.value, self.current.value, self.stamp, self.track_id, self.reason)


@dataclass(frozen=True)
class LeaderEstimate:
    """The tracker's output for one scan.

    ``position``/``velocity``: leader estimate in the odometry frame [m, m/s], ``None`` while
    SEARCHING or LOST; ``covariance``: 2x2 position covariance [m^2]; ``range``/``bearing``: the
    estimate seen from the robot's base frame at this scan [m, rad]; ``detected``: a cluster was
    associated in this scan (``cluster`` is it, sensor frame); ``coasting``: OCCLUDED for longer
    than ``occlusion_timeout`` (the position is held, no longer predicted); ``event``: the state
    change that happened at this scan, if any; ``width``/``length``: extent of the leader's visible
    outline across/along its heading [m] (about the 90th percentile over the last 50 detections while
    it moved; ``None`` before it has moved).
    """

    stamp: float
    state: LeaderState
    track_id: int
    position: Optional[tuple] = None
    velocity: Optional[tuple] = None
    covariance: Optional[np.ndarray] = None
    range: Optional[float] = None
    bearing: Optional[float] = None
    detected: bool = False
    coasting: bool = False
    cluster: Optional[Cluster] = None
    event: Optional[StateChange] = None
    width: Optional[float] = None
    length: Optional[float] = None

    @property
    def valid(self):
        """A leader position is available (TRACKING or OCCLUDED)."""
        return self.position is not None


def _inverse_2x2(A, diagonal):
    """Inverse of ``A + diagonal * I`` for a symmetric 2 x 2 ``A`` (the innovation covariance)."""
    a, b, d = A[0, 0] + diagonal, A[0, 1], A[1, 1] + diagonal
    det = a * d - b * b
    return np.array([[d / det, -b / det], [-b / det, a / det]])


class _Object:
    """One thing seen in the scans that is not background: the leader, a passer-by, or clutter
    not learnt yet. ``history``: (t, x, y) of the scans in which both of its ends were its own
    edges (see :meth:`LeaderTracker._measurements`), the last ``acquire_window`` seconds."""

    __slots__ = ('x', 'y', 'vx', 'vy', 'stamp', 'first_seen', 'hits', 'history', 'moving', 'moved',
                 'leader_part', 'apart', 'judged', 'x0', 'y0', 'span')

    def __init__(self, stamp, x, y):
        self.x, self.y, self.vx, self.vy = x, y, 0.0, 0.0
        self.x0, self.y0, self.span = x, y, 0.0    # first position, farthest distance from it
        self.stamp = self.first_seen = stamp
        self.hits = 0
        self.history = []
        self.moving = False      # significant motion over the current window (see LeaderTracker._judge)
        self.moved = False       # ... whenever it was judged during its life
        self.judged = -math.inf  # stamp of the last judgement
        self.leader_part = -math.inf   # last time its measurement was (part of) the leader's
        self.apart = -math.inf         # last time it was distinct_distance from the detected leader


class LeaderTracker:
    """Detects the leader in laser scans and tracks it in the odometry frame.

    ``laser_mount`` = (x [m], y [m], yaw [rad]) is the laser's pose in the robot's base frame; each
    :meth:`update` needs the robot's odometry pose at the scan time, so returns are mapped
    sensor -> base -> odom and the leader's own motion is separated from the follower's.

    Each scan, in this order:

    1. **Static world removed.** Returns in (or next to) cells of the decaying occupancy map of
       :mod:`.background` that hold ``background.min_time`` of evidence are walls and furniture
       and are dropped before clustering (:mod:`.segmentation`), so a leader beside a wall or a box
       keeps its own outline. Every return except the leader's own is learnt into the map after the
       scan; cells under the previous scan's returns that this scan sees through are forgotten
       (``background.clear_margin``: a person who stood still and walks away).
    2. **Objects.** Clusters of plausible width (``gate.min_width``..``gate.max_width``) are the
       candidates; leg-sized ones (``tracker.group_max_width``) within ``tracker.group_radius`` of
       each other (a person's two legs) form one measurement. A cluster's centre comes from its
       outline: the point ``near + e / 2`` along the ray through the middle of its visible chord
       (``near``: the smallest 3-return running mean of its ranges; ``e``: the chord plus one beam
       spacing, as the object's edges lie between beams), i.e. the centre of a circle (a leg) or of
       a square (a robot seen from behind or across a corner) whose visible extent is ``e``. For a
       rigid leader (its typical extent wider than ``group_max_width``) the filter uses the median
       extent of its last uncut views instead (:meth:`_learnt_centre`), so one default serves a
       person, a Pioneer and a small robot. A cluster end is the object's own edge when the
       neighbouring beam sees nothing, or something at least ``segmentation.edge_margin`` farther
       that does not continue the cluster's surface (within ``segmentation.continuation_tolerance``
       of its last step's extension: a wall broken up at grazing incidence); a nearer neighbour (an
       occluder), the end of the field of view or a return near ``range_max`` cut it: the leader's
       filter then places the centre from the own edge and trusts it ``cut_std_factor`` times less.
    3. **All movers tracked.** Every measurement is associated (greedy nearest neighbour, at most
       ``max_speed * time unseen + 3 measurement_std`` from the object's constant-velocity
       prediction) with an object, new ones are created (not for a leg-sized measurement within
       ``group_radius`` of an established object's: a person's other leg), objects unseen for
       ``tracker.object_timeout`` are forgotten. Motion is judged only on the scans in which both
       ends of the measurement were the object's own edges (a wall fragment whose visible piece
       slides with the robot never counts), by a least-squares fit over ``acquire_window``
       (:meth:`_significant_motion`, evaluated where a decision needs it, :meth:`_judge`).
    4. **The leader.** SEARCHING or LOST: the object in the gate ahead (``gate.min_range``..
       ``gate.max_range``, ``|bearing| <= gate.bearing_half_width`` in the base frame), seen in at
       least ``acquire_scans`` scans, that moves now, becomes the leader (TRACKING); within
       ``reacquire_window`` s of a LOST the mover nearest to the last leader position (within
       ``reacquire_radius``) is preferred, otherwise the nearest to the robot. TRACKING: a
       constant-velocity Kalman filter (state x, y, vx, vy; white-acceleration density
       ``accel_psd``) takes the measurement of smallest Mahalanobis distance inside its gate
       (``gate_chi2`` and ``association_distance + max_speed * time unseen``) with the leg-sized
       ones within ``group_radius`` of it; a measurement that another established mover explains
       better (a person crossing between the robots, :meth:`_associate_leader`) is never the
       leader's, so the leader is re-found after the crossing or a short occlusion. Unseen:
       OCCLUDED, predicted for up to ``occlusion_timeout`` s, then held; LOST after
       ``lost_timeout`` s unseen.
    5. **Demotion.** A leader track whose measurement belongs (by the association of step 3) to
       an object that has stayed within ``association_distance`` of where it was first seen and has
       never been seen moving for ``static_demote_time`` s sits on static structure (it slid onto a
       box or a wall piece the map had not learnt yet): LOST, and that object's returns are learnt
       from then on. This is how a leader that stops and waits is told apart: the object its
       measurement belongs to is the one that was seen moving into that place (acquisition needs
       motion), so it keeps its track however long it waits, and its own returns never enter the
       map.

    Every state change is returned once as :class:`StateChange` in the estimate's ``event``.
    """

    def __init__(self, config=None, laser_mount=(0.0, 0.0, 0.0)):
        if config is None:
            config = load_leader_follower_config()
        if not isinstance(config, LeaderFollowerConfig):
            raise DetectionInputError('config must be a LeaderFollowerConfig, got %r' % (type(config).__name__,))
        self.config = config
        mx, my, myaw = check_pose(laser_mount, 'laser_mount')
        self.laser_mount = (mx, my, myaw)
        self.last_event = None
        self._track_count = 0
        self._trig = None
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def reset(self):
        """Forget the leader, every object and every scan seen (state SEARCHING)."""
        self._state = LeaderState.SEARCHING
        self._track_id = 0
        self._x = None            # [x, y, vx, vy] odom
        self._P = None
        self._last_stamp = None
        self._last_seen = None
        self._n_beams = None
        self._objects = []
        self._lost_at = None      # (stamp, x, y) of the last LOST
        self._size = []           # recent (width, length) of the leader's outline
        self._extents = []
        self._background = BackgroundMap(self.config.background)
        self._prev_points = None
        self._leader_obj = None   # the leader's _Object
        self.last_event = None

    @property
    def state(self):
        """Current :class:`LeaderState`."""
        return self._state

    @property
    def track_id(self):
        """Id of the current track (0 when there is none); a new track gets a new id."""
        return self._track_id

    @property
    def objects(self):
        """Positions (odom frame, shape (n, 2)) of every object tracked now, the leader's included."""
        return np.array([(o.x, o.y) for o in self._objects]).reshape(-1, 2)

    # -- Kalman filter -----------------------------------------------------------------------
    def _predict(self, stamp, dt):
        """Constant-velocity prediction over ``dt``; the position is extrapolated only until
        ``occlusion_timeout`` s after the last detection, then held (velocity zeroed) while the
        covariance keeps growing."""
        cfg = self.config.tracker
        coasted = max(0.0, stamp - dt - self._last_seen)          # already predicted before this scan
        move = min(dt, max(0.0, cfg.occlusion_timeout - coasted))
        x = self._x
        x[0] += move * x[2]
        x[1] += move * x[3]
        F = np.array([[1.0, 0.0, move, 0.0], [0.0, 1.0, 0.0, move],
                      [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        q = cfg.accel_psd
        q11, q12, q22 = q * dt ** 3 / 3.0, q * dt ** 2 / 2.0, q * dt
        Q = np.array([[q11, 0.0, q12, 0.0], [0.0, q11, 0.0, q12],
                      [q12, 0.0, q22, 0.0], [0.0, q12, 0.0, q22]])
        self._P = F @ self._P @ F.T + Q
        if move < dt:
            x[2] = x[3] = 0.0

    def _update(self, z, std=None):
        cfg = self.config.tracker
        P = self._P
        std = cfg.measurement_std if std is None else std
        K = P[:, :2] @ _inverse_2x2(P[:2, :2], std ** 2)
        nu = np.asarray(z) - self._x[:2]
        self._x = self._x + K @ nu
        I_KH = np.eye(4)
        I_KH[:, :2] -= K
        self._P = I_KH @ P @ I_KH.T + std ** 2 * (K @ K.T)  # Joseph form
        speed = math.hypot(self._x[2], self._x[3])
        if speed > cfg.max_speed:
            self._x[2:] *= cfg.max_speed / speed

    def _start_track(self, stamp, obj):
        cfg = self.config.tracker
        self._track_count += 1
        self._track_id = self._track_count
        vx, vy = obj.vx, obj.vy
        speed = math.hypot(vx, vy)
        if speed > cfg.max_speed:
            vx, vy = vx * cfg.max_speed / speed, vy * cfg.max_speed / speed
        self._x = np.array([obj.x, obj.y, vx, vy])
        sv = cfg.initial_velocity_std ** 2
        sp = cfg.measurement_std ** 2
        self._P = np.diag([sp, sp, sv, sv])
        self._last_seen = stamp
        obj.leader_part = stamp
        self._leader_obj = obj
        self._size = []
        self._extents = []        # visible extents of its uncut single-cluster views

    # -- main entry ---------------------------------------------------------------------------
    def update(self, stamp, ego_pose, ranges, angle_min, angle_increment, range_min, range_max,
               angle_max=None):
        """Process one scan taken at ``stamp`` [s] with the robot at ``ego_pose`` (odom frame).

        The scan arguments are the ``sensor_msgs/LaserScan`` fields. Returns a
        :class:`LeaderEstimate`. Raises :class:`DetectionInputError` for a NaN/inf pose or stamp,
        a stamp earlier than the previous one, a malformed scan, or a beam count that differs
        from the previous scans'.
        """
        stamp = finite_number(stamp, 'stamp')
        ex, ey, eth = check_pose(ego_pose, 'ego_pose')
        r, angle_min, angle_increment, range_min, range_max = check_scan(
            ranges, angle_min, angle_increment, range_min, range_max, angle_max)
        if self._n_beams is not None and r.shape[0] != self._n_beams:
            raise DetectionInputError('ranges has %d beams, previous scans had %d'
                                      % (r.shape[0], self._n_beams))
        if self._last_stamp is not None and stamp < self._last_stamp:
            raise DetectionInputError('stamp %.6f s is earlier than the previous scan (%.6f s)'
                                      % (stamp, self._last_stamp))
        self._n_beams = r.shape[0]
        dt = 0.0 if self._last_stamp is None else stamp - self._last_stamp
        self._last_stamp = stamp
        return self._step(stamp, dt, (ex, ey, eth), r, angle_min, angle_increment, range_min, range_max)

    def _to_odom(self, ego):
        """Planar transform sensor -> odom as (cos, sin, tx, ty)."""
        mx, my, myaw = self.laser_mount
        ex, ey, eth = ego
        c, s = math.cos(eth), math.sin(eth)
        yaw = eth + myaw
        return math.cos(yaw), math.sin(yaw), ex + c * mx - s * my, ey + s * mx + c * my

    def _beams(self, n, angle_min, angle_increment):
        """Cached (cos, sin) of the beam angles."""
        key = (n, angle_min, angle_increment)
        if self._trig is None or self._trig[0] != key:
            ang = angle_min + np.arange(n) * angle_increment
            self._trig = (key, np.cos(ang), np.sin(ang))
        return self._trig[1], self._trig[2]

    def _measurements(self, r, angle_min, angle_increment, range_min, range_max, ego, stamp):
        """Foreground measurements of one scan.

        Returns ``(meas, points, valid_idx)``: ``meas`` a list of tuples (x, y odom centre, base
        range, base bearing, both edges own, group, first cluster index, (segments, cluster
        indices), leg-sized); ``points`` the odom points of every valid return and ``valid_idx``
        their beam indices.
        """
        seg_cfg = self.config.segmentation
        gate = self.config.gate
        n, full = beam_layout(r.shape[0], angle_increment)
        r = r[:n]
        cos_b, sin_b = self._beams(n, angle_min, angle_increment)
        with np.errstate(invalid='ignore'):
            valid = np.isfinite(r) & (r >= range_min) & (r <= range_max)
        idx = np.flatnonzero(valid)
        rv = r[idx]
        px, py = rv * cos_b[idx], rv * sin_b[idx]
        c, s, tx, ty = self._to_odom(ego)
        self._tf = (c, s, tx, ty)
        self._yaw_sensor = ego[2] + self.laser_mount[2]
        points = np.stack([tx + c * px - s * py, ty + s * px + c * py], axis=1)
        self._clear_seen_through(r, n, full, angle_min, angle_increment, c, s, tx, ty)
        fg = ~self._background.is_static(points, stamp)
        seg = segment_points(idx[fg], rv[fg], px[fg], py[fg], n, full, seg_cfg.jump_distance,
                             seg_cfg.max_gap_beams, seg_cfg.min_points)
        meas = []
        if not len(seg):
            return meas, points, idx
        k = np.flatnonzero((seg.width >= gate.min_width) & (seg.width <= gate.max_width))
        if k.shape[0] == 0:
            return meas, points, idx
        first, last = seg.first[k], seg.last[k]
        margin = seg_cfg.edge_margin
        with np.errstate(invalid='ignore'):
            tol = seg_cfg.continuation_tolerance
            nk = k.shape[0]
            end = np.concatenate((first, last))
            nb = np.concatenate((first - 1, last + 1))
            e = np.concatenate((seg.starts[k], seg.ends[k] - 1))
            inner = np.concatenate((seg.starts[k] + 1, seg.ends[k] - 2))
            if full:
                nb %= n
                outside = False
            else:
                outside = (nb < 0) | (nb >= n)
                nb = np.clip(nb, 0, n - 1)
            re = r[end]
            rn = r[nb]
            near = rn < re + margin                  # NaN / +inf (nothing seen) compare False
            # a farther neighbour on the extension of the cluster's last step is the same surface
            # broken up by grazing incidence (a wall), not the object's edge
            ex_, ey_ = seg.px[e], seg.py[e]
            ux, uy = ex_ - seg.px[inner], ey_ - seg.py[inner]
            nx, ny = rn * cos_b[nb] - ex_, rn * sin_b[nb] - ey_
            norm = np.maximum(np.hypot(ux, uy), 1e-9)
            continues = (np.isfinite(rn) & (nx * ux + ny * uy > 0.0)
                         & (np.abs(nx * uy - ny * ux) <= tol * norm))
            edge = ~(outside | near | continues) & (re < range_max - margin)
            own = (edge[:nk], edge[nk:])
        # centre of the outline: min range + extent / 2 along the ray through the chord's middle; the
        # chord between the end returns falls short of the object's extent by 0..2 beam spacings
        # (the edges lie between beams), one spacing on average
        s0, s1 = seg.starts[k], seg.ends[k] - 1
        mx_, my_ = 0.5 * (seg.px[s0] + seg.px[s1]), 0.5 * (seg.py[s0] + seg.py[s1])
        mid = np.maximum(np.hypot(mx_, my_), 1e-9)
        extent = seg.width[k] + mid * angle_increment
        near_k = self._near_range(seg, k)
        scale = (near_k + 0.5 * extent) / mid
        sx, sy = mx_ * scale, my_ * scale
        ox, oy = tx + c * sx - s * sy, ty + s * sx + c * sy
        ex, ey, eth = ego
        ce, se = math.cos(eth), math.sin(eth)
        own_l, own_r = own
        radius2 = self.config.tracker.group_radius ** 2
        group = [0]
        small = seg.width[k] <= self.config.tracker.group_max_width
        for j in range(1, k.shape[0] + 1):
            if (j < k.shape[0] and small[j] and small[group[0]]
                    and (ox[j] - ox[group[0]]) ** 2 + (oy[j] - oy[group[0]]) ** 2 <= radius2):
                group.append(j)
                continue
            g0, g1 = group[0], group[-1]
            if len(group) == 1:
                gx, gy = float(ox[g0]), float(oy[g0])
            else:
                gx, gy = float(ox[group].mean()), float(oy[group].mean())
            gdx, gdy = gx - ex, gy - ey
            meas.append((gx, gy, math.hypot(gdx, gdy), math.atan2(-se * gdx + ce * gdy, ce * gdx + se * gdy),
                         bool(own_l[g0] and own_r[g1]),
                         group, int(k[g0]), (seg, k[group]), bool(small[g0]),
                         None if len(group) > 1 else (bool(own_l[g0]), bool(own_r[g0]), float(extent[g0]),
                                                      float(near_k[g0]))))
            group = [j]
        return meas, points, idx

    @staticmethod
    def _near_range(seg, k):
        """Nearest range of clusters ``k``, of the 3-return running mean where a cluster has >= 3
        returns: the minimum of raw noisy returns lies about 2 noise std short of the surface."""
        near = seg.min_range[k].copy()
        count = seg.ends[k] - seg.starts[k]
        many = count >= 3
        if many.any():
            rr = np.hypot(seg.px, seg.py)
            smooth = (rr[:-2] + rr[1:-1] + rr[2:]) * (1.0 / 3.0)
            bounds = np.stack((seg.starts[k][many], seg.ends[k][many] - 2), axis=1).ravel()
            near[many] = np.minimum.reduceat(np.append(smooth, np.inf), bounds)[::2]
        return near

    def _clear_seen_through(self, r, n, full, angle_min, angle_increment, c, s, tx, ty):
        """Forget the map evidence under the previous scan's returns that this scan sees through:
        the beam towards such a point and both its neighbours reach ``background.clear_margin``
        farther (or see nothing), so the object there has left."""
        prev = self._prev_points
        if prev is None or prev.shape[0] == 0:
            return
        dx, dy = prev[:, 0] - tx, prev[:, 1] - ty
        sx, sy = c * dx + s * dy, -s * dx + c * dy                 # odom -> sensor frame
        rng = np.hypot(sx, sy)
        b = np.rint((np.arctan2(sy, sx) - angle_min) / angle_increment).astype(np.int64)
        if full:
            b %= n
            inside = np.ones(b.shape[0], bool)
        else:
            b = np.where(b < 0, b + int(round(_TWO_PI / angle_increment)), b)
            inside = (b >= 1) & (b <= n - 2)
            b = np.clip(b, 1, n - 2)
        rr = np.where(np.isnan(r), np.inf, r)
        reach = np.minimum(np.minimum(rr[(b - 1) % n], rr[b]), rr[(b + 1) % n])
        seen = inside & (reach > rng + self.config.background.clear_margin)
        if seen.any():
            cells = prev[seen]
            cells = cells[self._background.is_static(cells, self._last_stamp)]   # only what would mask
            self._background.clear(cells)

    def _event(self, stamp, new, reason):
        event = StateChange(stamp, self._state, new, self._track_id, reason)
        self._state = new
        self.last_event = event
        return event

    def _significant_motion(self, hist):
        """Least-squares velocity of an object's positions if it really moves, else None.

        The object moves when the fitted displacement over its history is at least
        ``acquire_min_displacement`` and the fitted speed is at least ``acquire_motion_z``
        standard errors above zero (residual scatter pooled over x and y): centroid jitter of a
        sparse static object, however large, has no consistent direction.
        """
        cfg = self.config.tracker
        n = len(hist)
        mt = sum(h[0] for h in hist) / n
        mx = sum(h[1] for h in hist) / n
        my = sum(h[2] for h in hist) / n
        stt = sxt = syt = sxx = syy = 0.0
        for t, x, y in hist:
            t, x, y = t - mt, x - mx, y - my
            stt += t * t
            sxt += t * x
            syt += t * y
            sxx += x * x
            syy += y * y
        if stt <= 0.0:
            return None
        vx, vy = sxt / stt, syt / stt                       # least-squares velocity
        residual = sxx + syy - (vx * sxt + vy * syt)        # sum of squared residuals, x and y
        dof = 2 * n - 4
        sigma = math.sqrt(max(residual, 0.0) / dof) if dof > 0 else 0.0
        speed = math.hypot(vx, vy)
        span = hist[-1][0] - hist[0][0]
        if speed * span < cfg.acquire_min_displacement:
            return None
        if speed < cfg.acquire_motion_z * sigma / math.sqrt(stt):
            return None
        return (vx, vy)

    def _associate(self, stamp, meas):
        """Greedy nearest-neighbour assignment of measurements to the objects other than the
        leader's, each predicted at constant velocity and at most ``max_speed * time unseen + 3
        measurement_std`` away. Returns {measurement index: object}."""
        objects = [o for o in self._objects if o is not self._leader_obj]
        free = list(range(len(meas)))
        if not objects or not free:
            return {}
        mx = np.array([meas[b][0] for b in free])
        my = np.array([meas[b][1] for b in free])
        px, py, limit = self._predictions(objects, stamp)
        d = np.hypot(mx[None, :] - px[:, None], my[None, :] - py[:, None])
        pairs = np.argwhere(d <= limit[:, None])
        assigned, taken = {}, set()
        for a, b in pairs[np.argsort(d[pairs[:, 0], pairs[:, 1]], kind='stable')]:
            if a in taken or free[b] in assigned:
                continue
            taken.add(a)
            assigned[free[b]] = objects[a]
        return assigned

    def _predictions(self, objects, stamp):
        cfg = self.config.tracker
        age = stamp - np.array([o.stamp for o in objects])
        px = np.array([o.x for o in objects]) + np.array([o.vx for o in objects]) * age
        py = np.array([o.y for o in objects]) + np.array([o.vy for o in objects]) * age
        return px, py, cfg.max_speed * age + 3.0 * cfg.measurement_std

    def _associate_leader(self, stamp, meas, assigned):
        """The leader's measurements of this scan (indices), or [].

        Among the measurements in the filter's gate (:meth:`_leader_gate`), those that another
        object predicts better than the leader's filter, when that object is an established mover
        that has not been part of the leader within ``acquire_window`` but was at least
        ``distinct_distance`` from it (a person crossing between the robots: a person's other leg is
        never that far), are left to it; the one of smallest Mahalanobis distance is
        the leader, together with the measurements within ``group_radius`` of it (a person's other
        leg), whose centres are averaged.
        """
        cfg = self.config.tracker
        if not meas:
            return []
        mx = np.array([m[0] for m in meas])
        my = np.array([m[1] for m in meas])
        ok, d2 = self._leader_gate(stamp, mx, my, np.array([m[2] for m in meas]))
        if not ok.any():
            return []
        kf_x, kf_y = self._x[0], self._x[1]

        def other(b):
            """Measurement ``b`` belongs to another established mover that explains it better."""
            o = assigned.get(b)
            if o is None or not (o.hits >= cfg.acquire_scans and stamp - o.leader_part > cfg.acquire_window
                                 and stamp - o.apart <= cfg.acquire_window and self._judge(o, stamp)):
                return False
            age = stamp - o.stamp
            m = meas[b]
            return (math.hypot(m[0] - o.x - o.vx * age, m[1] - o.y - o.vy * age)
                    < math.hypot(m[0] - kf_x, m[1] - kf_y))

        candidates = [int(b) for b in np.flatnonzero(ok) if not other(int(b))]
        if not candidates:
            return []
        j = min(candidates, key=lambda b: d2[b])
        if not meas[j][8]:
            return [j]
        radius2 = cfg.group_radius ** 2
        min_range = self.config.gate.min_range
        group = [j]
        for b, m in enumerate(meas):       # leg-sized measurements near it: a person's other leg
            if (b != j and m[8] and m[2] >= min_range
                    and (m[0] - meas[j][0]) ** 2 + (m[1] - meas[j][1]) ** 2 <= radius2 and not other(b)):
                group.append(b)
        return group

    def _leader_gate(self, stamp, mx, my, mr):
        """(inside the leader filter's association gate, Mahalanobis distance^2) per measurement."""
        cfg = self.config.tracker
        gate = self.config.gate
        nu_x, nu_y = mx - self._x[0], my - self._x[1]
        Si = _inverse_2x2(self._P[:2, :2], cfg.measurement_std ** 2)
        d2 = Si[0, 0] * nu_x * nu_x + 2.0 * Si[0, 1] * nu_x * nu_y + Si[1, 1] * nu_y * nu_y
        unseen = stamp - self._last_seen
        return ((mr >= gate.min_range) & (mr <= cfg.track_max_range) & (d2 <= cfg.gate_chi2)
                & (np.hypot(nu_x, nu_y) <= cfg.association_distance + cfg.max_speed * unseen)), d2

    def _step(self, stamp, dt, ego, r, angle_min, angle_increment, range_min, range_max):
        cfg = self.config.tracker
        meas, points, valid_idx = self._measurements(r, angle_min, angle_increment, range_min, range_max,
                                                     ego, stamp)
        tracking = self._state in (LeaderState.TRACKING, LeaderState.OCCLUDED)
        if tracking:
            self._predict(stamp, dt)
        assigned = self._associate(stamp, meas)
        group = self._associate_leader(stamp, meas, assigned) if tracking else []
        radius2 = cfg.group_radius ** 2
        for b, m in enumerate(meas):
            obj = assigned.get(b)
            if obj is None:
                if b not in group and m[8] and any(
                        o.hits >= cfg.acquire_scans and meas[c][8]
                        and (meas[c][0] - m[0]) ** 2 + (meas[c][1] - m[1]) ** 2 <= radius2
                        for c, o in assigned.items()):
                    continue          # a leg beside an established object's: not a new object
                # also the leader's measurements: their objects say what the leader's filter sits on
                obj = assigned[b] = _Object(stamp, m[0], m[1])
                self._objects.append(obj)
            self._observe(obj, stamp, m)
        leader_m = owner = None
        if group:
            leader_m = self._merge(meas, group)
            self._observe(self._leader_obj, stamp, leader_m)
            owner = assigned.get(group[0])
            for b in group:
                if b in assigned:
                    assigned[b].leader_part = stamp
            far2 = cfg.distinct_distance ** 2
            for b, obj in assigned.items():
                m = meas[b]
                if (m[0] - leader_m[0]) ** 2 + (m[1] - leader_m[1]) ** 2 >= far2:
                    obj.apart = stamp
        self._objects = [o for o in self._objects
                         if o is self._leader_obj or stamp - o.stamp <= cfg.object_timeout]

        event = None
        chosen = None
        if tracking:
            unseen = stamp - self._last_seen
            if leader_m is not None:
                chosen = leader_m
                # a measurement cut by an occluder or the field of view: its centre is less certain,
                # and it is placed from its own edge with the extent learnt from uncut views
                z = self._learnt_centre(chosen)
                self._update(z, cfg.measurement_std * (1.0 if chosen[4] else cfg.cut_std_factor))
                self._learn_size(chosen)
                if self._state == LeaderState.OCCLUDED:
                    event = self._event(stamp, LeaderState.TRACKING, 're-acquired after %.2f s unseen' % unseen)
                self._last_seen = stamp
                self._judge(owner, stamp)          # keeps ``moved`` up to date while it is the leader's
                if (stamp - owner.first_seen >= cfg.static_demote_time and not owner.moved
                        and owner.span <= cfg.association_distance):
                    event = self._lose(stamp, 'the track sits on an object never seen moving for %.1f s '
                                       '(static structure)' % (stamp - owner.first_seen))
                    chosen = None
            elif self._state == LeaderState.TRACKING:
                event = self._event(stamp, LeaderState.OCCLUDED, 'no cluster within the association gate')
            elif unseen > cfg.lost_timeout:
                event = self._lose(stamp, 'unseen for %.2f s > lost_timeout %.2f s' % (unseen, cfg.lost_timeout))
        else:
            chosen = self._acquire(stamp, meas, assigned)
            if chosen is not None:
                chosen = m = meas[chosen]
                self._learn_size(m)
                event = self._event(stamp, LeaderState.TRACKING, 'acquired a moving object at %.2f m, %.0f deg'
                                    % (m[2], math.degrees(m[3])))

        self._update_background(points, valid_idx, chosen, stamp, dt)
        if self._state in (LeaderState.TRACKING, LeaderState.OCCLUDED):
            x = self._x
            ex, ey, eth = ego
            dx, dy = x[0] - ex, x[1] - ey
            c, s = math.cos(eth), math.sin(eth)
            width, length = self._size_estimate()
            return LeaderEstimate(
                stamp=stamp, state=self._state, track_id=self._track_id,
                position=(float(x[0]), float(x[1])), velocity=(float(x[2]), float(x[3])),
                covariance=self._P[:2, :2].copy(), range=math.hypot(dx, dy),
                bearing=math.atan2(-s * dx + c * dy, c * dx + s * dy),
                detected=chosen is not None,
                coasting=stamp - self._last_seen >= cfg.occlusion_timeout,
                cluster=None if chosen is None else chosen[7][0].cluster(chosen[6]), event=event,
                width=width, length=length)
        return LeaderEstimate(stamp=stamp, state=self._state, track_id=0, event=event)

    def _observe(self, obj, stamp, m):
        """Update an object with its measurement of this scan."""
        cfg = self.config.tracker
        obj.x, obj.y = m[0], m[1]
        obj.span = max(obj.span, math.hypot(m[0] - obj.x0, m[1] - obj.y0))
        obj.stamp = stamp
        obj.hits += 1
        hist = obj.history
        if m[4]:
            hist.append((stamp, m[0], m[1]))
        while hist and stamp - hist[0][0] > cfg.acquire_window:
            hist.pop(0)

    def _judge(self, obj, stamp):
        """Does ``obj`` move now (:meth:`_significant_motion` over its history)? Sets its fitted
        velocity (zero when it does not move) and ``moved``; evaluated only where a decision needs
        it (acquisition, the crossing test, demotion), once per scan."""
        if obj.judged != stamp:
            obj.judged = stamp
            hist = obj.history
            velocity = self._significant_motion(hist) if len(hist) >= 3 else None
            obj.moving = velocity is not None
            if velocity is not None:
                obj.moved = True
                obj.vx, obj.vy = velocity
            else:
                obj.vx = obj.vy = 0.0
        return obj.moving

    @staticmethod
    def _merge(meas, group):
        """One measurement from several (mean centre; both edges own only if all are)."""
        if len(group) == 1:
            return meas[group[0]]
        ms = [meas[b] for b in group]
        x = sum(m[0] for m in ms) / len(ms)
        y = sum(m[1] for m in ms) / len(ms)
        seg = ms[0][7][0]
        return (x, y, ms[0][2], ms[0][3], all(m[4] for m in ms), None, ms[0][6],
                (seg, np.concatenate([m[7][1] for m in ms])), True, None)

    def _lose(self, stamp, reason):
        event = self._event(stamp, LeaderState.LOST, reason)
        self._lost_at = (stamp, float(self._x[0]), float(self._x[1]))
        self._x = self._P = None
        self._leader_obj = None
        self._track_id = 0
        return event

    def _acquire(self, stamp, meas, assigned):
        """SEARCHING/LOST: the moving object in the gate seen in ``acquire_scans`` scans becomes the
        leader: within ``reacquire_window`` s of a LOST the one nearest the last leader position
        (if within ``reacquire_radius``), otherwise the one nearest the robot. Returns the
        measurement index or None."""
        cfg = self.config.tracker
        gate = self.config.gate
        best = best_key = None
        lost = self._lost_at
        recent = lost is not None and stamp - lost[0] <= cfg.reacquire_window
        for b, obj in assigned.items():
            m = meas[b]
            if not (obj.hits >= cfg.acquire_scans and gate.min_range <= m[2] <= gate.max_range
                    and abs(m[3]) <= gate.bearing_half_width and self._judge(obj, stamp)):
                continue
            key = (1, m[2])
            if recent:
                d = math.hypot(m[0] - lost[1], m[1] - lost[2])
                if d <= cfg.reacquire_radius:
                    key = (0, d)
            if best_key is None or key < best_key:
                best, best_key = b, key
        if best is None:
            return None
        self._start_track(stamp, assigned[best])
        return best

    def _learnt_centre(self, m):
        """Odom centre of the leader's single-cluster measurement with the extent learnt over the
        track (median of its last uncut views, once there are ``acquire_scans`` of them) instead of
        this scan's, which jumps by a beam spacing whenever an edge crosses a beam: uncut, along the
        ray through the chord's middle; cut on one side, from its own edge (when the learnt extent
        exceeds what is visible). Otherwise (a leader whose typical extent is leg-sized,
        ``group_max_width``: a person; a group of legs; cut on both sides) its own centre."""
        shape = m[9]
        if shape is None or len(self._extents) < self.config.tracker.acquire_scans:
            return m[:2]
        own_first, own_last, extent, near = shape
        typical = sorted(self._extents)[len(self._extents) // 2]
        if typical <= self.config.tracker.group_max_width:
            return m[:2]                                  # a leg-sized leader (a person): no rigid outline
        if own_first != own_last and typical <= extent:
            return m[:2]
        if not (own_first or own_last):
            return m[:2]
        seg, ks = m[7]
        a, b = int(seg.starts[ks[0]]), int(seg.ends[ks[0]]) - 1
        fx, fy, lx, ly = seg.px[a], seg.py[a], seg.px[b], seg.py[b]
        length = math.hypot(lx - fx, ly - fy)
        if length <= 1e-9:
            return m[:2]
        dx, dy = (lx - fx) / length, (ly - fy) / length          # first -> last return
        if own_first and own_last:
            mx, my = 0.5 * (fx + lx), 0.5 * (fy + ly)
        elif own_first:
            mx, my = fx + 0.5 * typical * dx, fy + 0.5 * typical * dy
        else:
            mx, my = lx - 0.5 * typical * dx, ly - 0.5 * typical * dy
        scale = (near + 0.5 * typical) / max(math.hypot(mx, my), 1e-9)
        sx, sy = mx * scale, my * scale
        c, s, tx, ty = self._tf
        return (tx + c * sx - s * sy, ty + s * sx + c * sy)

    def _learn_size(self, m):
        """Record the extent of the leader's outline (width across and length along its heading)."""
        if m[4] and m[9] is not None:
            self._extents.append(m[9][2])
            if len(self._extents) > 50:
                self._extents.pop(0)
        seg, ks = m[7]
        if self._x is None:
            return
        vx, vy = self._x[2], self._x[3]
        speed = math.hypot(vx, vy)
        if speed < 0.05:
            return
        hx, hy = vx / speed, vy / speed
        if len(ks) == 1:
            pts_x = seg.px[seg.starts[ks[0]]:seg.ends[ks[0]]]
            pts_y = seg.py[seg.starts[ks[0]]:seg.ends[ks[0]]]
        else:
            pts_x = np.concatenate([seg.px[seg.starts[k]:seg.ends[k]] for k in ks])
            pts_y = np.concatenate([seg.py[seg.starts[k]:seg.ends[k]] for k in ks])
        # sensor -> odom rotation only (extents are translation-free)
        yaw = self._yaw_sensor
        cy, sy = math.cos(yaw), math.sin(yaw)
        ox, oy = cy * pts_x - sy * pts_y, sy * pts_x + cy * pts_y
        along = ox * hx + oy * hy
        across = -ox * hy + oy * hx
        self._size.append((float(across.max() - across.min()), float(along.max() - along.min())))
        if len(self._size) > 50:
            self._size.pop(0)

    def _size_estimate(self):
        if not self._size:
            return None, None
        q = int(0.9 * (len(self._size) - 1) + 0.5)
        return (sorted(w for w, _ in self._size)[q], sorted(l for _, l in self._size)[q])

    def _update_background(self, points, valid_idx, leader_m, stamp, dt):
        """Learn this scan's returns into the static map, except the leader's own."""
        if leader_m is not None and points.shape[0]:
            keep = np.ones(points.shape[0], bool)
            seg, ks = leader_m[7]
            for first, last in zip(seg.first[ks].tolist(), seg.last[ks].tolist()):
                if first <= last:
                    keep &= (valid_idx < first) | (valid_idx > last)
                else:                                 # wraps around the end of a 360 deg scan
                    keep &= (valid_idx < first) & (valid_idx > last)
            points = points[keep]
        self._background.add(points, stamp, min(dt, self.config.background.max_scan_interval))
        self._prev_points = points
