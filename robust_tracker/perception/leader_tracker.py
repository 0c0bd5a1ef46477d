"""Leader tracking (paper, section 6.1: the leader's relative position "obtained through an
external laser sensor"): among the clusters of :mod:`.segmentation` that are not static
:mod:`.background`, the leader is acquired in a gate ahead of the robot and tracked with a
constant-velocity Kalman filter in the odometry frame through brief occlusions, with the state
machine SEARCHING -> TRACKING -> OCCLUDED -> LOST. All numbers live in
``config/leader_follower.yaml`` (:func:`.config.load_leader_follower_config`). No rclpy.
"""
import enum
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .background import BackgroundMap
from .config import DetectionInputError, LeaderFollowerConfig, check_pose, finite_number, load_leader_follower_config
from .segmentation import Cluster, check_scan, segment_arrays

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
    change that happened at this scan, if any.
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

    @property
    def valid(self):
        """A leader position is available (TRACKING or OCCLUDED)."""
        return self.position is not None


class LeaderTracker:
    """Detects the leader in laser scans and tracks it in the odometry frame.

    ``laser_mount`` = (x [m], y [m], yaw [rad]) is the laser's pose in the robot's base frame; each
    :meth:`update` needs the robot's odometry pose at the scan time, so cluster centroids are
    mapped sensor -> base -> odom and the leader's own motion is separated from the follower's.

    Candidates are clusters of plausible width (``gate.min_width``..``gate.max_width``) that are not
    static background: a decaying occupancy map in the odometry frame (section ``background:``)
    learns the walls and furniture, i.e. cells that held returns for ``background.min_time``;
    returns near the leader estimate never enter it, so a leader that stops is not absorbed.

    Acquisition (SEARCHING or LOST): every candidate inside the gate ahead (``gate.min_range``..
    ``gate.max_range``, ``|bearing| <= gate.bearing_half_width`` in the base frame) is chained
    from scan to scan; the nearest one seen in ``tracker.acquire_scans`` consecutive scans that
    moved consistently (:meth:`_significant_motion`) starts a track (TRACKING) -- the leader is the
    thing ahead that moves. Tracking: a constant-velocity Kalman filter (state x, y, vx, vy;
    white-acceleration process noise of density ``accel_psd``) is predicted to each scan and
    updated with the candidate of smallest Mahalanobis distance, if that is within ``gate_chi2``
    and within ``association_distance + max_speed * time_unseen`` of the prediction (averaged with
    the candidates within ``group_radius`` of it: a person's other leg). With no such candidate
    the track is OCCLUDED: predicted for up to ``occlusion_timeout`` s, then held; it is
    re-acquired (TRACKING again, same track) as soon as an associable candidate reappears, and
    declared LOST after ``lost_timeout`` s unseen (then a new leader is searched for).
    Every state change is returned once as :class:`StateChange` in the estimate's ``event``.
    """

    _MAX_CANDIDATES = 64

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
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def reset(self):
        """Forget the leader and every scan seen (state SEARCHING)."""
        self._state = LeaderState.SEARCHING
        self._track_id = 0
        self._x = None            # [x, y, vx, vy] odom
        self._P = None
        self._last_stamp = None
        self._last_seen = None
        self._n_beams = None
        self._candidates_acq = []  # candidate tracks while SEARCHING/LOST
        self._background = BackgroundMap(self.config.background)
        self.last_event = None

    @property
    def state(self):
        """Current :class:`LeaderState`."""
        return self._state

    @property
    def track_id(self):
        """Id of the current track (0 when there is none); a new track gets a new id."""
        return self._track_id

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

    def _update(self, z):
        cfg = self.config.tracker
        P = self._P
        S = P[:2, :2] + cfg.measurement_std ** 2 * np.eye(2)
        K = P[:, :2] @ np.linalg.inv(S)
        nu = np.asarray(z) - self._x[:2]
        self._x = self._x + K @ nu
        I_KH = np.eye(4)
        I_KH[:, :2] -= K
        self._P = I_KH @ P @ I_KH.T + cfg.measurement_std ** 2 * (K @ K.T)  # Joseph form
        speed = math.hypot(self._x[2], self._x[3])
        if speed > cfg.max_speed:
            self._x[2:] *= cfg.max_speed / speed

    def _start_track(self, stamp, z, velocity=(0.0, 0.0)):
        cfg = self.config.tracker
        self._track_count += 1
        self._track_id = self._track_count
        vx, vy = velocity
        speed = math.hypot(vx, vy)
        if speed > cfg.max_speed:
            vx, vy = vx * cfg.max_speed / speed, vy * cfg.max_speed / speed
        self._x = np.array([z[0], z[1], vx, vy])
        sv = cfg.initial_velocity_std ** 2
        sp = cfg.measurement_std ** 2
        self._P = np.diag([sp, sp, sv, sv])
        self._last_seen = stamp
        self._candidates_acq = []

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
        seg_cfg = self.config.segmentation
        seg = segment_arrays(r, angle_min, angle_increment, range_min, range_max, seg_cfg.jump_distance,
                       seg_cfg.max_gap_beams, seg_cfg.min_points)
        self._n_beams = r.shape[0]
        dt = 0.0 if self._last_stamp is None else stamp - self._last_stamp
        self._last_stamp = stamp
        return self._step(stamp, dt, (ex, ey, eth), seg)

    def _to_odom(self, ego):
        """Planar transform sensor -> odom as (cos, sin, tx, ty)."""
        mx, my, myaw = self.laser_mount
        ex, ey, eth = ego
        c, s = math.cos(eth), math.sin(eth)
        yaw = eth + myaw
        return math.cos(yaw), math.sin(yaw), ex + c * mx - s * my, ey + s * mx + c * my

    def _candidates(self, seg, ego, stamp):
        """Plausible leader clusters: width within the gate's limits and not static background.

        Returns (cluster indices, base-frame range, base-frame bearing, odom centres, odom points
        of the whole scan). Centroids are pushed ``center_offset`` along the ray, from the visible
        surface towards the object's centre.
        """
        gate = self.config.gate
        cfg = self.config.tracker
        c, s, tx, ty = self._to_odom(ego)
        points = np.stack([tx + c * seg.px - s * seg.py, ty + s * seg.px + c * seg.py], axis=1)
        ok = (seg.width >= gate.min_width) & (seg.width <= gate.max_width)
        if len(seg) and points.shape[0]:
            static = self._background.is_static(points, stamp).astype(float)
            cum = np.concatenate(([0.0], np.cumsum(static)))
            fraction = (cum[seg.ends] - cum[seg.starts]) / seg.count
            ok &= fraction < self.config.background.cluster_fraction
        k = np.flatnonzero(ok)
        if k.shape[0] == 0:
            return k, np.zeros(0), np.zeros(0), np.zeros((0, 2)), points
        sx, sy = seg.x[k], seg.y[k]
        rs = np.hypot(sx, sy)
        scale = (rs + cfg.center_offset) / np.maximum(rs, 1e-9)
        sx, sy = sx * scale, sy * scale
        odom = np.stack([tx + c * sx - s * sy, ty + s * sx + c * sy], axis=1)
        ex, ey, eth = ego
        dx, dy = odom[:, 0] - ex, odom[:, 1] - ey
        ce, se = math.cos(eth), math.sin(eth)
        bx, by = ce * dx + se * dy, -se * dx + ce * dy
        return k, np.hypot(bx, by), np.arctan2(by, bx), odom, points

    def _update_background(self, points, stamp, dt):
        """Add this scan's returns to the static map, except those around the leader estimate."""
        cfg = self.config.background
        if self._x is not None and points.shape[0]:
            far = np.hypot(points[:, 0] - self._x[0], points[:, 1] - self._x[1]) > cfg.leader_radius
            points = points[far]
        self._background.add(points, stamp, min(dt, cfg.max_scan_interval))

    def _event(self, stamp, new, reason):
        event = StateChange(stamp, self._state, new, self._track_id, reason)
        self._state = new
        self.last_event = event
        return event

    def _acquire(self, stamp, k, br, bb, odom):
        """SEARCHING/LOST: chain every plausible cluster in the gate from scan to scan into a
        candidate track (nearest neighbour, at most ``max_speed * dt + 3 measurement_std`` away,
        detected in every scan). The nearest candidate detected in ``acquire_scans`` consecutive
        scans that moved at least ``acquire_min_displacement`` within the last ``acquire_window``
        seconds, consistently (:meth:`_significant_motion`), becomes the leader: a static chair leg
        or wall fragment never does.
        Returns the chosen cluster or None."""
        cfg = self.config.tracker
        gate = self.config.gate
        inside = np.flatnonzero((br >= gate.min_range) & (br <= gate.max_range)
                                & (np.abs(bb) <= gate.bearing_half_width))
        free = set(int(i) for i in inside)
        survivors = []
        old = self._candidates_acq
        if old and inside.shape[0]:
            last = np.array([c['history'][-1] for c in old])                     # (m, 3)
            d = np.hypot(odom[inside, 0][None, :] - last[:, 1:2], odom[inside, 1][None, :] - last[:, 2:3])
            limit = cfg.max_speed * (stamp - last[:, 0:1]) + 3.0 * cfg.measurement_std
            pairs = np.argwhere(d <= limit)
            taken = set()
            for a, b in pairs[np.argsort(d[pairs[:, 0], pairs[:, 1]], kind='stable')]:
                i = int(inside[b])
                if a in taken or i not in free:
                    continue                    # greedy nearest-neighbour assignment by distance
                taken.add(a)
                free.discard(i)
                cand = old[a]
                cand['history'].append((stamp, float(odom[i, 0]), float(odom[i, 1])))
                cand['hits'] += 1
                cand['index'] = i
                survivors.append(cand)          # candidates missing from this scan are dropped
        for i in free:
            survivors.append({'history': [(stamp, float(odom[i, 0]), float(odom[i, 1]))], 'hits': 1, 'index': i})
        best = None
        for cand in survivors:
            hist = cand['history']
            while stamp - hist[0][0] > cfg.acquire_window:
                hist.pop(0)
            if cand['hits'] < cfg.acquire_scans or len(hist) < 3:
                continue
            velocity = self._significant_motion(hist)
            if velocity is not None and (best is None or br[cand['index']] < br[best['index']]):
                best, best_velocity = cand, velocity
        self._candidates_acq = survivors[:self._MAX_CANDIDATES]
        if best is None:
            return None
        i = best['index']
        self._start_track(stamp, odom[i], best_velocity)
        return i

    def _significant_motion(self, hist):
        """Least-squares velocity of a candidate's positions if it really moves, else None.

        The candidate moves when the fitted displacement over its history is at least
        ``acquire_min_displacement`` and the fitted speed is at least ``acquire_motion_z``
        standard errors above zero (residual scatter pooled over x and y): centroid jitter of a
        sparse static object, however large, has no consistent direction.
        """
        cfg = self.config.tracker
        h = np.asarray(hist)
        t = h[:, 0] - h[:, 0].mean()
        stt = float(t @ t)
        if stt <= 0.0:
            return None
        xy = h[:, 1:] - h[:, 1:].mean(axis=0)
        v = (t @ xy) / stt                                   # (vx, vy)
        residual = xy - np.outer(t, v)
        dof = 2 * h.shape[0] - 4
        sigma = math.sqrt(float((residual * residual).sum()) / dof) if dof > 0 else 0.0
        speed = math.hypot(v[0], v[1])
        span = h[-1, 0] - h[0, 0]
        if speed * span < cfg.acquire_min_displacement:
            return None
        if speed < cfg.acquire_motion_z * sigma / math.sqrt(stt):
            return None
        return (float(v[0]), float(v[1]))

    def _step(self, stamp, dt, ego, seg):
        cfg = self.config.tracker
        gate = self.config.gate
        k, br, bb, odom, points = self._candidates(seg, ego, stamp)
        event = None
        chosen = None

        if self._state in (LeaderState.TRACKING, LeaderState.OCCLUDED):
            self._predict(stamp, dt)
            unseen = stamp - self._last_seen
            near = (br >= gate.min_range) & (br <= cfg.track_max_range)
            if np.any(near):
                nu = odom - self._x[:2]
                S = self._P[:2, :2] + cfg.measurement_std ** 2 * np.eye(2)
                Si = np.linalg.inv(S)
                d2 = np.einsum('ni,ij,nj->n', nu, Si, nu)
                dist = np.hypot(nu[:, 0], nu[:, 1])
                ok = near & (d2 <= cfg.gate_chi2) & (dist <= cfg.association_distance + cfg.max_speed * unseen)
                if np.any(ok):
                    j = int(np.flatnonzero(ok)[np.argmin(d2[ok])])
                    chosen = j
            if chosen is not None:
                # the leader may show as several clusters (a person's two legs): average the
                # plausible clusters within group_radius of the associated one
                part = near & (np.hypot(odom[:, 0] - odom[chosen, 0], odom[:, 1] - odom[chosen, 1])
                               <= cfg.group_radius)
                self._update(odom[part].mean(axis=0))
                if self._state == LeaderState.OCCLUDED:
                    event = self._event(stamp, LeaderState.TRACKING,
                                        're-acquired after %.2f s unseen' % unseen)
                self._last_seen = stamp
            elif self._state == LeaderState.TRACKING:
                event = self._event(stamp, LeaderState.OCCLUDED, 'no cluster within the association gate')
            elif unseen > cfg.lost_timeout:
                event = self._event(stamp, LeaderState.LOST,
                                    'unseen for %.2f s > lost_timeout %.2f s' % (unseen, cfg.lost_timeout))
                self._x = self._P = None
                self._track_id = 0
        else:
            chosen = self._acquire(stamp, k, br, bb, odom)
            if chosen is not None:
                event = self._event(stamp, LeaderState.TRACKING, 'acquired a moving cluster at %.2f m, %.0f deg'
                                    % (br[chosen], math.degrees(bb[chosen])))

        self._update_background(points, stamp, dt)
        if self._state in (LeaderState.TRACKING, LeaderState.OCCLUDED):
            x = self._x
            ex, ey, eth = ego
            dx, dy = x[0] - ex, x[1] - ey
            c, s = math.cos(eth), math.sin(eth)
            return LeaderEstimate(
                stamp=stamp, state=self._state, track_id=self._track_id,
                position=(float(x[0]), float(x[1])), velocity=(float(x[2]), float(x[3])),
                covariance=self._P[:2, :2].copy(), range=math.hypot(dx, dy),
                bearing=math.atan2(-s * dx + c * dy, c * dx + s * dy),
                detected=chosen is not None,
                coasting=stamp - self._last_seen >= cfg.occlusion_timeout,
                cluster=None if chosen is None else seg.cluster(int(k[chosen])), event=event)
        return LeaderEstimate(stamp=stamp, state=self._state, track_id=0, event=event)
