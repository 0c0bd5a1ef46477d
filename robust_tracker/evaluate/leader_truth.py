"""The leader tracker scored against ground truth on a recording (issue 20): real laser scans
with the poses of the vehicles that may be followed (motion capture, or any other truth).

:func:`score_leader` takes, per scan, the tracker's estimate and the scan's returns, and per
target its poses, all in the pose topic's frame, and says:

- **locked on the truth**: scans in which the tracker holds a measured lock (TRACKING, a cluster
  associated in that scan) within :data:`TRUTH_RADIUS` of a target's pose;
- **locked on something else**, and of those how many on **static structure**: most of the
  returns within :data:`STATIC_RADIUS` of the estimate (no target's among them) stay put: the
  scans hold a return within :data:`STAY_TOLERANCE` of each over a run at least
  :data:`STATIC_TIME` long, gaps of up to :data:`STATIC_GAP` allowed, and no scan of the whole
  recording, before or after, sees through its place (the beam towards it and both neighbours
  reaching :data:`THROUGH_MARGIN` beyond it): a wall, a box, not a person who walked there and
  stands (the beams saw through that place before they came);
- **time to acquire**: the first lock on a target minus the first scan in which a target moves
  (faster than :data:`MOVING_SPEED`) in the acquisition gate and is visible (at least
  ``segmentation.min_points`` returns within :data:`TRUTH_RADIUS` of its pose);
- **held**: the share of the scans, from that first lock on, in which a target is visible in the
  gate and the lock is on a target;
- **error while locked** on a target: mean, 95th percentile and maximum distance to its pose;
- **id switches**: consecutive locked scans of one track whose object differs (one target then
  another, or a target then something else); a new track on the same target is not a switch.

The target's pose is its truth origin (a motion-capture body's origin need not be the centre of
its laser outline); the scorer reports the error as it is. No rclpy.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ..perception.free_space import free_ranges
from ..perception.leader_tracker import LeaderState

TRUTH_RADIUS = 0.30     # m, a lock within this of a target's pose is on the target (perception.scenarios)
STATIC_RADIUS = 0.30    # m, returns this close to a wrong lock's estimate are what it sits on
STATIC_TIME = 3.0       # s, ... and they are static structure when they stay put this long
STATIC_GAP = 0.5        # s, ... a run of scans with returns there may miss them this long (occlusion)
STAY_TOLERANCE = 0.05   # m, a return stays put while the scans hold one this close to it (noise, beam sampling)
THROUGH_MARGIN = 0.30   # m, ... and its place is structure when no scan of the recording sees this far past it
MOVING_SPEED = 0.10     # m/s, a target this fast (fitted over +-MOVING_WINDOW) moves
MOVING_WINDOW = 0.25    # s
OTHER = ''              # the object of a lock on no target


@dataclass(frozen=True)
class TruthTrack:
    """One target's poses: ``stamps`` (n,) [s] increasing, ``xy`` (n, 2) [m], in the pose frame."""

    name: str
    stamps: np.ndarray
    xy: np.ndarray

    def at(self, t):
        """Positions at the stamps ``t`` (array); NaN outside the recorded span."""
        t = np.asarray(t, dtype=float)
        x = np.interp(t, self.stamps, self.xy[:, 0])
        y = np.interp(t, self.stamps, self.xy[:, 1])
        out = (t < self.stamps[0]) | (t > self.stamps[-1])
        x[out] = y[out] = np.nan
        return np.column_stack([x, y])

    def speed(self, t):
        """Speed at the stamps ``t`` from the displacement over +-MOVING_WINDOW, within the recorded
        span [m/s] (NaN outside it)."""
        t = np.asarray(t, dtype=float)
        first, last = self.stamps[0], self.stamps[-1]
        ahead = np.clip(t + MOVING_WINDOW, first, last)
        behind = np.clip(t - MOVING_WINDOW, first, last)
        with np.errstate(invalid='ignore', divide='ignore'):
            speed = np.hypot(*(self.at(ahead) - self.at(behind)).T) / (ahead - behind)
        speed[(t < first) | (t > last) | ~(ahead > behind)] = np.nan
        return speed


@dataclass
class TruthScore:
    """The figures of :func:`score_leader` (see the module docstring); ``rows``: per scan
    (object locked: a target's name, :data:`OTHER` for something else, None when not locked;
    distance to the nearest target [m] or None; on static structure: True/False, None when the
    lock is on a target or there is none; a target visible in the gate)."""

    scans: int
    locked: int
    locked_on_truth: int
    locked_elsewhere: int
    static_locks: int
    eligible: int
    held: float
    time_to_acquire: float
    mean_error: float
    p95_error: float
    max_error: float
    id_switches: int
    tracks: int
    per_target: dict = field(default_factory=dict)
    rows: list = field(default_factory=list, repr=False)

    def summary(self):
        """The figures as a JSON-ready dict (NaN as None; errors in metres)."""
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v
        return {'scans': self.scans, 'locked': self.locked, 'locked_on_truth': self.locked_on_truth,
                'locked_elsewhere': self.locked_elsewhere, 'locked_on_static': self.static_locks,
                'eligible': self.eligible, 'held': clean(self.held),
                'time_to_acquire_s': clean(self.time_to_acquire),
                'mean_error_m': clean(self.mean_error), 'p95_error_m': clean(self.p95_error),
                'max_error_m': clean(self.max_error), 'id_switches': self.id_switches, 'tracks': self.tracks,
                'per_target': self.per_target}

    def line(self):
        """One human-readable line."""
        def f(v, fmt, scale=1.0):
            return '-' if not math.isfinite(v) else fmt % (v * scale)
        return ('%d scans: %d locked on the truth, %d on something else (%d on static structure); acquired %s s '
                'after a target first moved in the gate, held %s of %d eligible scans; error mean %s / p95 %s / '
                'max %s mm; %d id switch(es), %d track(s)'
                % (self.scans, self.locked_on_truth, self.locked_elsewhere, self.static_locks,
                   f(self.time_to_acquire, '%.2f'), f(self.held, '%.3f'), self.eligible,
                   f(self.mean_error, '%.0f', 1e3), f(self.p95_error, '%.0f', 1e3),
                   f(self.max_error, '%.0f', 1e3), self.id_switches, self.tracks))


def scan_points(ranges, angle_min, angle_increment, range_min, range_max, sensor_pose):
    """The valid returns of one scan as (n, 2) points in the pose frame, the sensor at
    ``sensor_pose`` = (x, y, yaw)."""
    r = np.asarray(ranges, dtype=float)
    ok = (r >= range_min) & (r <= range_max)           # NaN compares False
    a = angle_min + np.nonzero(ok)[0] * angle_increment + sensor_pose[2]
    rv = r[ok]
    return np.column_stack([sensor_pose[0] + rv * np.cos(a), sensor_pose[1] + rv * np.sin(a)])


def _in_gate(ego, xy, gate):
    """Is ``xy`` inside the acquisition gate of the robot at ``ego`` (base frame range, bearing)?"""
    dx, dy = xy[0] - ego[0], xy[1] - ego[1]
    c, s = math.cos(ego[2]), math.sin(ego[2])
    bx, by = c * dx + s * dy, -s * dx + c * dy
    return gate.min_range <= math.hypot(bx, by) <= gate.max_range and abs(math.atan2(by, bx)) <= gate.bearing_half_width


def _near(points, xy, radius):
    """Number of ``points`` within ``radius`` of ``xy``."""
    if not points.shape[0]:
        return 0
    d2 = (points[:, 0] - xy[0]) ** 2 + (points[:, 1] - xy[1]) ** 2
    return int(np.count_nonzero(d2 <= radius * radius))


def score_leader(stamps, ego_poses, estimates, points, truths, gate, min_points, scans=None):
    """Score a replay against the truth (module docstring).

    ``stamps`` (n,) [s]; ``ego_poses`` (n, 3) the robot's base pose per scan; ``estimates`` the
    tracker's :class:`.perception.leader_tracker.LeaderEstimate` per scan; ``points`` per scan its
    returns as (m, 2) points (:func:`scan_points`); ``truths`` a list of :class:`TruthTrack`;
    ``gate`` the acquisition gate (:class:`.perception.config.GateConfig`); ``min_points`` the
    returns that make a target visible; ``scans`` per scan ``(sensor pose (x, y, yaw), ranges,
    angle_min, angle_increment, range_min, range_max)`` for the seen-through test of static structure (without it,
    returns that stay put are static structure). Everything in the pose frame. Returns
    :class:`TruthScore`.
    """
    stamps = np.asarray(stamps, dtype=float)
    n = stamps.shape[0]
    names = [t.name for t in truths]
    at = np.stack([t.at(stamps) for t in truths]) if truths else np.zeros((0, n, 2))   # (k, n, 2)
    speed = np.stack([t.speed(stamps) for t in truths]) if truths else np.zeros((0, n))
    visible = np.zeros((len(truths), n), bool)
    in_gate = np.zeros((len(truths), n), bool)
    for k in range(len(truths)):
        for i in range(n):
            xy = at[k, i]
            if np.isfinite(xy[0]):
                visible[k, i] = _near(points[i], xy, TRUTH_RADIUS) >= min_points
                in_gate[k, i] = visible[k, i] and _in_gate(ego_poses[i], xy, gate)
    moving_in_gate = in_gate & (speed > MOVING_SPEED)

    objects, distances = [None] * n, [None] * n
    errors = []
    per_target = {name: {'locked': 0, 'errors': []} for name in names}
    for i, e in enumerate(estimates):
        if not (e.state == LeaderState.TRACKING and e.detected):
            continue
        ex, ey = e.position
        d = np.hypot(at[:, i, 0] - ex, at[:, i, 1] - ey) if truths else np.zeros(0)
        d = np.where(np.isfinite(d), d, np.inf)
        k = int(np.argmin(d)) if d.size else -1
        if k >= 0 and math.isfinite(d[k]):
            distances[i] = float(d[k])
        if k >= 0 and d[k] <= TRUTH_RADIUS:
            objects[i] = names[k]
            errors.append(float(d[k]))
            per_target[names[k]]['locked'] += 1
            per_target[names[k]]['errors'].append(float(d[k]))
        else:
            objects[i] = OTHER

    static = [None] * n
    through = None if scans is None else _SeenThrough(scans)
    for i in range(n):
        if objects[i] == OTHER:
            static[i] = _stays_put(i, stamps, points, estimates[i].position, at, through)

    first_move = np.nonzero(moving_in_gate.any(axis=0))[0]
    on_truth = [i for i in range(n) if objects[i] not in (None, OTHER)]
    time_to_acquire = math.nan
    held, eligible = math.nan, 0
    if first_move.size:
        later = [i for i in on_truth if i >= first_move[0]]
        if later:
            time_to_acquire = float(stamps[later[0]] - stamps[first_move[0]])
    visible_in_gate = in_gate.any(axis=0)
    if on_truth:
        start = on_truth[0]
        eligible_idx = [i for i in range(start, n) if visible_in_gate[i]]
        eligible = len(eligible_idx)
        if eligible:
            held = sum(1 for i in eligible_idx if objects[i] not in (None, OTHER)) / eligible

    switches, tracks, last = 0, set(), {}
    for i, e in enumerate(estimates):
        if objects[i] is None:
            continue
        tracks.add(e.track_id)
        if e.track_id in last and last[e.track_id] != objects[i]:
            switches += 1
        last[e.track_id] = objects[i]

    err = np.asarray(errors)
    for name, figures in per_target.items():
        values = np.asarray(figures.pop('errors'))
        figures['mean_error_m'] = float(values.mean()) if values.size else None
        figures['first_moves_in_gate_s'] = (float(stamps[np.nonzero(moving_in_gate[names.index(name)])[0][0]])
                                            if moving_in_gate[names.index(name)].any() else None)
    rows = list(zip(objects, distances, static, visible_in_gate.tolist()))
    locked_elsewhere = sum(1 for o in objects if o == OTHER)
    return TruthScore(
        scans=n, locked=len(on_truth) + locked_elsewhere, locked_on_truth=len(on_truth),
        locked_elsewhere=locked_elsewhere, static_locks=sum(1 for s in static if s),
        eligible=eligible, held=held, time_to_acquire=time_to_acquire,
        mean_error=float(err.mean()) if err.size else math.nan,
        p95_error=float(np.percentile(err, 95)) if err.size else math.nan,
        max_error=float(err.max()) if err.size else math.nan,
        id_switches=switches, tracks=len(tracks), per_target=per_target, rows=rows)


class _SeenThrough:
    """Every scan of a recording, for asking whether any of them saw through a point."""

    def __init__(self, scans):
        self.pose = np.array([s[0] for s in scans], dtype=float)            # (J, 3)
        self.angle_min = np.array([s[2] for s in scans], dtype=float)
        self.increment = np.array([s[3] for s in scans], dtype=float)
        width = max(len(s[1]) for s in scans)
        self.free = np.full((len(scans), width), -np.inf)
        for j, s in enumerate(scans):
            r = np.asarray(s[1], dtype=float)
            self.free[j, :r.shape[0]] = free_ranges(r, THROUGH_MARGIN, s[4], s[5])
        self.beams = np.array([len(s[1]) for s in scans])

    def any_scan(self, xy):
        """Per point of ``xy`` (m, 2): does some scan see through it?"""
        dx = xy[None, :, 0] - self.pose[:, 0, None]
        dy = xy[None, :, 1] - self.pose[:, 1, None]
        bearing = np.arctan2(dy, dx) - self.pose[:, 2, None] - self.angle_min[:, None]
        bearing = np.mod(bearing + math.pi, 2.0 * math.pi) - math.pi
        b = np.rint(bearing / self.increment[:, None]).astype(np.intp)
        full = self.increment * self.beams >= 2.0 * math.pi - 1e-6
        b = np.where(full[:, None], np.mod(b, self.beams[:, None]), b)
        inside = (b >= 0) & (b < self.beams[:, None])
        b = np.clip(b, 0, self.free.shape[1] - 1)
        free = np.take_along_axis(self.free, b, axis=1)
        return ((free > np.hypot(dx, dy)) & inside).any(axis=0)


def _stays_put(i, stamps, points, position, at, through=None):
    """Does the lock of scan ``i`` at ``position`` sit on returns that stay put? The returns of
    scan ``i`` within STATIC_RADIUS of it (none within TRUTH_RADIUS of a target) stay put when, for
    at least half of them, the scans hold a return within STAY_TOLERANCE of the same place over a
    run through scan ``i`` at least STATIC_TIME long, gaps of up to STATIC_GAP allowed."""
    def near(j, centre, radius):
        p = points[j]
        if not p.shape[0]:
            return p
        keep = (p[:, 0] - centre[0]) ** 2 + (p[:, 1] - centre[1]) ** 2 <= radius * radius
        for xy in at[:, j]:
            if np.isfinite(xy[0]):
                keep &= (p[:, 0] - xy[0]) ** 2 + (p[:, 1] - xy[1]) ** 2 > TRUTH_RADIUS ** 2
        return p[keep]

    own = near(i, position, STATIC_RADIUS)
    if not own.shape[0]:
        return False

    def held(j):
        """Per return of ``own``: does scan ``j`` hold a return within STAY_TOLERANCE of it?"""
        q = near(j, position, STATIC_RADIUS + STAY_TOLERANCE)
        if not q.shape[0]:
            return np.zeros(own.shape[0], bool)
        d2 = (own[:, None, 0] - q[None, :, 0]) ** 2 + (own[:, None, 1] - q[None, :, 1]) ** 2
        return d2.min(axis=1) <= STAY_TOLERANCE ** 2

    def reach(step):
        """Per return: the stamp of the last scan (in direction ``step``) of its run."""
        last = np.full(own.shape[0], stamps[i])
        j = i
        while 0 <= j + step < len(stamps):
            j += step
            alive = np.abs(stamps[j] - last) <= STATIC_GAP + 1e-9
            if not alive.any():
                break
            last = np.where(alive & held(j), stamps[j], last)
        return last

    put = reach(1) - reach(-1) >= STATIC_TIME
    if through is not None and put.any():
        put[put] = ~through.any_scan(own[put])
    return bool(np.count_nonzero(put) >= 0.5 * own.shape[0])
