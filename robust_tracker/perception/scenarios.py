"""A scenario suite with ground truth for the leader tracker (issue 11, item 5).

Each :class:`Scenario` describes a scene in the world frame over time: the ego robot's pose (its
odometry, exact), the leader's pose and shape (a Pioneer 2DX, a 0.4 x 0.2 m robot, or a walking
person seen at leg height as two legs), walls, static boxes and pillars, other movers (a person
crossing between the robots), times at which the leader is hidden, laser noise and dropouts.
:func:`run_scenario` ray-casts every scan with a caller-supplied ``cast`` function (the
simulator's :func:`robust_tracker.sim.laser.ray_distances`-based caster; this room may not import
``sim``), feeds :class:`.leader_tracker.LeaderTracker` and scores it against the ground truth
(:class:`ScenarioResult`). No rclpy.
"""
import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from .leader_tracker import LeaderState, LeaderTracker

# leader footprints: (length along heading, width across) [m]
PIONEER = (0.44, 0.38)
SMALL_ROBOT = (0.40, 0.20)
LEG_RADIUS = 0.06          # m
LEG_SPACING = 0.22         # m between the legs' centres, across the walking direction
STRIDE = 0.30              # m, a leg swings +-STRIDE / 2 along the walking direction
STRIDE_LENGTH = 0.60       # m walked per gait cycle
WRONG_TARGET = 0.30        # m, a lock farther than this from the leader's centre is on something else

# the real Neato Botvac's LaserScan layout (../shared/data/neato_comprobo24/SOURCE.md: 361 beams,
# 1 deg, 0.02-5 m, 5 Hz; mounted backwards, yaw pi, in /tf_static)
NEATO_LASER = dict(fov_deg=360.0, angular_resolution_deg=1.0, range_min=0.02, range_max=5.0,
                   range_noise_std=0.015, scan_rate=5.0, mount_x=-0.09, mount_y=0.0, mount_yaw_deg=180.0)

# the datmo recordings' LaserScan layout (../shared/data/leader_real/SOURCE.md: an RPLIDAR, 360 beams,
# 1 deg, 0.15-8 m, ~12 Hz; mounted 0.1 m behind the centre); its range noise is not known (assumed 1 cm)
RPLIDAR_LASER = dict(fov_deg=360.0, angular_resolution_deg=1.0, range_min=0.15, range_max=8.0,
                     range_noise_std=0.01, scan_rate=12.0, mount_x=-0.10, mount_y=0.0, mount_yaw_deg=0.0)


def _no_movers(t):
    return (), ()


def _never(t):
    return False


@dataclass(frozen=True)
class Scenario:
    """One scene. ``ego``/``leader``: t [s] -> (x, y, heading) in the world (= odometry) frame;
    ``leader`` None for a scene without a leader. ``shape``: 'pioneer', 'small_robot' or 'person'.
    ``movers``: t -> (boxes, circles) of other moving objects; ``hidden``: t -> True while the leader
    is removed from the scene (an occlusion the tracker must bridge). ``dropout``: probability that a
    return is lost (reported +inf, as the Neato's dark-surface dropouts); ``laser``: 'sick' (the
    packaged config/laser.yaml), 'neato' (:data:`NEATO_LASER`) or 'rplidar' (:data:`RPLIDAR_LASER`)."""

    name: str
    description: str
    duration: float
    ego: Callable
    leader: Optional[Callable] = None
    shape: str = 'pioneer'
    walls: tuple = ()
    boxes: tuple = ()
    circles: tuple = ()
    movers: Callable = _no_movers
    hidden: Callable = _never
    dropout: float = 0.0
    laser: str = 'sick'
    config_profile: Optional[str] = None


@dataclass
class ScenarioResult:
    """Scores of one run (see :func:`run_scenario`).

    ``eligible``: scans in which the leader is in the gate (range and bearing in the base frame) and
    visible (at least ``segmentation.min_points`` beams hit it); ``lock_rate``: share of the eligible
    scans, from the first correct lock on, with a measured lock on the leader (TRACKING, a cluster
    associated, within :data:`WRONG_TARGET` of its centre); ``mean_error``/``p95_error``: position
    error of those locked scans [m]; ``wrong_target``: detected scans locked farther than
    :data:`WRONG_TARGET` from the leader (every lock when there is no leader); ``static_locks``: the
    wrong-target scans that are not within :data:`WRONG_TARGET` of any mover either;
    ``time_to_acquire``: first correct lock minus the first eligible scan in which the leader has
    started moving [s] (a leader standing still cannot be told from furniture);
    ``time_to_lost``: LOST minus the last scan the leader was visible [s], for scenes where it stays
    unseen to the end.
    """

    name: str
    scans: int
    eligible: int
    lock_rate: float
    mean_error: float
    p95_error: float
    wrong_target: int
    static_locks: int
    time_to_acquire: Optional[float]
    time_to_lost: Optional[float]
    errors: np.ndarray = field(repr=False, default=None)

    def row(self):
        """The result as a table row (strings)."""
        def f(v, fmt):
            return '-' if v is None or (isinstance(v, float) and math.isnan(v)) else fmt % v
        return [self.name, str(self.scans), str(self.eligible), f(self.lock_rate, '%.3f'),
                f(1e3 * self.mean_error, '%.0f'), f(1e3 * self.p95_error, '%.0f'), str(self.wrong_target),
                str(self.static_locks), f(self.time_to_acquire, '%.2f'), f(self.time_to_lost, '%.2f')]


TABLE_HEADER = ['scenario', 'scans', 'eligible', 'lock rate', 'mean err mm', 'p95 err mm', 'wrong-target',
                'static locks', 'acquire s', 'lost s']


def leader_obstacles(shape, pose, walked):
    """(boxes, circles) of the leader at ``pose`` = (x, y, heading) after walking ``walked`` metres."""
    x, y, h = pose
    if shape == 'pioneer':
        return [(x, y, h, PIONEER[0], PIONEER[1])], []
    if shape == 'small_robot':
        return [(x, y, h, SMALL_ROBOT[0], SMALL_ROBOT[1])], []
    if shape == 'person':
        c, s = math.cos(h), math.sin(h)
        swing = 0.5 * STRIDE * math.sin(2.0 * math.pi * walked / STRIDE_LENGTH)
        legs = []
        for side, along in ((1.0, swing), (-1.0, -swing)):
            across = side * 0.5 * LEG_SPACING
            legs.append((x + c * along - s * across, y + s * along + c * across, LEG_RADIUS))
        return [], legs
    raise ValueError('unknown leader shape %r' % (shape,))


def person_legs(pose, walked):
    """Leg circles of a walking person (for movers)."""
    return leader_obstacles('person', pose, walked)[1]


def run_scenario(scenario, config, laser, cast, seed=0, tracker=None):
    """Run the tracker over one scenario and score it against the ground truth.

    ``laser``: a :class:`robust_tracker.sim.laser.LaserConfig` (beam layout, noise, rate, mount);
    ``cast(sensor_pose, laser, circles, boxes, segments)`` -> exact ranges (no noise, +inf for no
    return) of one scan, e.g. ``robust_tracker.sim.laser.simulate_scan`` with ``rng=None``. Noise
    of ``laser.range_noise_std`` and the scenario's dropouts are added here (seeded), returns
    beyond ``range_max`` become +inf. Returns ``(ScenarioResult, history)`` with ``history`` a list
    of (t, true leader pose or None, LeaderEstimate, eligible).
    """
    rng = np.random.default_rng(seed)
    tracker = tracker or LeaderTracker(config, laser_mount=laser.mount)
    dt = 1.0 / laser.scan_rate
    gate = config.gate
    history = []
    walked, last_pose = 0.0, None
    first_eligible = first_lock = last_visible = lost_at = None
    errors, wrong, static = [], 0, 0
    eligible_after_lock = locked_after_lock = 0
    eligible_total = 0
    for k in range(int(round(scenario.duration / dt))):
        t = k * dt
        ego = scenario.ego(t)
        sensor = laser.sensor_pose(ego)
        mover_boxes, mover_circles = scenario.movers(t)
        boxes = list(scenario.boxes) + list(mover_boxes)
        circles = list(scenario.circles) + list(mover_circles)
        pose = scenario.leader(t) if scenario.leader is not None else None
        if pose is not None and last_pose is not None:
            walked += math.hypot(pose[0] - last_pose[0], pose[1] - last_pose[1])
        last_pose = pose
        exact_without = cast(sensor, laser, circles, boxes, scenario.walls)
        exact = exact_without
        visible = False
        if pose is not None and not scenario.hidden(t):
            lb, lc = leader_obstacles(scenario.shape, pose, walked)
            exact = cast(sensor, laser, circles + lc, boxes + lb, scenario.walls)
            visible = int(np.sum(exact < exact_without - 1e-6)) >= config.segmentation.min_points
        ranges = exact.copy()
        hit = np.isfinite(ranges)
        ranges[hit] += rng.normal(0.0, laser.range_noise_std, size=int(hit.sum()))
        if scenario.dropout > 0.0:
            ranges[rng.random(ranges.shape[0]) < scenario.dropout] = np.inf
        ranges[~(ranges <= laser.range_max)] = np.inf
        estimate = tracker.update(t, ego, ranges, laser.angle_min, laser.angle_increment, laser.range_min,
                                  laser.range_max, laser.angle_max)
        eligible = False
        if pose is not None and visible:
            last_visible = t
            dx, dy = pose[0] - ego[0], pose[1] - ego[1]
            c, s = math.cos(ego[2]), math.sin(ego[2])
            bx, by = c * dx + s * dy, -s * dx + c * dy
            eligible = (gate.min_range <= math.hypot(bx, by) <= gate.max_range
                        and abs(math.atan2(by, bx)) <= gate.bearing_half_width)
        if eligible:
            eligible_total += 1
            if first_eligible is None and walked > 0.0:
                first_eligible = t
        locked = estimate.state == LeaderState.TRACKING and estimate.detected
        correct = False
        if locked:
            ex, ey = estimate.position
            err = math.hypot(ex - pose[0], ey - pose[1]) if pose is not None else math.inf
            if err <= WRONG_TARGET:
                correct = True
                errors.append(err)
                if first_lock is None:
                    first_lock = t
            else:
                wrong += 1
                movers = [(b[0], b[1]) for b in mover_boxes] + [(c_[0], c_[1]) for c_ in mover_circles]
                if not any(math.hypot(ex - mx, ey - my) <= WRONG_TARGET + 0.2 for mx, my in movers):
                    static += 1
        if estimate.event is not None and estimate.event.current == LeaderState.LOST:
            lost_at = t
        if first_lock is not None and eligible:
            eligible_after_lock += 1
            locked_after_lock += int(correct)
        history.append((t, pose, estimate, eligible))
    errors = np.asarray(errors)
    time_to_lost = None
    if scenario.leader is not None and last_visible is not None and last_visible < history[-1][0] - 1e-9:
        if lost_at is not None and lost_at > last_visible:
            time_to_lost = lost_at - last_visible
        elif lost_at is None:
            time_to_lost = math.nan            # never declared lost
    result = ScenarioResult(
        name=scenario.name, scans=len(history), eligible=eligible_total,
        lock_rate=(locked_after_lock / eligible_after_lock) if eligible_after_lock else math.nan,
        mean_error=float(errors.mean()) if errors.size else math.nan,
        p95_error=float(np.percentile(errors, 95)) if errors.size else math.nan,
        wrong_target=wrong, static_locks=static,
        time_to_acquire=None if first_lock is None or first_eligible is None else first_lock - first_eligible,
        time_to_lost=time_to_lost, errors=errors)
    return result, history


# ---------------------------------------------------------------------------------------------
# the suite
# ---------------------------------------------------------------------------------------------
def _room(x0, y0, x1, y1):
    return ((x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0))


class _Path:
    """A path given by waypoints, sampled by arc length (heading along it)."""

    def __init__(self, points):
        pts = np.asarray(points, dtype=float)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        self.pts, self.arc = pts, np.concatenate(([0.0], np.cumsum(seg)))

    def __call__(self, s):
        s = min(max(s, 0.0), self.arc[-1])
        j = min(int(np.searchsorted(self.arc, s, side='right')) - 1, len(self.pts) - 2)
        u = (s - self.arc[j]) / max(self.arc[j + 1] - self.arc[j], 1e-12)
        a, b = self.pts[j], self.pts[j + 1]
        return (float(a[0] + u * (b[0] - a[0])), float(a[1] + u * (b[1] - a[1])),
                math.atan2(b[1] - a[1], b[0] - a[0]))


def _smooth_curve(fn, t0, t1, n=2000):
    return _Path([fn(t) for t in np.linspace(t0, t1, n)])


def _follow(path, speed_s, gap):
    """(leader, ego): the leader at arc length ``gap + s(t)`` on ``path``, the ego at ``s(t)``, i.e.
    ``gap`` m behind it along the same path (ego's odometry = ground truth). At the path's end the
    leader stops and the ego stops ``gap`` behind it (it does not drive on into the leader)."""
    end = path.arc[-1] - gap
    return (lambda t: path(gap + speed_s(t))), (lambda t: path(min(speed_s(t), end)))


def _ramp(v, start=0.0, stop=None, resume=None):
    """Arc length of a leader at speed v that starts at ``start`` s, stops at ``stop`` s and goes on
    at ``resume`` s."""
    def s(t):
        if t < start:
            return 0.0
        if stop is None or t < stop:
            return v * (t - start)
        if resume is None or t < resume:
            return v * (stop - start)
        return v * (stop - start) + v * (t - resume)
    return s


def default_suite():
    """The scenarios of issue 11, item 5 (names are stable; :func:`run_scenario` scores them)."""
    room = _room(-2.0, -3.0, 12.0, 3.0)
    suite = []

    # ego driving along walls and through a corridor, no leader: must never acquire
    corridor = (( -1.0, 0.9, 10.0, 0.9), (-1.0, -0.9, 6.0, -0.9), (6.0, -0.9, 6.0, -3.0), (7.2, -0.9, 10.0, -0.9),
                (7.2, -0.9, 7.2, -3.0), (10.0, 0.9, 10.0, -0.9))
    ego_corridor = _smooth_curve(lambda u: (u, 0.15 * math.sin(0.8 * u)), 0.0, 5.6)
    ego_turn = _Path([(0.0, 0.0), (6.2, 0.0), (6.6, -0.5), (6.6, -2.5)])
    suite.append(Scenario('corridor_no_leader', 'ego weaves 0.3 m/s down a 1.8 m corridor with a side exit, '
                          'no leader', 18.0, ego=lambda t: ego_corridor(0.3 * t), walls=corridor + room,
                          boxes=((3.0, 0.6, 0.0, 0.45, 0.3),)))
    suite.append(Scenario('corridor_turn_no_leader', 'ego drives 0.4 m/s along the corridor and turns into the '
                          'side exit, no leader', 20.0, ego=lambda t: ego_turn(0.4 * t), walls=corridor + room))
    walls_lab = room + ((4.0, 1.2, 9.0, 1.2),)
    ego_walls = _Path([(0.0, 0.0), (8.0, 0.0), (8.0, -2.0), (2.0, -2.0)])
    suite.append(Scenario('walls_box_no_leader', 'ego drives a lap 0.8-2 m from walls, a 0.45 x 0.3 m box and a '
                          'pillar, no leader', 40.0, ego=lambda t: ego_walls(0.4 * t), walls=walls_lab,
                          boxes=((5.0, -1.0, 0.3, 0.45, 0.3),), circles=((3.0, -0.9, 0.15),)))

    # a leader passing close to a box and a pillar (10 cm gaps), the ego following 1.2 m behind
    straight = _Path([(0.0, 0.0), (11.0, 0.0)])
    lead, ego = _follow(straight, _ramp(0.4, start=1.0), 1.4)
    box_y = PIONEER[1] / 2 + 0.10 + 0.15
    suite.append(Scenario('box_and_pillar', 'Pioneer leader at 0.4 m/s passes 0.10 m from a 0.45 x 0.3 m box and '
                          'a 0.15 m pillar, ego follows 1.4 m behind', 26.0, ego=ego, leader=lead, walls=room,
                          boxes=((4.0, box_y, 0.0, 0.45, 0.3),), circles=((6.5, -(PIONEER[1] / 2 + 0.10 + 0.15), 0.15),)))

    # a leader that stops for 5 s and goes on (ego stops behind it)
    lead, ego = _follow(straight, _ramp(0.4, start=1.0, stop=9.0, resume=14.0), 1.4)
    suite.append(Scenario('stop_and_go', 'Pioneer leader stops 5 s (t = 9-14 s) and goes on', 24.0, ego=ego,
                          leader=lead, walls=room))

    # a second mover crossing between the robots
    lead, ego = _follow(straight, _ramp(0.35, start=1.0), 1.6)

    def crossing(t):
        legs = []
        for t_cross, direction in ((7.0, 1.0), (13.0, -1.0)):
            y = direction * (-2.0 + 1.0 * (t - t_cross + 2.0))
            if -2.5 < y < 2.5:
                x = ego(t_cross)[0] + 0.8
                legs += person_legs((x, y, direction * math.pi / 2), 1.0 * t)
        return (), legs
    suite.append(Scenario('crossing_person', 'a person walks 1 m/s across between the robots, twice', 20.0, ego=ego,
                          leader=lead, walls=room, movers=crossing))

    # short occlusions
    lead, ego = _follow(_smooth_curve(lambda u: (u, 0.8 * math.sin(0.5 * u)), 0.0, 11.0), _ramp(0.4, start=1.0), 1.4)
    suite.append(Scenario('short_occlusions', 'leader hidden 0.6 s at t = 8 s and 0.9 s at t = 14 s', 22.0, ego=ego,
                          leader=lead, walls=room, hidden=lambda t: 8.0 <= t < 8.6 or 14.0 <= t < 14.9))

    # the leader leaves the field of view: turns off and drives away behind a wall
    away = _Path([(0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (-1.0, 2.0)])
    lead_away = lambda t: away(_ramp(0.5, start=1.0)(t))   # noqa: E731
    suite.append(Scenario('leaves_view', 'leader drives 4 m ahead, turns left through a door and on behind a wall; ego stays',
                          22.0, ego=lambda t: (0.0, 0.0, 0.0), leader=lead_away,
                          walls=((-2.0, -3.0, 12.0, -3.0), (-2.0, 3.0, 12.0, 3.0), (-2.0, -3.0, -2.0, 3.0),
                                 (12.0, -3.0, 12.0, 3.0), (-2.0, 1.0, 3.7, 1.0), (4.3, 1.0, 12.0, 1.0))))

    # the box capture, forced: the leader vanishes (removed from the scene) 0.3 m before a
    # box it hid from view; the growing occlusion gate takes the box, and demotion must end that
    # within static_demote_time (its static locks are bounded, not zero), after which the box is
    # learnt and never acquired
    suite.append(Scenario('leader_vanishes_at_box', 'Pioneer leader drives up to a 0.3 m box hidden behind it and '
                          'vanishes at t = 6 s (forced capture: demotion bounds it)', 14.0, ego=lambda t: (0.0, 0.0, 0.0),
                          leader=lambda t: (1.5 + 0.4 * min(max(t - 1.0, 0.0), 5.0), 0.0, 0.0), walls=room,
                          boxes=((3.95, 0.0, 0.0, 0.3, 0.3),), hidden=lambda t: t >= 6.0))

    # leader sizes on a curvy path (sides seen in the turns)
    eight = _smooth_curve(lambda u: (4.0 + 2.5 * math.sin(u), 1.2 * math.sin(2.0 * u)), 0.0, 2.0 * math.pi)
    for shape in ('pioneer', 'small_robot', 'person'):
        lead, ego = _follow(eight, _ramp(0.35, start=1.0), 1.3)
        suite.append(Scenario('figure_eight_%s' % shape, '%s leader on a 5 x 2.4 m figure-eight, ego follows 1.3 m '
                              'behind on its track' % shape.replace('_', ' '), 40.0, ego=ego, leader=lead,
                              shape=shape, walls=room))

    # Neato-like laser: 360 deg, 5 Hz, 1.5 cm noise, 10 % dropouts, a person walking ahead
    lead, ego = _follow(_smooth_curve(lambda u: (u, 0.6 * math.sin(0.7 * u)), 0.0, 9.0), _ramp(0.4, start=1.0), 1.0)
    suite.append(Scenario('neato_person_dropouts', 'Neato-like 360 deg laser, 5 Hz, 1.5 cm noise, 10 % dropouts; a '
                          'person walks ahead in a room with a box', 24.0, ego=ego, leader=lead, shape='person',
                          walls=room, boxes=((5.0, 1.3, 0.0, 0.45, 0.3),), dropout=0.10, laser='neato'))
    return suite


#: where the crossing person passes the leader's path: metres ahead of the leader when they meet
CROSSING_PLACES = {'in_front': -0.7, 'through': 0.0, 'behind': 0.7}


def crossing_scenario(place, crosser_speed, leader_speed=0.5, gap=1.5, meet_time=9.0, angle=90.0,
                      crosser='person', shape='person'):
    """A ``shape`` leader ('person' or 'pioneer') drives ``leader_speed`` [m/s] along a straight line,
    the ego following ``gap`` m behind on its track; a ``crosser`` ('person' or 'pioneer') drives
    ``crosser_speed`` [m/s] across it at ``angle`` [deg] to the leader's heading (90: square, from
    its right) and meets the leader's path at ``meet_time`` s, ``CROSSING_PLACES[place]`` m ahead of
    where the leader then is: between the robots, through the leader, or beyond it. The crosser is
    in the room only within 2.5 m of the line (it comes in after the leader has been acquired)."""
    line = _Path([(0.0, 0.0), (16.0, 0.0)])
    lead, ego = _follow(line, _ramp(leader_speed, start=1.0), gap)
    x_meet = lead(meet_time)[0] + CROSSING_PLACES[place]
    heading = math.radians(angle)
    c, s = math.cos(heading), math.sin(heading)

    def movers(t):
        d = crosser_speed * (t - meet_time)
        y = d * s
        if -2.5 < y < 2.5:
            return leader_obstacles(crosser, (x_meet + d * c, y, heading), crosser_speed * t)
        return (), ()
    name = 'crossing_%s_%.1f_%.1f' % (place, crosser_speed, leader_speed)
    if (angle, crosser, shape) != (90.0, 'person', 'person'):
        name += '_%s_%s_%.0f' % (shape, crosser, angle)
    return Scenario(name, 'a %s leader drives %.1f m/s, a %s crosses %s it at %.1f m/s, %.0f deg'
                    % (shape, leader_speed, crosser, place.replace('_', ' '), crosser_speed, angle),
                    meet_time + 9.0, ego=ego, leader=lead, shape=shape, walls=_room(-2.0, -4.0, 18.0, 4.0),
                    movers=movers)


def crossing_suite(leader_speeds=(0.5,), crosser_speeds=(0.5, 0.8, 1.2)):
    """The crossings of issue 25: a person crossing in front of, through and behind a walking
    leader, at several speeds (:func:`crossing_scenario`)."""
    return [crossing_scenario(place, v, leader_speed=u) for u in leader_speeds for place in CROSSING_PLACES
            for v in crosser_speeds]


def _lane_change(y0, y1, x_change, speed, x0):
    """t -> pose of a vehicle driving ``speed`` [m/s] along +x from ``x0`` in the lane ``y0``, moving
    over to the lane ``y1`` on the 1.5 m centred at ``x_change`` (a half-cosine)."""
    def pose(t):
        x = x0 + speed * t
        u = min(max((x - x_change + 0.75) / 1.5, 0.0), 1.0)
        slope = (y1 - y0) * 0.5 * math.pi * math.sin(math.pi * u) / 1.5 if 0.0 < u < 1.0 else 0.0
        return (x, y0 + (y1 - y0) * (0.5 - 0.5 * math.cos(math.pi * u)), math.atan(slope))
    return pose


#: (ego speed, other vehicle's speed) [m/s] of :func:`vehicle_suite`
VEHICLE_SPEEDS = ((0.3, 0.6), (0.5, 1.0), (0.4, 1.2))


def vehicle_suite(shape='pioneer', dropout=0.0, speeds=VEHICLE_SPEEDS):
    """Vehicles driving with the ego robot down a 6 m wide hall with furniture beside the lanes, seen
    by an RPLIDAR-like 360 deg laser (:data:`RPLIDAR_LASER`) with ``dropout`` (a dark body and
    grazing walls return little): the overtakes, the parallel drive and the car pulling away of
    recordings like datmo's. Per (ego speed, faster speed) of ``speeds``:

    * ``overtaken``: the leader comes from 1.5 m behind in the lane 0.7 m left, passes the ego and
      cuts in 1.5 m ahead of it, then drives on out of range;
    * ``pulls_away``: the leader starts 2 m ahead, changes to the left lane and drives away, out of
      the tracking range (``tracker.track_max_range``);
    * ``ego_overtakes``: the ego, at the faster speed, passes the leader, which started 2 m ahead at
      the slower one and moved to the left lane;
    * ``parallel``: the leader 1.5 m ahead and a second vehicle of the same kind 0.6 m beside it,
      0.3 m behind, at the ego's speed (either is a vehicle ahead)."""
    hall = _room(-3.0, -3.0, 22.0, 3.0)
    furniture = ((6.0, 2.2, 0.0, 0.6, 0.4), (11.0, -2.3, 0.3, 0.5, 0.5), (15.0, 2.0, 0.0, 0.45, 0.3))
    size = {'pioneer': PIONEER, 'small_robot': SMALL_ROBOT}[shape]
    suite = []
    for slow, fast in speeds:
        def scene(name, duration, ego_speed, leader, movers=_no_movers):
            return Scenario('%s_%.1f_%.1f' % (name, slow, fast), '', duration,
                            ego=lambda t, v=ego_speed: (v * t, 0.0, 0.0), leader=leader, shape=shape,
                            walls=hall, boxes=furniture, movers=movers, dropout=dropout, laser='rplidar')
        cut_in = -1.5 + fast * 3.0 / (fast - slow)          # where the leader is 1.5 m ahead of the ego
        suite.append(scene('overtaken', min(18.0, 18.0 / fast), slow, _lane_change(0.7, 0.0, cut_in, fast, -1.5)))
        suite.append(scene('pulls_away', min(18.0, 18.0 / fast), slow,
                           _lane_change(0.0, 0.7, 2.5 + 2.0 * fast, fast, 2.0)))
        suite.append(scene('ego_overtakes', min(18.0, 18.0 / fast), fast, _lane_change(0.0, 0.8, 3.0, slow, 2.0)))
        suite.append(scene('parallel', min(18.0, 18.0 / slow), slow, lambda t, v=slow: (1.5 + v * t, 0.0, 0.0),
                           movers=lambda t, v=slow: ([(1.2 + v * t, 0.6, 0.0) + size], [])))
    return suite


def format_table(results):
    """The results as a Markdown table."""
    lines = ['| ' + ' | '.join(TABLE_HEADER) + ' |', '|' + '---|' * len(TABLE_HEADER)]
    lines += ['| ' + ' | '.join(r.row()) + ' |' for r in results]
    return '\n'.join(lines)
