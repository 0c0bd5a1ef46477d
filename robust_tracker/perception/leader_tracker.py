"""Leader tracking (paper, section 6.1: the leader's relative position "obtained through an
external laser sensor"): the returns that are not static :mod:`.background` are clustered
(:mod:`.segmentation`), every moving object is tracked, and the leader, acquired among them in a
gate ahead of the robot, is followed with a constant-velocity Kalman filter in the odometry frame
through brief occlusions, with the state machine SEARCHING -> TRACKING -> OCCLUDED -> LOST. All numbers live in
``config/leader_follower.yaml`` (:func:`.config.load_leader_follower_config`). No rclpy.
"""
import enum
import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .background import BackgroundMap
from .follow_reference import speed_slope
from .free_space import ScanMemory, free_ranges
from .config import (DetectionInputError, LeaderFollowerConfig, check_pose, finite_number,
                     load_leader_follower_config)
from .leader_shape import LeaderShape, LeaderView, view_points
from .segmentation import Cluster, beam_layout, check_scan, segment_points

_TWO_PI = 2.0 * math.pi
#: an end of an object that moves along its fitted motion at less than this share of its centroid's
#: rate stays put (:meth:`LeaderTracker._an_end_stays_put`): halfway between the fixed end of a
#: surface coming into view (0) and an end of a rigid mover (1); a geometric fact, not a tuning
END_STAYS_SHARE = 0.5
#: the stamp error a scan may carry, in scan periods (:meth:`LeaderTracker._stamp_error_explains`):
#: its beams lie within a sweep after the stamp (the ROS convention: the first beam's time) or
#: before it (a driver that stamps the sweep once read), and reading it takes up to one more
STAMP_ERROR_SWEEPS = 2.0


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
    change that happened at this scan, if any; ``width``/``length``: size of the leader's outline
    across/along its heading [m] learnt over the track (:meth:`.leader_shape.LeaderShape.size`:
    the median extent of the uncut views that show it; the length equals the width until a side
    has been seen; ``None`` before an uncut view); ``identity``: why the object under the track
    changed at this scan (a possible identity switch, for a log line), if it did.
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
    identity: Optional[str] = None

    @property
    def valid(self):
        """A leader position is available (TRACKING or OCCLUDED)."""
        return self.position is not None


class _Object:
    """One thing seen in the scans that is not background: the leader, a passer-by, or clutter
    not learnt yet. ``history``: (t, x, y) of the scans in which both of its ends were its own
    edges (see :meth:`LeaderTracker._measurements`), the last ``acquire_window`` seconds."""

    __slots__ = ('x', 'y', 'vx', 'vy', 'stamp', 'first_seen', 'hits', 'history', 'moving', 'moved',
                 'leader_part', 'apart', 'judged', 'x0', 'y0', 'span', 'views', 'on_static', 'stays',
                 'ends')

    def __init__(self, stamp, x, y):
        self.x, self.y, self.vx, self.vy = x, y, 0.0, 0.0
        self.x0, self.y0, self.span = x, y, 0.0    # first position, farthest distance from it
        self.stamp = self.first_seen = stamp
        self.hits = 0
        self.history = []
        self.ends = []           # (t, first end, last end) of its returns, with the history
        self.views = []          # (t, (segments, cluster indices)) of the scans it was measured in, acquire_window
        self.moving = False      # significant motion over the current window (see LeaderTracker._judge)
        self.moved = False       # ... whenever it was judged during its life
        self.judged = -math.inf  # stamp of the last judgement
        self.leader_part = -math.inf   # last time its measurement was (part of) the leader's
        self.apart = -math.inf         # last time it was seen as another body than the detected leader
        self.on_static = -math.inf     # last time its measurement lay on static structure (_on_static)
        self.stays = -math.inf         # last time free space said it stays put (_free_space_motion)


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
       a square (a robot seen from behind or across a corner) whose visible extent is ``e``. A
       cluster end is the object's own edge when the
       neighbouring beam sees nothing, or something at least ``segmentation.edge_margin`` farther
       that does not continue the cluster's surface (within ``segmentation.continuation_tolerance``
       of its last step's extension: a wall broken up at grazing incidence); a nearer neighbour (an
       occluder), the end of the field of view or a return near ``range_max`` cut it. The leader's
       filter does not take these centres as they are: :class:`.leader_shape.LeaderShape` learns the
       leader's outline over its track (a rectangle aligned with its heading, width and length from
       the views that show them; or a person's two legs) and places the centre from the faces a
       view shows (a robot seen from behind: its back face plus half its learnt length; a person
       with one leg hidden behind the other: half the leg separation behind the visible one), so
       one default serves a person, a Pioneer and a small robot; the measurement noise is
       ``measurement_std`` along the directions the view determines and ``cut_std_factor`` times
       that along those it does not (an outline cut by an occluder or the field of view).
    3. **All movers tracked.** Every measurement is associated (greedy nearest neighbour, at most
       ``max_speed * time unseen + 3 measurement_std`` from the object's constant-velocity
       prediction) with an object, new ones are created (not for a leg-sized measurement within
       ``group_radius`` of an established object's: a person's other leg), objects unseen for
       ``tracker.object_timeout`` are forgotten. Motion is judged (:meth:`_judge`, where a decision
       needs it) by a least-squares fit over ``acquire_window`` of the positions of the scans in
       which both ends of the measurement were the object's own edges (:meth:`_significant_motion`)
       *and* by free space (:meth:`_free_space_motion`, :mod:`.free_space`): its returns lie where
       earlier beams saw through, or its earlier returns are seen through now. A wall fragment whose
       visible piece slides with the robot's view, or a box face coming into view, moves its
       fitted centre but is never seen through; a fit too slow to leave its place within the scans
       remembered (``2 * background.clear_margin`` in ``acquire_window``) could never be confirmed
       so and is no motion (a box's face drifting as the robot drives round it); where the beams
       saw too little (open space, dropouts), the fit decides, unless one of the object's ends
       stays put while its centre moves (:meth:`_an_end_stays_put`: a surface coming into view).
    4. **The leader.** SEARCHING or LOST: the object in the gate ahead (``gate.min_range``..
       ``gate.max_range``, ``|bearing| <= gate.bearing_half_width`` in the base frame), seen in at
       least ``acquire_scans`` scans, that moves now, becomes the leader (TRACKING); within
       ``reacquire_window`` s of a LOST the mover nearest to the last leader position (within
       ``reacquire_radius``) is preferred, otherwise the nearest to the robot. TRACKING: a
       constant-velocity Kalman filter (state x, y, vx, vy; white-acceleration density
       ``accel_psd``) takes the measurement of smallest Mahalanobis distance inside its gate
       (``gate_chi2`` and ``association_distance + max_speed * time unseen``) with the leg-sized
       ones within ``group_radius`` of it. A measurement that another established mover explains
       better (one moving more than ``velocity_gate`` off the leader filter's velocity, or one that
       was seen as another body: ``distinct_distance`` from the leader, or beside a person a
       cluster wider than a leg beyond ``group_radius``; a person crossing between the robots,
       :meth:`_associate_leader`) is never the leader's, nor one on static structure
       (:meth:`_on_static`: most of its returns were hit earlier by returns not the leader's and
       never seen through since). While another distinct mover overlaps the leader (their returns
       merged, :meth:`_merged`; it is remembered and predicted through the merge), the leader is
       predicted on at its velocity; beside it, the measurement places the leader without steering
       its velocity, and a person leader takes the legs whose centre it predicts best. A rigid
       leader (its learnt widths agree, it is not a group of legs) takes single clusters only, a
       group's members one by one, and only outlines compatible with its rectangle
       (:meth:`.leader_shape.LeaderShape.compatible`:
       not a passer-by's leg in front of it, nor a leg merged into its cluster), so the track holds
       by prediction while the leader is hidden and is re-found after the crossing or a short
       occlusion. Unseen:
       OCCLUDED, predicted for up to ``occlusion_timeout`` s, then held; LOST after
       ``lost_timeout`` s unseen.
    5. **Demotion.** The object under the track (the one the leader's measurement belongs to by
       the association of step 3, :meth:`_follow_owner`) is followed; each change to another object
       is reported as a possible identity switch (the estimate's ``identity``). A track whose object
       has stayed within ``association_distance`` of where it was first seen and has never been seen
       moving for ``static_demote_time`` s, or that moved onto such an object and sat on it for
       ``switch_demote_time`` s (a single-body leader: a person's legs are objects of their own that
       take turns standing still), sits on static structure: LOST, and that object's returns are
       learnt from then on. This is how a leader that stops and waits is told apart: the object its
       measurement belongs to is the one that was seen moving into that place (acquisition needs
       motion; a new object found where the old one was forgotten continues it), so it keeps its
       track however long it waits, and its own returns never enter the map.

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
        self._trig = self._turned = None
        self._ext = None          # scratch: the ranges wrapped by one beam (free_space.free_ranges)
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def reset(self):
        """Forget the leader, every object and every scan seen (state SEARCHING)."""
        self._state = LeaderState.SEARCHING
        self._track_id = 0
        self._x = None            # [x, y, vx, vy] odom
        self._P = None
        self._last_stamp = self._previous_stamp = None
        self._last_seen = None
        self._last_alive = None   # ... or seen merged with another mover (_contested)
        self._parted = False      # the last scan was such a merge
        self._merged_since = -math.inf  # ... since when
        self._beside = False      # another mover beside the leader in this scan (_merged)
        self._partners = {}       # id -> the established movers that came within reach of the leader (_merged)
        self._n_beams = None
        self._geometry = (None, None)   # (scan geometry arguments, validated) of the last scan
        self._objects = []
        self._lost_at = None      # (stamp, x, y) of the last LOST
        self._shape = None        # the leader's outline (LeaderShape)
        self._background = BackgroundMap(self.config.background)
        self._memory = ScanMemory(self.config.tracker.acquire_window, self.config.free_space.hit_tolerance)
        self._scan_now = None     # this scan as ScanMemory remembers scans
        self._tf = None           # sensor -> odom of the last scan (cos, sin, tx, ty)
        self._previous_sensor = None   # odom position of the previous scan's sensor (complex)
        self._laser_path = ([], [])    # stamps, (odom position (complex), unwrapped heading) of the laser
        self._prev_points, self._prev_stamp = None, -math.inf   # the last scan's learnt returns
        self._centred = False
        self._leader_obj = None   # the leader's _Object
        self._owner = None        # the object (among all objects) the leader's measurement belongs to
        self._switched = -math.inf  # when the track last moved onto another object than its own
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
        covariance keeps growing (white-acceleration process noise of density ``accel_psd``).
        State and covariance are plain floats (4 and 4 x 4): a 4-state filter costs less so."""
        cfg = self.config.tracker
        coasted = max(0.0, stamp - dt - self._last_alive)         # already predicted before this scan
        move = min(dt, max(0.0, cfg.occlusion_timeout - coasted))
        x = self._x
        if move > 0.0:
            self._coast_velocity = (x[2], x[3])
        x[0] += move * x[2]
        x[1] += move * x[3]
        (p00, p01, p02, p03), (p10, p11, p12, p13), (p20, p21, p22, p23), (p30, p31, p32, p33) = self._P
        # F P: rows 0, 1 += move * rows 2, 3
        p00, p01, p02, p03 = p00 + move * p20, p01 + move * p21, p02 + move * p22, p03 + move * p23
        p10, p11, p12, p13 = p10 + move * p30, p11 + move * p31, p12 + move * p32, p13 + move * p33
        q = cfg.accel_psd
        q11, q12, q22 = q * dt ** 3 / 3.0, q * dt ** 2 / 2.0, q * dt
        # (F P) F^T: columns 0, 1 += move * columns 2, 3; then the process noise
        self._P = [[p00 + move * p02 + q11, p01 + move * p03, p02 + q12, p03],
                   [p10 + move * p12, p11 + move * p13 + q11, p12, p13 + q12],
                   [p20 + move * p22 + q12, p21 + move * p23, p22 + q22, p23],
                   [p30 + move * p32, p31 + move * p33 + q12, p32, p33 + q22]]
        if move < dt:
            x[2] = x[3] = 0.0

    def _update(self, z, std=None, noise=None, hold_velocity=False):
        """Kalman update with the position measurement ``z`` (odom) of isotropic ``std`` (default
        ``measurement_std``) or of covariance ``noise`` = (r_xx, r_xy, r_yy) [m^2]; with
        ``hold_velocity`` the velocity is kept as it was (another mover beside the leader)."""
        cfg = self.config.tracker
        if noise is None:
            v = (cfg.measurement_std if std is None else std) ** 2
            noise = (v, 0.0, v)
        P = self._P
        x = self._x
        velocity = x[2], x[3]
        s00, s01, s11 = P[0][0] + noise[0], P[0][1] + noise[1], P[1][1] + noise[2]
        det = s00 * s11 - s01 * s01
        i00, i01, i11 = s11 / det, -s01 / det, s00 / det
        nu0, nu1 = z[0] - x[0], z[1] - x[1]
        (a0, a1, a2, a3), (b0, b1, b2, b3) = P[0], P[1]   # H P: the first two rows
        for i, (r0, r1, r2, r3) in enumerate(P):
            k0 = r0 * i00 + r1 * i01                       # the gain's row i
            k1 = r0 * i01 + r1 * i11
            x[i] += k0 * nu0 + k1 * nu1
            P[i] = [r0 - (k0 * a0 + k1 * b0), r1 - (k0 * a1 + k1 * b1), r2 - (k0 * a2 + k1 * b2),
                    r3 - (k0 * a3 + k1 * b3)]
        if hold_velocity:
            x[2], x[3] = velocity
        speed = math.hypot(x[2], x[3])
        if speed > cfg.max_speed:
            x[2] *= cfg.max_speed / speed
            x[3] *= cfg.max_speed / speed

    def _start_track(self, stamp, obj):
        cfg = self.config.tracker
        self._track_count += 1
        self._track_id = self._track_count
        vx, vy = obj.vx, obj.vy
        speed = math.hypot(vx, vy)
        if speed > cfg.max_speed:
            vx, vy = vx * cfg.max_speed / speed, vy * cfg.max_speed / speed
        self._x = [obj.x, obj.y, vx, vy]
        self._coast_velocity = (vx, vy)
        sv = cfg.initial_velocity_std ** 2
        sp = cfg.measurement_std ** 2
        self._P = [[sp, 0.0, 0.0, 0.0], [0.0, sp, 0.0, 0.0], [0.0, 0.0, sv, 0.0], [0.0, 0.0, 0.0, sv]]
        self._last_seen = self._last_alive = stamp
        obj.leader_part = stamp
        self._leader_obj = obj
        self._owner = None
        self._partners = {}
        self._shape = LeaderShape(cfg, self.config.shape, self.config.gate.max_width,
                                  heading=math.atan2(vy, vx) if math.hypot(vx, vy) > 0.0 else None,
                                  expected=(self.config.leader_width, self.config.leader_length))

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
        geometry = (angle_min, angle_increment, range_min, range_max, angle_max)
        try:
            same = geometry == self._geometry[0] and len(ranges) == self._n_beams
        except (TypeError, ValueError):         # not numbers (or arrays): check_scan says what is wrong
            same = False
        if same:
            # the scan geometry validated for the previous scan: only the ranges need checking
            try:
                r = np.asarray(ranges, dtype=float)
            except (TypeError, ValueError):
                raise DetectionInputError('ranges must be a sequence of numbers') from None
            if r.ndim != 1:
                raise DetectionInputError('ranges must be a non-empty 1-D sequence, got shape %s' % (r.shape,))
            angle_min, angle_increment, range_min, range_max = self._geometry[1]
        else:
            r, angle_min, angle_increment, range_min, range_max = check_scan(
                ranges, angle_min, angle_increment, range_min, range_max, angle_max)
        if r is ranges:               # the caller's own array: the scan memory keeps these ranges
            r = r.copy()
        if self._n_beams is not None and r.shape[0] != self._n_beams:
            raise DetectionInputError('ranges has %d beams, previous scans had %d'
                                      % (r.shape[0], self._n_beams))
        if self._last_stamp is not None and stamp < self._last_stamp:
            raise DetectionInputError('stamp %.6f s is earlier than the previous scan (%.6f s)'
                                      % (stamp, self._last_stamp))
        if not same:       # remembered once the whole scan is accepted (its beam count included)
            self._geometry = (geometry, (angle_min, angle_increment, range_min, range_max))
        self._n_beams = r.shape[0]
        dt = 0.0 if self._last_stamp is None else stamp - self._last_stamp
        self._previous_stamp = self._last_stamp
        self._last_stamp = stamp
        return self._step(stamp, dt, (ex, ey, eth), r, angle_min, angle_increment, range_min, range_max)

    def _to_odom(self, ego):
        """Planar transform sensor -> odom as (cos, sin, tx, ty)."""
        mx, my, myaw = self.laser_mount
        ex, ey, eth = ego
        c, s = math.cos(eth), math.sin(eth)
        yaw = eth + myaw
        return math.cos(yaw), math.sin(yaw), ex + c * mx - s * my, ey + s * mx + c * my

    def _beams(self, n_beams, angle_min, angle_increment, c, s):
        """Cached beam table of the scan geometry: ``(n, full_circle, directions)`` of the beams used
        (:func:`.segmentation.beam_layout`), their directions ``cos + i sin`` turned by the sensor's
        heading ``(c, s)`` (cosine, sine) in the odom frame; the turned table is kept for the last
        heading (a sensor that stands still reuses it; the signs tell -0.0 from 0.0)."""
        key = (n_beams, angle_min, angle_increment)
        if self._trig is None or self._trig[0] != key:
            n, full = beam_layout(n_beams, angle_increment)
            ang = angle_min + np.arange(n) * angle_increment
            self._trig = (key, n, full, np.cos(ang) + 1j * np.sin(ang))
            self._turned = None
        heading = (c, s, math.copysign(1.0, c), math.copysign(1.0, s))
        if self._turned is None or self._turned[0] != heading:
            self._turned = (heading, self._trig[3] * complex(c, s))
        return self._trig[1], self._trig[2], self._turned[1]

    def _measurements(self, r, angle_min, angle_increment, range_min, range_max, ego, stamp):
        """Foreground measurements of one scan.

        Returns ``(meas, points, valid_idx)``: ``meas`` a list of tuples (x, y odom centre, base
        range, base bearing, both edges own, odom centres of its clusters, first cluster index,
        (segments, cluster indices as a list), leg-sized, (own first end, own last end, visible
        extent, nearest range, both edges proven by a return beyond them rather than a dropout) of
        a single cluster or None, a group's members as single-cluster tuples or None); ``points``
        the odom points of every valid return (complex x + i y) and their map cells, ``valid_idx``
        their beam indices.
        """
        seg_cfg = self.config.segmentation
        c, s, tx, ty = self._to_odom(ego)
        self._tf = (c, s, tx, ty)
        n, full, unit_odom = self._beams(r.shape[0], angle_min, angle_increment, c, s)   # odom directions
        if r.shape[0] != n:
            r = r[:n]
        valid = (r >= range_min) & (r <= range_max)                 # NaN compares False
        idx = valid.nonzero()[0]
        rv = r[idx]
        # points as complex numbers x + i y in the odom frame
        zo = unit_odom[idx]
        zo *= rv
        zo += complex(tx, ty)
        background = self._background
        if not self._centred:                                 # first scan: the map's seams far from it
            background.centre_on(ego[0], ego[1])
            self._centred = True
        cells = background.point_cells(zo, (tx, ty), range_max)
        points = (zo, cells)
        ext = self._ext
        if ext is None or ext.shape[0] != n + 2:
            ext = self._ext = np.empty(n + 2)
        free = free_ranges(r, self.config.background.clear_margin, range_min, range_max, ext, valid)
        self._scan_now = (stamp, self._tf, r, free, angle_min, angle_increment, full, None)
        self._clear_seen_through(stamp)
        fg = background.foreground(cells, stamp)
        # clustered in the odom frame (distances do not depend on the frame): the clusters' points
        # are then the odom points every later stage needs
        seg = segment_points(idx[fg], rv[fg], zo[fg], n, full, seg_cfg.jump_distance,
                             seg_cfg.max_gap_beams, seg_cfg.min_points)
        meas = []
        if not len(seg):
            return meas, points, idx
        gate = self.config.gate
        min_width, max_width = gate.min_width, gate.max_width
        tcfg = self.config.tracker
        margin = seg_cfg.edge_margin
        tol = seg_cfg.continuation_tolerance
        far_limit = range_max - margin
        ex, ey, eth = ego
        ce, se = math.cos(eth), math.sin(eth)
        radius2 = tcfg.group_radius ** 2
        small_width = tcfg.group_max_width
        inf = math.inf
        rget, zget, uget = r.item, seg.z.item, unit_odom.item
        t = complex(tx, ty)
        klist = [k for k, w in enumerate(seg.width) if min_width <= w <= max_width]
        nk = len(klist)
        if nk == 0:
            return meas, points, idx
        nears = self._near_range(seg, klist)

        def continues(e, inner, nb, rn):
            """Does the return ``rn`` of beam ``nb``, beside the cluster end at return ``e`` (``inner``:
            the next return inside the cluster), continue the cluster's last step within
            ``continuation_tolerance`` (the same surface broken up by grazing incidence: a wall)?"""
            p = zget(e)                                   # odom
            step = p - zget(inner)
            # the neighbour's return relative to p, times conj(step): along it (real), across (imaginary)
            q = (t + rn * uget(nb) - p) * step.conjugate()
            return q.real > 0.0 and abs(q.imag) <= tol * max(abs(step), 1e-9)

        # the candidates: clusters of plausible width (the cluster lists are short). Per candidate:
        # the odom centre of its outline (its nearest range + extent / 2 along the ray through the
        # chord's middle; the chord between the end returns falls short of the object's extent by
        # 0..2 beam spacings, as the edges lie between beams, one spacing on average); its own
        # ends. A cluster end is the object's own edge unless the neighbouring beam lies outside the
        # field of view, sees something nearer than edge_margin farther (an occluder), the end is
        # near range_max, or the neighbour's return continues the cluster's surface (``continues``).
        cand = []
        starts, ends, firsts, lasts, widths = seg.starts, seg.ends, seg.first, seg.last, seg.width
        for k, near in zip(klist, nears):
            a0, a1, first, last, width = starts[k], ends[k] - 1, firsts[k], lasts[k], widths[k]
            nb = first - 1
            if nb < 0 and not full:
                own_l = False
            else:
                re, rn = rget(first), rget(nb)            # (nb = -1: the last beam of a full circle)
                if not re < far_limit or rn < re + margin:   # NaN / +inf (nothing seen) compare False
                    own_l = False
                else:
                    own_l = not rn < inf or not continues(a0, a0 + 1, nb % n, rn)
            bounded = own_l and rn < inf
            nb = last + 1
            if nb >= n and not full:
                own_r = False
            else:
                nb %= n
                re, rn = rget(last), rget(nb)
                if not re < far_limit or rn < re + margin:
                    own_r = False
                else:
                    own_r = not rn < inf or not continues(a1, a1 - 1, nb, rn)
            bounded = bounded and own_r and rn < inf
            chord = 0.5 * (zget(a0) + zget(a1)) - t       # the chord's middle, from the sensor
            mid = max(abs(chord), 1e-9)
            extent = width + mid * angle_increment
            centre = t + chord * ((near + 0.5 * extent) / mid)
            cand.append((centre.real, centre.imag, own_l, own_r, extent, width <= small_width, bounded))
        # leg-sized candidates within group_radius of a group's first member join it (a person's legs)
        g = 0
        for j in range(1, nk + 1):
            cg = cand[g]
            if j < nk:
                cj_ = cand[j]
                if cj_[5] and cg[5] and (cj_[0] - cg[0]) ** 2 + (cj_[1] - cg[1]) ** 2 <= radius2:
                    continue
            if j - g == 1:
                gx, gy = cg[0], cg[1]
                shape = (cg[2], cg[3], cg[4], nears[g], cg[6])
                legs = ((gx, gy),)
                subs = None
            else:
                legs = tuple((cand[q][0], cand[q][1]) for q in range(g, j))
                gx = sum(leg[0] for leg in legs) / (j - g)
                gy = sum(leg[1] for leg in legs) / (j - g)
                shape = None
                subs = []                 # each member alone: a rigid leader is never a group
                for q in range(g, j):
                    cq = cand[q]
                    qdx, qdy = cq[0] - ex, cq[1] - ey
                    subs.append((cq[0], cq[1], math.hypot(qdx, qdy),
                                 math.atan2(-se * qdx + ce * qdy, ce * qdx + se * qdy), cq[2] and cq[3],
                                 ((cq[0], cq[1]),), klist[q], (seg, klist[q:q + 1]), cq[5],
                                 (cq[2], cq[3], cq[4], nears[q], cq[6]), None))
            gdx, gdy = gx - ex, gy - ey
            meas.append((gx, gy, math.hypot(gdx, gdy), math.atan2(-se * gdx + ce * gdy, ce * gdx + se * gdy),
                         cg[2] and cand[j - 1][3], legs, klist[g], (seg, klist[g:j]), cg[5], shape, subs))
            g = j
        return meas, points, idx

    @staticmethod
    def _near_range(seg, ks):
        """Nearest range of the clusters ``ks`` (a list) of ``seg``, of the 3-return running mean
        where a cluster has >= 3 returns: the minimum of raw noisy returns lies about 2 noise std
        short of the surface. (The minimum of the window sums times 1/3 is the minimum of the means:
        rounding is monotonic.)"""
        rr = seg.rv
        starts, ends = seg.starts, seg.ends
        if rr.shape[0] < 3:
            return [min(rr[starts[k]:ends[k]].tolist()) for k in ks]
        sums = rr[:-2] + rr[1:-1]                # window sums of 3 returns
        sums += rr[2:]
        sums = sums.tolist()
        third = 1.0 / 3.0
        rget = rr.item
        near = []
        for k in ks:
            a, e = starts[k], ends[k]
            if e - a >= 3:
                near.append(min(sums[a:e - 2]) * third)
            else:                                # 2 returns (min_points >= 2) or 1
                near.append(min(rget(a), rget(e - 1)))
        return near

    def _clear_seen_through(self, stamp):
        """Forget the map evidence that this scan sees through: the beam towards a point and both
        its neighbours reach ``background.clear_margin`` farther (:func:`.free_space.free_ranges`),
        so the object there has left. The points: the previous scan's learnt returns (a person who
        stood still and walks away), and the last return of each static cell not hit since, within
        ``background.clear_window`` (a robot that waited at the start and drove off slowly: its
        evidence would otherwise hide whatever passes there later, the next robot of a convoy)."""
        background = self._background
        prev = self._prev_points
        n_prev = 0 if prev is None else prev[0].shape[0]
        stale, z_stale = background.stale_static(stamp, self._prev_stamp,
                                                 stamp - self.config.background.clear_window)
        if n_prev + stale.shape[0] == 0:
            return
        if n_prev == 0:
            z = z_stale
        elif stale.shape[0] == 0:
            z = prev[0]
        else:
            z = np.concatenate([prev[0], z_stale])
        seen = ScanMemory.seen_through(self._scan_now, z)
        if n_prev:
            background.clear_static(prev[1], seen[:n_prev], stamp)     # what masks
        if stale.shape[0]:
            background.clear_flat(stale[seen[n_prev:]])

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
        ts, xs, ys = zip(*hist)
        mt, mx, my = sum(ts) / n, sum(xs) / n, sum(ys) / n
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
        if not objects or not meas:
            return {}
        cfg = self.config.tracker
        nm = len(meas)
        reach = 3.0 * cfg.measurement_std
        max_speed = cfg.max_speed
        pairs = []                                # (distance^2, object index * nm + measurement index)
        if len(objects) * nm <= 16:               # a few pairs: each tested
            for a, o in enumerate(objects):
                age = stamp - o.stamp
                px, py = o.x + o.vx * age, o.y + o.vy * age
                limit = max_speed * age + reach
                limit2 = limit * limit
                for b, m in enumerate(meas):
                    d2 = (m[0] - px) ** 2 + (m[1] - py) ** 2
                    if d2 <= limit2:
                        pairs.append((d2, a * nm + b))
        else:
            # the measurements in order of x: only those in a window a little wider than an object's
            # gate are tested (as dx * dx + dy * dy <= limit * limit)
            by_x = sorted([(m[0], m[1], b) for b, m in enumerate(meas)])
            xs = [m[0] for m in by_x]
            for a, o in enumerate(objects):
                age = stamp - o.stamp
                limit = max_speed * age + reach
                window = 1.001 * limit + 1e-9
                px = o.x + o.vx * age
                lo = bisect_left(xs, px - window)
                hi = bisect_right(xs, px + window, lo)
                if lo == hi:
                    continue
                py = o.y + o.vy * age
                limit2 = limit * limit
                base = a * nm
                for mx, my, b in by_x[lo:hi]:
                    dx, dy = mx - px, my - py
                    d2 = dx * dx + dy * dy
                    if d2 <= limit2:
                        pairs.append((d2, base + b))
        pairs.sort()                              # by distance, then index
        assigned, taken = {}, set()
        most = min(len(objects), nm)
        jump2 = self.config.background.clear_margin ** 2
        for d2, p in pairs:
            a, b = divmod(p, nm)
            if a in taken or b in assigned:
                continue
            if d2 > jump2 and self._uncovered(objects[a], meas[b], stamp):
                continue
            taken.add(a)
            assigned[b] = objects[a]
            if len(taken) == most:                # every object or every measurement has its pair
                break
        return assigned

    def _uncovered(self, obj, m, stamp):
        """Is measurement ``m`` what ``obj`` hid in the previous scan rather than ``obj`` itself? At
        least ``free_space.min_share`` of its returns (and ``segmentation.min_points``) lie, seen
        from the previous scan's sensor, behind ``obj``'s returns of that scan by more than
        ``background.clear_margin`` plus how far ``tracker.max_speed`` carries anything in between
        (a walking person's swinging leg moves faster than that, but not so far). A surface can
        only appear behind an object's own returns when the object has left them, and then the
        object is elsewhere: a leader that vanishes in front of a box it hid would otherwise hand
        the box its object, seen moving, and the track would sit on the box as on a leader that
        stopped."""
        views = obj.views
        previous, sensor = self._previous_stamp, self._previous_sensor
        if not views or views[-1][0] != previous:
            return False
        centre = complex(obj.x, obj.y) - sensor
        reach = abs(centre)
        margin = self.config.background.clear_margin
        away = self.config.tracker.max_speed * (stamp - previous)
        if abs(complex(m[0], m[1]) - sensor) <= reach + margin + away:
            return False                  # not farther than the object was: not behind it
        zb = view_points(*m[7])[1]
        need = self.config.segmentation.min_points
        if zb.shape[0] < need:
            return False
        zo = view_points(*views[-1][1])[1] - sensor
        turn = centre.conjugate() / max(reach, 1e-9)     # obj's direction -> angle 0
        wo = zo * turn
        ao = np.angle(wo)
        order = np.argsort(ao)
        ao, ro = ao[order], np.abs(wo)[order]
        wb = (zb - sensor) * turn
        ab = np.angle(wb)
        behind = (ab >= ao[0]) & (ab <= ao[-1])
        if np.count_nonzero(behind) < need:
            return False
        behind &= np.abs(wb) > np.interp(ab, ao, ro) + margin + away
        return np.count_nonzero(behind) >= max(need, self.config.free_space.min_share * zb.shape[0])

    def _associate_leader(self, stamp, meas, assigned):
        """The leader's measurements of this scan (indices), or [].

        Among the measurements in the filter's gate (:meth:`_leader_gate`), those that another
        object predicts better than the leader's filter, when that object is an established mover
        that has not been part of the leader within ``acquire_window`` but was seen as another body
        (at least ``distinct_distance`` from it: a person crossing between the robots, a person's
        other leg is never that far; beside a person leader, a cluster wider than a leg beyond
        ``group_radius``: a robot driving beside it) or moves faster than ``velocity_gate`` off it,
        are left to it; the one of smallest Mahalanobis distance is the leader, together with the
        measurements within ``group_radius`` of it (a person's other leg), whose centres are
        averaged. While another
        mover is beside the leader (:meth:`_merged`), a person leader takes instead the candidate,
        or the two within ``group_radius``, whose centre its filter predicts best: the crosser's leg
        next to the leader's, or the leader's leg merged into one cluster with the crosser's, would
        pull the centre towards the crosser.
        """
        cfg = self.config.tracker
        if not meas:
            return [], None
        gated = self._leader_gate(stamp, meas)
        if not gated:
            return [], None
        kf_x, kf_y = self._x[0], self._x[1]

        vx, vy = self._x[2], self._x[3]
        # the velocity test needs the filter's velocity: detected within occlusion_timeout, and
        # the gate widened by twice the velocity's std
        if stamp - self._last_alive <= cfg.occlusion_timeout:
            vgate2 = cfg.velocity_gate ** 2 + 4.0 * (self._P[2][2] + self._P[3][3])
        else:
            vgate2 = math.inf
        # ... and, while the leader is seen moving, its own positions fitted over acquire_window, as
        # another object's are: two fits, not a filter's velocity with its uncertainty (a walking
        # person's is +-0.5 m/s)
        leader_fit = []

        def faster(o):
            """``o`` (judged moving) moves with another velocity than the leader."""
            if (o.vx - vx) ** 2 + (o.vy - vy) ** 2 > vgate2:
                return True
            if not leader_fit:               # the leader's own fit, once per scan when asked for
                hist = self._leader_obj.history
                leader_fit.append(self._significant_motion(hist) if len(hist) >= 3 else None)
            fit = leader_fit[0]
            return fit is not None and (o.vx - fit[0]) ** 2 + (o.vy - fit[1]) ** 2 > cfg.velocity_gate ** 2

        # the first scan after the leader was merged with another mover (_merged): the objects'
        # identities may have swapped while their returns merged (nearest-neighbour association on
        # merged clusters), the leader's filter predicted on at its velocity from before: the nearest
        # measurement to it is the leader's
        parted, self._parted = self._parted, False

        def other(b):
            """Measurement ``b`` belongs to another established mover: one that moves with a velocity
            more than ``velocity_gate`` from the leader filter's, or was seen as another body
            (``apart``) within ``acquire_window``, and explains it better than the leader's filter (the
            nearest-neighbour association may hand a crosser's object the leader's own return)."""
            o = assigned.get(b)
            if parted or o is None or not (o.hits >= cfg.acquire_scans and stamp - o.leader_part > cfg.acquire_window
                                 and self._judge(o, stamp)):
                return False
            if not faster(o) and stamp - o.apart > cfg.acquire_window:
                return False
            age = stamp - o.stamp
            m = meas[b]
            return (math.hypot(m[0] - o.x - o.vx * age, m[1] - o.y - o.vy * age)
                    < math.hypot(m[0] - kf_x, m[1] - kf_y))

        # static structure (the free-space test costs a few dozen array operations): checked for each
        # measurement but those of the object that was the leader's in the last scan, if it was seen.
        # Not exempt: an object once seen moving. Nearest-neighbour association hands a mover's object
        # to whatever lies near its prediction while it is hidden (robot_1 beside a box face: 48 scans
        # on the box with the scan timing 40 ms off)
        previous = self._previous_stamp if self._last_seen >= self._previous_stamp else math.inf

        def known(b):
            o = assigned.get(b)
            return o is not None and o.leader_part >= previous

        def static(b):
            """Measurement ``b`` lies on static structure (:meth:`_on_static`), or its object did
            within ``acquire_window`` and does not move now: the test looks at a few earlier scans,
            and a cluster of a few returns on furniture slips through it in some scans (the people
            demo played backwards, 121.3 s: the track re-found on furniture in the one scan of five
            that said otherwise)."""
            o = assigned.get(b)
            if self._on_static(meas[b], stamp):
                if o is not None:
                    o.on_static = stamp
                return True
            return o is not None and stamp - o.on_static <= cfg.acquire_window and not self._judge(o, stamp)

        candidates = [(d2, b) for d2, b in gated if not other(b)
                      and (known(b) or not static(b))
                      and not self._out_of_reach_when_still(assigned.get(b), meas[b], stamp)]
        if not candidates:
            return [], None
        group, chosen = self._choose(candidates, meas, other)
        self._beside = False
        if chosen is not None:
            merged = self._merged(stamp, meas, group, chosen, assigned,
                                  lambda o: (o.vx - vx) ** 2 + (o.vy - vy) ** 2 > vgate2, parted)
            if merged is True and not parted:
                self._merged_since = stamp
            elif merged is True and stamp - self._merged_since > cfg.occlusion_timeout:
                # merged longer than two movers take to pass each other: the other object has taken
                # over the leader's returns (their identities swapped); the leader is measured
                # again, its velocity still held
                merged = None
            if merged is True:
                self._last_alive = stamp  # merged with the other, not gone: predicted on at its velocity
                self._parted = True
                self._chosen_view = None
                return [], None
            self._beside = merged is None
            if self._beside and not self._shape.rigid:
                # another mover beside the leader: a measurement near the leader's may be the other's
                # (their objects' identities swap as they pass, their legs' clusters merge): of the
                # candidates, alone or two within group_radius (a person's legs), the set whose
                # centre the leader's filter predicts best
                near = [b for _, b in candidates]
                radius2 = cfg.group_radius ** 2
                options = [group] + [[b] for b in near] + [
                    [b, k] for i, b in enumerate(near) for k in near[i + 1:]
                    if (meas[b][0] - meas[k][0]) ** 2 + (meas[b][1] - meas[k][1]) ** 2 <= radius2]
                group = min(options, key=lambda g: self._mahalanobis(self._merge(meas, g)))
                chosen = self._merge(meas, group)
        return group, chosen

    def _out_of_reach_when_still(self, obj, m, stamp):
        """Is measurement ``m`` (of ``obj``; None: a return no object explains yet) where a single-body
        leader cannot be, when nothing says it moves? That is: ``obj`` is the object under the
        track but the track was not measured in the last scan (the other objects' association may
        then have handed it a box face: two_robots with 45 % more dropouts, seed 1, scan 106), or
        it is another object, never seen moving (``moved``, as judged where another decision needed
        it: judged here, before this scan is added to it, a drifting box face could be latched as a
        mover) or not seen in the last scan (across scans unseen the nearest-neighbour
        association may hand it to anything near its prediction: two_robots with 30 % more dropouts,
        scan 106, robot_1's object handed to a box face 0.68 m away), and ``m`` lies farther than
        ``association_distance``
        off the path a leader that stopped since it was last seen can have taken: from where it was
        last seen along its velocity, as far as that velocity (plus twice its std, at most
        ``max_speed``) carries it in the time unseen. Such a return is static structure, or one not
        known yet (a surface the leader itself hid); it becomes a candidate once its object is seen
        moving. (two_robots, scan 106: a car lost in its own dropouts for 0.25 s, the track jumped
        0.72 m sideways onto furniture and sat there for 1.1 s.) A person seen leg by leg is not
        judged so: its legs are new objects that take turns standing still. A single body broken up
        by dropouts still is (:attr:`.leader_shape.LeaderShape.single_body_through_dropouts`: two_robots
        with 30 % more lost, seed 1, scans 284-296 on a box face before)."""
        leader = self._leader_obj
        if leader is None or not self._shape.single_body_through_dropouts:
            return False
        previous = self._previous_stamp
        if obj is not None and previous is not None and (
                self._last_seen >= previous if obj is self._owner else obj.moved and obj.stamp >= previous):
            return False
        vx, vy = self._x[2], self._x[3]
        speed = math.hypot(vx, vy)
        cfg = self.config.tracker
        travel = (min(speed + 2.0 * math.sqrt(self._P[2][2] + self._P[3][3]), cfg.max_speed)
                  * (stamp - self._last_seen))
        dx, dy = m[0] - leader.x, m[1] - leader.y
        if speed > 1e-9:
            along = min(max((dx * vx + dy * vy) / speed, 0.0), travel)
            off = math.hypot(dx - along * vx / speed, dy - along * vy / speed)
        else:
            off = max(math.hypot(dx, dy) - travel, 0.0)
        return off > cfg.association_distance

    def _choose(self, candidates, meas, other):
        """The leader's measurement among ``candidates`` [(Mahalanobis distance^2, index)]: ``(indices,
        measurement)`` or ``([], None)`` (see :meth:`_associate_leader`)."""
        cfg = self.config.tracker
        shape = self._shape
        if shape.rigid:
            # a rigid leader: single clusters only (a group's members one by one), of an outline
            # compatible with its learnt rectangle (a passer-by's leg in front of it is not)
            options = []
            for d2, b in candidates:
                subs = meas[b][10]
                if subs is None:
                    options.append((d2, b, meas[b]))
                else:
                    for sub in subs:
                        d2s = self._mahalanobis(sub)
                        if d2s <= cfg.gate_chi2:
                            options.append((d2s, b, sub))
            options.sort(key=lambda o: o[0])
            sensor, predicted = (self._tf[2], self._tf[3]), (self._x[0], self._x[1])
            for _, b, m in options:
                view = self._view(m)
                if shape.compatible(view, sensor, predicted):
                    self._chosen_view = view
                    return [b], m
            return [], None
        j = min(candidates)[1]
        if not meas[j][8]:
            return [j], meas[j]
        radius2 = cfg.group_radius ** 2
        min_range = self.config.gate.min_range
        group = [j]
        for b, m in enumerate(meas):       # leg-sized measurements near it: a person's other leg
            if (b != j and m[8] and m[2] >= min_range
                    and (m[0] - meas[j][0]) ** 2 + (m[1] - meas[j][1]) ** 2 <= radius2 and not other(b)):
                group.append(b)
        return group, self._merge(meas, group)

    def _merged(self, stamp, meas, group, chosen, assigned, slow_leader, merging):
        """Is the leader's measurement ``chosen`` (of the measurements ``group``) merged with another
        mover's? An established moving object that has not
        been part of the leader within ``acquire_window`` and was ``distinct_distance`` from it since
        it last was (a person's other leg never is), or
        moves with a velocity more than ``velocity_gate`` from the leader filter's (``slow_leader``,
        widened by the filter's velocity uncertainty; not the leader's own fit, which a person's
        swinging leg, an object of its own, departs from), predicted within twice ``group_radius``
        of the leader (a leg of each within ``group_radius`` of the other): a person crossing
        through the leader's place or just in front of it. Their returns merge into one cluster, or
        group as one person's legs, whose centre lies between them and would pull the leader's
        filter (its velocity first) towards the crosser. They overlap (True) while that object has
        no measurement of its own (its returns are in the leader's, or hidden), or the leader's is its
        own, or within ``group_radius`` of it; the leader is then predicted on at its velocity (not
        held, as after ``occlusion_timeout`` unseen). Otherwise such an object beside the leader
        (None) may still hide part of it: the measurement then places the leader, but does not steer
        its velocity (:meth:`_update`). After they part, the crosser's
        measurement is told apart by its velocity (:meth:`_associate_leader`).

        Such an object is remembered as the leader's partner while it stays within reach, for up to
        ``acquire_window`` s since its last measurement of its own (``merging``: the last scan was
        merged): a crosser whose returns are in the leader's is forgotten by the association after
        ``object_timeout``, and its returns then start new objects that know no velocity. Predicted at
        its last velocity, a partner unseen that long keeps the merge going while its prediction lies
        within ``group_radius`` of the leader's measurement, and is beside the leader otherwise."""
        cfg = self.config.tracker
        reach2 = (2.0 * cfg.group_radius) ** 2
        near2 = cfg.group_radius ** 2
        kx, ky = self._x[0], self._x[1]
        leader = self._leader_obj
        measured = {id(obj): b for b, obj in assigned.items()}
        partners = self._partners
        alive = {id(o) for o in self._objects}
        beside = False
        for o in self._objects + [p for key, p in partners.items() if key not in alive]:
            b = measured.get(id(o))
            age = stamp - o.stamp
            px, py = o.x + o.vx * age, o.y + o.vy * age
            hidden = b is None and age > cfg.object_timeout   # forgotten, or about to be: a partner's predicted
            if (o is leader or o.hits < cfg.acquire_scans or stamp - o.leader_part <= cfg.acquire_window
                    or (hidden and id(o) not in partners) or age > cfg.acquire_window
                    or (px - kx) ** 2 + (py - ky) ** 2 > reach2):
                partners.pop(id(o), None)
                continue
            moving = o.moving if hidden else self._judge(o, stamp)
            if not (moving and (o.apart > o.leader_part or slow_leader(o))):
                continue
            partners[id(o)] = o
            if hidden:
                # the merge goes on while its prediction lies in the leader's measurement
                if merging and (px - chosen[0]) ** 2 + (py - chosen[1]) ** 2 <= near2:
                    return True
            elif (b is None or b in group
                    or (meas[b][0] - chosen[0]) ** 2 + (meas[b][1] - chosen[1]) ** 2 <= near2):
                return True
            beside = None
        return beside

    def _mahalanobis(self, m):
        """Mahalanobis distance^2 of measurement ``m`` from the leader filter's prediction."""
        P = self._P
        v = self.config.tracker.measurement_std ** 2
        a, b, d = P[0][0] + v, P[0][1], P[1][1] + v
        nx, ny = m[0] - self._x[0], m[1] - self._x[1]
        return (d * nx * nx - 2.0 * b * nx * ny + a * ny * ny) / (a * d - b * b)

    def _leader_gate(self, stamp, meas):
        """``[(Mahalanobis distance^2, index)]`` of the measurements inside the leader filter's
        association gate (``gate_chi2``, ``association_distance + max_speed * time unseen``,
        base range ``gate.min_range``..``track_max_range``)."""
        cfg = self.config.tracker
        min_range = self.config.gate.min_range
        P = self._P
        v = cfg.measurement_std ** 2
        a, b, d = P[0][0] + v, P[0][1], P[1][1] + v
        det = a * d - b * b
        i00, i01, i11 = d / det, -b / det, a / det
        kx, ky = self._x[0], self._x[1]
        reach = cfg.association_distance + cfg.max_speed * (stamp - self._last_seen)
        reach2 = reach * reach
        max_range, chi2 = cfg.track_max_range, cfg.gate_chi2
        out = []
        for j, m in enumerate(meas):
            if not min_range <= m[2] <= max_range:
                continue
            nx, ny = m[0] - kx, m[1] - ky
            if nx * nx + ny * ny > reach2:
                continue
            d2 = i00 * nx * nx + 2.0 * i01 * nx * ny + i11 * ny * ny
            if d2 <= chi2:
                out.append((d2, j))
        return out

    def _step(self, stamp, dt, ego, r, angle_min, angle_increment, range_min, range_max):
        cfg = self.config.tracker
        self._previous_sensor = None if self._tf is None else complex(self._tf[2], self._tf[3])
        meas, points, valid_idx = self._measurements(r, angle_min, angle_increment, range_min, range_max,
                                                     ego, stamp)
        self._record_laser_pose(stamp)
        tracking = self._state in (LeaderState.TRACKING, LeaderState.OCCLUDED)
        if tracking:
            self._predict(stamp, dt)
        assigned = self._associate(stamp, meas)
        self._chosen_view = None
        group, leader_m = self._associate_leader(stamp, meas, assigned) if tracking else ([], None)
        radius2 = cfg.group_radius ** 2
        legs = None
        window = cfg.acquire_window
        for b, m in enumerate(meas):
            obj = assigned.get(b)
            x, y = m[0], m[1]
            if obj is None:
                if m[8] and b not in group:
                    if legs is None:          # established objects' leg-sized measurements
                        legs = [(meas[c][0], meas[c][1]) for c, o in assigned.items()
                                if o.hits >= cfg.acquire_scans and meas[c][8]]
                    if any((lx - x) ** 2 + (ly - y) ** 2 <= radius2 for lx, ly in legs):
                        continue      # a leg beside an established object's: not a new object
                # also the leader's measurements: their objects say what the leader's filter sits on
                obj = assigned[b] = _Object(stamp, x, y)
                self._objects.append(obj)
            # the object observed (as _observe, inline: there is one per measurement)
            obj.x, obj.y = x, y
            d = math.hypot(x - obj.x0, y - obj.y0)
            if d > obj.span:
                obj.span = d
            obj.stamp = stamp
            obj.hits += 1
            self._record_position(obj, stamp, m, window)
            self._add_view(obj, stamp, m)
        owner = identity = None
        if group:
            self._observe(self._leader_obj, stamp, leader_m)
            owner, identity = self._follow_owner([assigned[b] for b in group if b in assigned], stamp)
            for b in group:
                if b in assigned:
                    assigned[b].leader_part = stamp
            far2 = cfg.distinct_distance ** 2
            # beside a person, a cluster wider than a leg and not its measurement is another body
            # once it lies beyond group_radius (a Pioneer driving at 45 deg beside a walking person)
            body2 = cfg.group_radius ** 2 if self._shape.is_person else math.inf
            for b, obj in assigned.items():
                m = meas[b]
                d2 = (m[0] - leader_m[0]) ** 2 + (m[1] - leader_m[1]) ** 2
                if d2 >= far2 or (d2 > body2 and not m[8] and b not in group):
                    obj.apart = stamp
        leader_obj, timeout = self._leader_obj, cfg.object_timeout
        self._objects = [o for o in self._objects if o is leader_obj or stamp - o.stamp <= timeout]

        event = None
        chosen = None
        if tracking:
            unseen = stamp - self._last_seen
            if leader_m is not None:
                chosen = leader_m
                # a measurement cut by an occluder or the field of view: its centre is less certain,
                # and it is placed from its own edge with the extent learnt from uncut views
                zx, zy, noise = self._shape_measure(chosen, self._chosen_view)
                self._update((zx, zy), noise=noise, hold_velocity=self._beside)
                if self._state == LeaderState.OCCLUDED:
                    event = self._event(stamp, LeaderState.TRACKING, 're-acquired after %.2f s unseen' % unseen)
                self._last_seen = self._last_alive = stamp
                if not owner.moved:
                    self._judge(owner, stamp)      # keeps ``moved`` up to date while it is the leader's
                if not owner.moved and owner.span <= cfg.association_distance:
                    if stamp - owner.first_seen >= cfg.static_demote_time:
                        event = self._lose(stamp, 'the track sits on an object never seen moving for %.1f s '
                                           '(static structure)' % (stamp - owner.first_seen))
                        chosen = None
                    elif (stamp - self._switched >= cfg.switch_demote_time and self._shape.single_body
                          and self._switched >= owner.first_seen - cfg.object_timeout):
                        event = self._lose(stamp, 'the track moved onto an object never seen moving %.1f s ago '
                                           '(static structure)' % (stamp - self._switched))
                        chosen = None
            elif (gone := self._gone_out_of_range(stamp, ego)) is not None:
                event = self._lose(stamp, 'left the tracking range: %.2f m away if it drove on (track_max_range %g m)'
                                   % (gone, cfg.track_max_range))
            elif self._state == LeaderState.TRACKING:
                event = self._event(stamp, LeaderState.OCCLUDED, 'no cluster within the association gate')
            elif unseen > cfg.lost_timeout:
                event = self._lose(stamp, 'unseen for %.2f s > lost_timeout %.2f s' % (unseen, cfg.lost_timeout))
        else:
            chosen = self._acquire(stamp, meas, assigned)
            if chosen is not None:
                chosen = m = meas[chosen]
                self._shape_measure(m)
                event = self._event(stamp, LeaderState.TRACKING, 'acquired a moving object at %.2f m, %.0f deg'
                                    % (m[2], math.degrees(m[3])))

        self._update_background(points, valid_idx, chosen, stamp, dt)
        if self._state in (LeaderState.TRACKING, LeaderState.OCCLUDED):
            x = self._x
            ex, ey, eth = ego
            dx, dy = x[0] - ex, x[1] - ey
            c, s = math.cos(eth), math.sin(eth)
            width, length = self._shape.size()
            return LeaderEstimate(
                stamp=stamp, state=self._state, track_id=self._track_id,
                position=(float(x[0]), float(x[1])), velocity=(float(x[2]), float(x[3])),
                covariance=np.array([self._P[0][:2], self._P[1][:2]]), range=math.hypot(dx, dy),
                bearing=math.atan2(-s * dx + c * dy, c * dx + s * dy),
                detected=chosen is not None,
                coasting=stamp - self._last_seen >= cfg.occlusion_timeout,
                cluster=None if chosen is None else chosen[7][0].cluster(chosen[6], self._tf),
                event=event, identity=identity,
                width=width, length=length)
        return LeaderEstimate(stamp=stamp, state=self._state, track_id=0, event=event)

    def _gone_out_of_range(self, stamp, ego):
        """The unseen leader's distance [m] from the robot had it driven on at the velocity it was
        last extrapolated with (the filter holds its position after ``occlusion_timeout``), when that
        is beyond ``track_max_range``; else None. Measurements are only taken within
        ``track_max_range``: such a leader is gone from it, and the gate, growing with
        the time unseen, would only sweep up what lies nearer (a wall coming into view beside its
        path). A leader that stopped there instead is within the range and seen."""
        cfg = self.config.tracker
        x, (vx, vy) = self._x, self._coast_velocity
        beyond = max(0.0, stamp - self._last_alive - cfg.occlusion_timeout)
        distance = math.hypot(x[0] + vx * beyond - ego[0], x[1] + vy * beyond - ego[1])
        return distance if distance > cfg.track_max_range else None

    def _follow_owner(self, owners, stamp):
        """Keep track of the object under the track: the one the leader's measurement belongs to
        among all objects (``owners``: those of its clusters, a person's legs). Returns ``(owner,
        why it is another object than before or None)``: a possible identity switch. The owner
        stays while it is one of ``owners``. A new object after the previous one was forgotten
        (unseen for ``tracker.object_timeout``: the leader re-found after an occlusion) continues
        it: it takes over whether it was seen moving, so a leader that stopped and was hidden for
        a while keeps its track; a previous object still alive would have taken the measurement
        if it were its own."""
        previous = self._owner
        if previous is not None and any(o is previous for o in owners):
            return previous, None
        owner = self._owner = owners[0]
        if previous is None:            # the first since the acquisition (the acquired object is the
            owner.moved = owner.moved or self._leader_obj.moved    # leader's own, kept apart)
            return owner, None
        if owner.first_seen == stamp and stamp - previous.stamp > self.config.tracker.object_timeout:
            owner.moved = owner.moved or previous.moved
            return owner, None
        self._switched = stamp
        return owner, ('the track moved from an object at (%.2f, %.2f)%s onto %s at (%.2f, %.2f)'
                       % (previous.x, previous.y, ' seen moving' if previous.moved else '',
                          'one seen moving' if owner.moved else 'one never seen moving', owner.x, owner.y))

    def _observe(self, obj, stamp, m):
        """Update an object with its measurement of this scan."""
        cfg = self.config.tracker
        obj.x, obj.y = m[0], m[1]
        obj.span = max(obj.span, math.hypot(m[0] - obj.x0, m[1] - obj.y0))
        obj.stamp = stamp
        obj.hits += 1
        self._record_position(obj, stamp, m, cfg.acquire_window)
        self._add_view(obj, stamp, m)

    @staticmethod
    def _record_position(obj, stamp, m, window):
        """Add measurement ``m``'s centre and end returns to ``obj``'s history when both its edges are
        its own (an occluded or continued end would move the centre without the object), keeping
        the last ``window`` s."""
        hist, ends = obj.history, obj.ends          # in step: one entry of each per position
        if m[4]:
            hist.append((stamp, m[0], m[1]))
            seg, ks = m[7]
            ends.append((stamp, seg.z.item(seg.starts[min(ks)]), seg.z.item(seg.ends[max(ks)] - 1)))
        while hist and stamp - hist[0][0] > window:
            hist.pop(0)
            ends.pop(0)

    def _add_view(self, obj, stamp, m):
        """Remember the returns of ``obj``'s measurement ``m`` of this scan (the last ``acquire_window``)."""
        views = obj.views
        if views and views[-1][0] == stamp:
            return
        views.append((stamp, m[7]))                       # (segments, clusters): points when asked for
        if stamp - views[0][0] > self.config.tracker.acquire_window:
            views.pop(0)

    def _free_space_motion(self, obj, stamp, velocity):
        """Is ``obj``, whose positions fit ``velocity``, seen moving by free space (:mod:`.free_space`)?

        Compared with the scans (and its own views) at least as old as a mover at that velocity
        needs to get ``2 * background.clear_margin`` away (younger ones cannot tell): True when
        its returns of this scan lie where such an earlier scan's beams saw through (it entered
        free space), or the returns of such an earlier view of it are seen through by this scan
        (it left them): at least ``free_space.min_share`` of those the beams saw, and at least
        ``segmentation.min_points``. False when the beams saw at least ``segmentation.min_points``
        of those places and never through (a wall fragment sliding with the robot's view, a box
        face coming into view), and when the fit is too slow to get that far within the scans
        remembered (``tracker.acquire_window``: below 0.15 m/s with the defaults): free space could
        never tell it, and such a drift is what a box's visible face shows while the robot drives
        round it; None when they saw too few of those places (no returns around: an open space,
        or dropouts).
        """
        views = obj.views
        if not views or views[-1][0] != stamp:
            return None
        cfg = self.config.free_space
        need = self.config.segmentation.min_points
        min_age = 2.0 * self.config.background.clear_margin / max(math.hypot(*velocity), 1e-9)
        if min_age > self._memory.window:
            # time-reversed two_robots with the laser yaw 0.03 rad off: the central box's centroid,
            # drifting 0.13 m/s as the car circled it, was acquired and held for 15 s
            return False
        z = view_points(*views[-1][1])[1]
        informed = False
        if z.shape[0] >= need:
            free, observed = self._memory.entered(z, stamp, min_age, cfg.scans, math.hypot(*velocity))
            seen = np.count_nonzero(observed)
            if seen >= need and np.count_nonzero(free) >= max(need, cfg.min_share * seen):
                return True
            informed = seen >= need
        window = self.config.tracker.acquire_window
        old = [v for v in views[:-1] if window >= stamp - v[0] >= min_age]
        if len(old) > cfg.scans:
            step = (len(old) - 1) / (cfg.scans - 1) if cfg.scans > 1 else 0.0
            old = [old[int(round(k * step))] for k in range(cfg.scans)]
        if not old:
            return False if informed else None
        zs = [view_points(*view)[1] for _, view in old]
        seen_free, dist, rb, seen = ScanMemory.look(self._scan_now, np.concatenate(zs))   # all views at once
        blocked = seen_free | (seen & (rb <= dist + cfg.hit_tolerance))
        starts = np.cumsum([0] + [zv.shape[0] for zv in zs])
        for a, b in zip(starts[:-1], starts[1:]):
            observed = np.count_nonzero(blocked[a:b])
            if observed >= need and np.count_nonzero(seen_free[a:b]) >= max(need, cfg.min_share * observed):
                return True
            informed = informed or observed >= need
        return False if informed else None

    def _on_static(self, m, stamp, hit_age=None, with_leader=True):
        """Does measurement ``m`` lie on static structure by free space (:mod:`.free_space`)? At least
        ``free_space.min_share`` of its returns were hit by an earlier scan (at least
        ``free_space.static_time`` old unless the leader is a single body: a person's other leg
        stands still while it steps) while the
        leader was away from them (not its measurement's returns, and farther from its estimate than
        its outline's half diagonal, a person's ``tracker.group_radius`` between the legs, plus
        ``free_space.hit_tolerance``: something else was there then) and never seen through: they
        were there before the leader came and have not moved. A leader that stops is never this:
        its returns were hit only where it was."""
        cfg = self.config.free_space
        z = view_points(*m[7])[1]
        if z.shape[0] < self.config.segmentation.min_points:
            return False
        shape = self._shape
        width, length = (None, None) if shape is None else shape.size()
        if width is None:
            width = length = self.config.gate.max_width
        person = shape is not None and shape.is_person
        reach = self.config.tracker.group_radius if person else 0.5 * math.hypot(width, length)
        single = shape is not None and shape.single_body
        if hit_age is None:
            hit_age = 0.0 if single else cfg.static_time
        static = self._memory.static(z, stamp, cfg.scans, reach + cfg.hit_tolerance, hit_age, with_leader)
        return np.count_nonzero(static) >= cfg.min_share * z.shape[0]

    def _judge(self, obj, stamp):
        """Does ``obj`` move now (:meth:`_significant_motion` over its history, confirmed by free
        space where it can tell, and not what a stamp error shows: :meth:`_stamp_error_explains`)?
        Sets its fitted velocity (zero when it does not move) and ``moved``; evaluated only where a
        decision needs it (acquisition, the crossing test, demotion), once per scan."""
        if obj.judged != stamp:
            obj.judged = stamp
            hist = obj.history
            velocity = self._significant_motion(hist) if len(hist) >= 3 else None
            if velocity is not None:
                verdict = self._free_space_motion(obj, stamp, velocity)
                if verdict is False:
                    obj.stays = stamp
                if verdict is False or (verdict is None and (
                        stamp - obj.stays <= self.config.tracker.acquire_window
                        or self._an_end_stays_put(obj, velocity))) or self._stamp_error_explains(hist):
                    velocity = None
            obj.moving = velocity is not None
            if velocity is not None:
                obj.moved = True
                obj.vx, obj.vy = velocity
            else:
                obj.vx = obj.vy = 0.0
        return obj.moving

    def _record_laser_pose(self, stamp):
        """Keep this scan's laser pose (:attr:`_tf`) for :meth:`_stamp_error_explains`, as long as
        an object's history reaches back (``acquire_window`` before its last sighting, at most
        ``object_timeout`` ago) and one scan more."""
        stamps, poses = self._laser_path
        c, s, tx, ty = self._tf
        heading = math.atan2(s, c)
        if poses:
            if stamp <= stamps[-1]:
                return
            heading = poses[-1][1] + math.remainder(heading - poses[-1][1], _TWO_PI)
        stamps.append(stamp)
        poses.append((complex(tx, ty), heading))
        cfg = self.config.tracker
        while len(stamps) > 2 and stamp - stamps[1] > cfg.acquire_window + cfg.object_timeout:
            stamps.pop(0)
            poses.pop(0)

    def _stamp_error_explains(self, hist):
        """Do the positions ``hist`` ((t, x, y), odom) fit a static point seen with the robot pose
        of a wrong time at least as well as a constant velocity? A rotating laser takes its beams
        over a sweep, and its stamp is off by up to :data:`STAMP_ERROR_SWEEPS` scan periods ``T``
        for any of them (:mod:`.scan_timing`). A scan taken ``L`` before its stamp places a static
        point ``z`` at about ``z + L u``, ``u = v + i w (z - s)`` for the laser at ``s`` moving at
        ``v`` and turning at ``w`` (complex positions): while the robot speeds up, slows or turns,
        walls and furniture seem to move. The fit is the least-squares ``z0 + L u_k`` with
        ``|L| <= STAMP_ERROR_SWEEPS T`` (``T`` the median interval of the scans kept; one parameter
        fewer than a velocity), the laser's velocity and turn rate at each scan the differences of
        its poses to the neighbouring scans (central; one-sided beside a gap longer than two
        ``T``). Where it fits no worse, the motion is no evidence, whatever free space says (a wall
        placed with the wrong pose lies where earlier beams saw through too): two_robots played
        backwards with the pose 80 ms late, 120 ms with the recording's own, had a box face
        drifting at 0.16 m/s as the car circled it take the track for 250 scans. A driver's
        latency beyond that is the leader follower's ``scan_latency``."""
        stamps, poses = self._laser_path
        n = len(hist)
        if n < 3 or len(stamps) < 2:
            return False
        intervals = sorted(b - a for a, b in zip(stamps, stamps[1:]))
        period = intervals[(len(intervals) - 1) // 2]
        rows = []
        last = len(stamps) - 1
        k = min(bisect_left(stamps, hist[0][0]), last)
        for t, x, y in hist:
            while k < last and stamps[k] < t:
                k += 1
            if stamps[k] != t:
                return False              # a position of a scan whose laser pose is not kept
            a, b = max(k - 1, 0), min(k + 1, last)
            if stamps[k] - stamps[a] > 2.0 * period:
                a = k                     # a gap in the scans: the difference on the other side
            if stamps[b] - stamps[k] > 2.0 * period:
                b = k
            if a == b:
                return False
            z = complex(x, y)
            moved, turned = poses[b][0] - poses[a][0], poses[b][1] - poses[a][1]
            rows.append((t, z, (moved + 1j * turned * (z - poses[k][0])) / (stamps[b] - stamps[a])))
        mt = sum(r[0] for r in rows) / n
        mz = sum(r[1] for r in rows) / n
        mu = sum(r[2] for r in rows) / n
        suu = suz = stt = szz = 0.0
        stz = 0j
        for t, z, u in rows:
            dz, du, dt = z - mz, u - mu, t - mt
            suu += du.real * du.real + du.imag * du.imag
            suz += du.real * dz.real + du.imag * dz.imag
            stt += dt * dt
            stz += dt * dz
            szz += dz.real * dz.real + dz.imag * dz.imag
        if suu <= 0.0 or stt <= 0.0:
            return False                  # the laser kept its motion: a stamp error moves nothing
        bound = STAMP_ERROR_SWEEPS * period
        latency = min(max(suz / suu, -bound), bound)
        static = szz - 2.0 * latency * suz + latency * latency * suu     # residuals of z0 + L u
        moving = szz - abs(stz) ** 2 / stt                               # ... of z0 + v t
        return static <= moving

    @staticmethod
    def _an_end_stays_put(obj, velocity):
        """Does one of ``obj``'s own edges stay put while its positions move at ``velocity``? Then
        it is a surface coming into view (or going out of it), not a mover: a box face revealed as
        the robot drives past keeps the box's corner where it is while its other end, cut by a
        dropout or an occluder, extends, and its centroid drifts at half that end's rate. A mover's
        ends go with its centre. An end stays put when its least-squares rate along the motion is
        below :data:`END_STAYS_SHARE` of the centroid's. The ends are those of the positions
        (``history``: both edges its own, neither occluded nor continued by a surface). Only asked
        where free space cannot tell (two_robots with 45 % more returns lost, seed 2: a box face
        whose centroid drifted at 0.32 m/s took the track from scan 105 to 154)."""
        ends = obj.ends
        if len(ends) < 3:
            return False
        speed = math.hypot(*velocity)
        ux, uy = velocity[0] / speed, velocity[1] / speed
        stamps = [e[0] for e in ends]
        return any(speed_slope(stamps, [e[side].real * ux + e[side].imag * uy for e in ends])
                   < END_STAYS_SHARE * speed for side in (1, 2))

    @staticmethod
    def _merge(meas, group):
        """One measurement from several (mean centre; both edges own only if all are)."""
        if len(group) == 1:
            return meas[group[0]]
        ms = [meas[b] for b in group]
        x = sum(m[0] for m in ms) / len(ms)
        y = sum(m[1] for m in ms) / len(ms)
        seg = ms[0][7][0]
        return (x, y, ms[0][2], ms[0][3], all(m[4] for m in ms), sum((m[5] for m in ms), ()), ms[0][6],
                (seg, [k for m in ms for k in m[7][1]]), True, None, None)

    def _lose(self, stamp, reason):
        event = self._event(stamp, LeaderState.LOST, reason)
        self._lost_at = (stamp, float(self._x[0]), float(self._x[1]))
        # the leader's own object goes with its track: its history since a switch is the object the
        # track sat on, and its positions before it the leader's, a motion no object made
        self._objects = [o for o in self._objects if o is not self._leader_obj]
        self._x = self._P = None
        self._leader_obj = self._owner = None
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
                    and abs(m[3]) <= gate.bearing_half_width and self._judge(obj, stamp)
                    and not self._on_static(m, stamp, self.config.free_space.static_time, with_leader=False)):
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

    def _view(self, m):
        """Measurement ``m`` as a :class:`.leader_shape.LeaderView` (its points in the odom frame)."""
        seg, ks = m[7]
        shape = m[9]
        if shape is None:
            own_first = own_last = m[4]
            extent = near = 0.0
            bounded = False
        else:
            own_first, own_last, extent, near, bounded = shape
        points, z = view_points(seg, ks)
        return LeaderView(m[0], m[1], m[5], points, own_first, own_last, extent, near, m[8], z, bounded,
                          abs(self._scan_now[5]), len(ks) < 2 or self._seen_apart(seg, ks))

    def _seen_apart(self, seg, ks):
        """Does a beam between two of the clusters ``ks`` of ``seg`` return from at least ``edge_margin``
        beyond both their facing ends (something seen between them)?"""
        rget, margin = self._scan_now[2].item, self.config.segmentation.edge_margin
        range_max = self._geometry[1][3]
        lasts, firsts = seg.last, seg.first
        for a, b in zip(ks, ks[1:]):
            last, first = int(lasts[a]), int(firsts[b])
            beyond = max(rget(last), rget(first)) + margin
            for k in range(last + 1, first):          # a few beams
                if beyond < rget(k) <= range_max:
                    return True
        return False

    def _shape_measure(self, m, view=None):
        """The leader's outline model (:class:`.leader_shape.LeaderShape`) learns from measurement
        ``m`` (or its ``view``, when already made) and returns the filter's measurement ``(x, y, noise)``."""
        x = self._x
        return self._shape.measure(view or self._view(m), (self._tf[2], self._tf[3]), (x[0], x[1]), (x[2], x[3]))

    def _update_background(self, points, valid_idx, leader_m, stamp, dt):
        """Learn this scan's returns into the static map, except the leader's own: those of its
        measurement and every return within its learnt outline's half diagonal (plus a cell) of
        its estimate. The outline matters where the measurement holds only part of the leader: a
        side face seen at a grazing angle is a cluster of its own, and as the leader drives along
        it the face keeps falling into the same cells; learnt, it became static within 2 s and
        masked half the leader (measured in the convoy: an estimate 0.3 m off for 1.2 s)."""
        keep = None                                   # the returns learnt (a mask), None: all
        if self._x is not None:
            width, length = self._shape.size()
            if width is not None and points[0].shape[0]:
                reach = 0.5 * math.hypot(width, length) + self.config.background.cell_size
                keep = np.abs(points[0] - complex(self._x[0], self._x[1])) > reach
        leader_beams = None
        if leader_m is not None and valid_idx.shape[0]:
            seg, ks = leader_m[7]
            if keep is None:
                keep = np.ones(valid_idx.shape[0], bool)
            ends = [(seg.first[k], seg.last[k]) for k in ks]
            leader_beams = ends
            bounds = valid_idx.searchsorted([v for first, last in ends for v in (first, last + 1)]).tolist()
            for q, (first, last) in enumerate(ends):
                lo, hi = bounds[2 * q], bounds[2 * q + 1]
                if first <= last:
                    keep[lo:hi] = False
                else:                                 # wraps around the end of a 360 deg scan
                    keep[lo:] = False
                    keep[:hi] = False
        if keep is not None:
            points = (points[0][keep], self._background.take(points[1], keep))
        self._background.add_cells(points[1], stamp, min(dt, self.config.background.max_scan_interval),
                                   points[0])
        self._prev_points, self._prev_stamp = points, stamp
        leader = None if self._x is None else (self._x[0], self._x[1], leader_beams)
        self._memory.add(*self._scan_now[:7], leader)
