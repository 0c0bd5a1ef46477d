"""leader_follower_node: the follower's reference from its own laser (seed paper Sect. 6.1, Fig. 13).

The paper's follower must "follow a leader, keeping a predetermined distance", the relative
position of the leader being obtained through a laser; the same H-infinity tracker then tracks
that reference. This node is the glue: it runs :class:`~robust_tracker.perception.LeaderTracker`
on every scan (with the odometry pose at the scan's stamp), feeds
:class:`~robust_tracker.perception.BreadcrumbReference`, and publishes the result as a
``nav_msgs/Path`` that ``tracker_node`` follows (its ``path`` remapped to ``leader_reference``).

Topics (relative names)
  ``scan`` (sub, sensor_msgs/LaserScan, sensor-data QoS): the follower's laser, mounted as in
           ``laser_file`` (no tf2 here).
  ``odom`` (sub, nav_msgs/Odometry, sensor-data QoS): the follower's odometry; poses are buffered
           and interpolated to each scan's stamp. A scan with no odometry within ``odom_timeout``
           of its stamp is skipped (throttled warning).
  ``leader_reference`` (pub, nav_msgs/Path, reliable + transient-local, depth 1, frame = the
           odometry's): a short *timed* path, see :func:`timed_reference`: the leader's own track
           from the point ``follow_distance`` behind the leader (``distance_mode``) onwards, timed at the
           leader's estimated speed over ``reference_horizon`` seconds, so the tracker gets both
           the reference point and its feed-forward velocities (eq. (54) at n and n+1); a standing
           reference when the follower holds. An **empty path** (the tracker's stop) once the
           leader is LOST (unseen for ``lost_timeout``) or scans stop coming; logged once.
  ``leader_distance`` (pub, std_msgs/Float64): Euclidean leader-follower distance [m] of the
           estimate (the "relative distance" of Fig. 13b; bag_report reads this topic).
  ``leader_pose`` (pub, geometry_msgs/PointStamped): the tracked leader's centre in the odom frame.
  ``follow_gap`` (pub, std_msgs/Float64): the gap [m] the reference keeps (follow_distance, or a
           time headway's, :class:`~robust_tracker.perception.follow_reference.FollowGap`).
  ``predecessor/odom`` (sub, nav_msgs/Odometry, sensor-data QoS) and ``predecessor/cmd_vel`` (sub,
           geometry_msgs/Twist), only while ``cooperative``: the robot ahead's own odometry and
           command in a convoy (remapped to it by launch/convoy_sim.launch.py); its speed and
           acceleration feed the reference forward, the laser still sets the gap and the heading;
           stale, out-of-order, NaN or laser-inconsistent data are not used (fallback), docs/convoy.md.
  ``/diagnostics`` (pub, diagnostic_msgs/DiagnosticArray, absolute as diagnostic_updater): one
           status "robust_tracker: <namespace/>leader_follower_node" every second and on every lock
           change: lock state (SEARCHING / TRACKING / OCCLUDED / LOST), track id and age, time
           since the last detection, processed scans per second, scan age, skipped scans, leader
           distance, the convoy mode (cooperative / laser-only / fallback) and why, the gap, the
           predecessor data's age and offset; levels by config/diagnostics.yaml
           (:mod:`robust_tracker.nodes.diagnostics`), WARN in fallback.

Parameters (descriptors with ranges, validated in an on-set callback, settable at run time)
  ``config_file`` ('' = config/leader_follower.yaml), ``config_profile`` ('' or e.g. ``person``),
  ``laser_file`` ('' = config/laser.yaml, the mounting pose), ``follow_distance`` (m, 0 = the
  YAML's ``reference.follow_distance``), ``lost_timeout`` (s, 0 = the YAML's
  ``tracker.lost_timeout``), ``odom_timeout`` (s), ``scan_latency`` (s, the pose is looked up at
  ``stamp - scan_latency``; ``leader_replay --scan-latency auto`` measures it), ``reference_rate``
  (Hz, 0 = every scan),
  ``reference_horizon`` (s), ``distance_mode`` (``euclidean``, the paper's Fig. 13b
  straight-line distance, or ``along_track``), ``identity_jump`` (m), ``diagnostics_file`` ('' =
  config/diagnostics.yaml), ``hardware_id`` (of the diagnostics status, '' = the node's full name),
  ``cooperative`` (bool), ``spacing_policy`` (``constant`` or ``time_headway``), ``time_headway``
  (s, 0 = the YAML's ``reference.fallback_time_headway``), ``predecessor_timeout`` (s),
  ``predecessor_max_offset`` (m), ``robot_file`` ('' = config/pioneer2dx.yaml: the predecessor's
  velocity lag and acceleration limit).

A change of scan geometry (beam count, angles, range limits) at any time, also while searching,
re-initialises the detection for the new geometry (one log line). A leader identity switch (a new
track without a loss, or an estimate jumping ``identity_jump`` from its prediction) is logged
as a warning; the perception decides the lock, this node only reports it.

Every leader state change (SEARCHING -> TRACKING -> OCCLUDED -> LOST) is logged once; steady
state is quiet. Bad scans (wrong beam count, malformed fields, stamps going backwards) are
skipped with a throttled warning; NaN ranges are ignored beams.
"""
from .shutdown import QuietImports, run
_IMPORTS = QuietImports(__name__, 'leader_follower_node')   # a signal during the imports below: exit 0

import dataclasses  # noqa: E402
import math  # noqa: E402

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, Twist  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor,  # noqa: E402
                                SetParametersResult)
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.exceptions import (InvalidParameterTypeException,  # noqa: E402
                              InvalidParameterValueException)
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from ..config import ConfigError  # noqa: E402
from ..sim.laser import load_laser_config  # noqa: E402
from ..sim.robot import load_robot_limits  # noqa: E402
from ..perception.config import DetectionInputError, load_leader_follower_config  # noqa: E402
from ..perception.follow_reference import (SPACING_POLICIES, BreadcrumbReference,  # noqa: E402
                                           ConvoyFollower, LeaderSpeedTrend, PoseBuffer,
                                           gap_profile, horizon_times, point_at_distance,
                                           predicted_travel)
from ..perception.leader_tracker import LeaderTracker  # noqa: E402
from .conversions import (pose_from_odometry, seconds_to_stamp, stamp_to_seconds,  # noqa: E402
                          trajectory_to_path)
from . import diagnostics  # noqa: E402
from ..reference.trajectories import Trajectory  # noqa: E402
_IMPORTS.done()

NODE_NAME = 'leader_follower_node'
# the same profile as tracker_node's path subscription (reliable + transient-local, depth 1)
PATH_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
ODOM_BUFFER_S = 2.0          # s of odometry kept for interpolation to scan stamps
REFERENCE_STEP = 0.1         # s between the poses of the timed reference
STANDING_LENGTH = 1e-3       # m, length of a "standing" reference (a Trajectory needs length > 0)
CLOCK_JUMP_S = 1.0           # s, a scan this much older than the previous one restarts tracking
_WARN_PERIOD_S = 2.0         # s, throttle of repeated warnings


class FollowerInputError(ValueError):
    """A pose buffer query, polyline or reference request of this node is unusable."""


# ---------------------------------------------------------------------------------------------
# pure helpers (no ROS graph): unit-tested in test/test_leader_follower_node.py
# ---------------------------------------------------------------------------------------------
def _arc(points):
    return np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))))


def _point_at(points, arc, s):
    s = min(max(float(s), 0.0), float(arc[-1]))
    j = min(max(int(np.searchsorted(arc, s, side='right')) - 1, 0), len(points) - 2)
    seg = arc[j + 1] - arc[j]
    u = 0.0 if seg <= 0.0 else (s - arc[j]) / seg
    return points[j] + u * (points[j + 1] - points[j])


def _poses_along(points, arc, s, smoothing):
    """``(x, y, theta)`` of the polyline ``points`` (cumulative ``arc``) at the arc coordinates
    ``s``; each heading is the direction of the chord between the points ``smoothing`` [m] behind
    and ahead (centred: the tangent on a curve, where the raw crumb polyline kinks at every
    crumb), which keeps the feed-forward turn rate w_r smooth."""
    xy = np.array([_point_at(points, arc, si) for si in s])
    chord = (np.array([_point_at(points, arc, si + smoothing) for si in s])
             - np.array([_point_at(points, arc, si - smoothing) for si in s]))
    return xy[:, 0], xy[:, 1], np.arctan2(chord[:, 1], chord[:, 0])


def leader_track(crumbs, leader_xy):
    """The leader's track as an (n, 2) polyline ending at the leader, the way
    :class:`BreadcrumbReference` sees it: its ``crumbs`` (oldest first) extended by the leader
    position when it lies beyond the last crumb, or ended at the leader's projection on the last
    segment when it lies behind it (a stopped leader's jitter never folds the track back)."""
    pts = np.asarray(crumbs, dtype=float).reshape(-1, 2)
    lead = np.asarray(leader_xy, dtype=float).reshape(2)
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(lead))):
        raise FollowerInputError('leader_track: crumbs and leader position must be finite')
    if pts.shape[0] == 0:
        return lead[None, :]
    if pts.shape[0] >= 2:
        d = pts[-1] - pts[-2]
        length2 = float(d @ d)
        if length2 > 0.0:
            u = float((lead - pts[-2]) @ d) / length2
            if u <= 1.0:
                return np.vstack([pts[:-1], (pts[-2] + max(u, 0.0) * d)[None, :]])
    if float(np.hypot(*(lead - pts[-1]))) > 1e-9:
        pts = np.vstack([pts, lead[None, :]])
    return pts


def timed_reference(track, arc_gap, speed, horizon, step=REFERENCE_STEP, heading=0.0,
                    smoothing=0.2, acceleration=0.0, max_speed=math.inf, gap_change=None):
    """The follower's timed reference along the leader's ``track`` (from :func:`leader_track`).

    Starts at the reference point, ``arc_gap`` [m] of track behind its end (the leader), and
    advances along the track at ``speed`` [m/s] (the leader's: the point a fixed arc length
    behind a leader moving at that speed moves along its track at the same speed), changing at
    the leader's ``acceleration`` [m/s^2] within [0, ``max_speed``] (:func:`predicted_travel`), over
    ``horizon`` [s] in steps of ``step``, never beyond the leader. Returns ``(t, x, y, theta)``
    arrays with t from 0. Each heading is the direction of the chord between the track points
    ``smoothing`` [m] behind and ahead (centred, so it is the tangent on a curve; the raw crumb
    polyline kinks at every crumb), which keeps the feed-forward turn rate w_r smooth. A
    standing reference (speed 0: the follower holds) is a :data:`STANDING_LENGTH` segment along
    the track (along ``heading`` when the track has no length ahead), as a timed Trajectory
    needs a non-zero length. ``gap_change`` = (target [m], rate [m/s]): the gap moves from
    ``arc_gap`` towards the target over the horizon
    (:func:`~robust_tracker.perception.follow_reference.gap_profile`), the reference with it.
    """
    pts = np.asarray(track, dtype=float).reshape(-1, 2)
    arc_gap, speed, horizon, step = float(arc_gap), float(speed), float(horizon), float(step)
    if pts.shape[0] == 0 or not np.all(np.isfinite(pts)):
        raise FollowerInputError('timed_reference: the track must hold finite points')
    if not (math.isfinite(arc_gap) and arc_gap >= 0.0):
        raise FollowerInputError('timed_reference: arc_gap must be finite and >= 0, got %r' % arc_gap)
    if not (math.isfinite(speed) and speed >= 0.0):
        raise FollowerInputError('timed_reference: speed must be finite and >= 0, got %r' % speed)
    if not (math.isfinite(horizon) and horizon > 0.0 and math.isfinite(step) and step > 0.0):
        raise FollowerInputError('timed_reference: horizon and step must be > 0 s')
    arc = _arc(pts) if pts.shape[0] >= 2 else np.zeros(1)
    start = float(arc[-1]) - min(arc_gap, float(arc[-1]))
    if arc[-1] - start < STANDING_LENGTH:
        # nothing ahead (the follower is at the leader's end of the track): extend along heading
        tip = pts[-1] + STANDING_LENGTH * np.array([math.cos(heading), math.sin(heading)])
        pts = np.vstack([pts, tip[None, :]])
        arc = np.append(arc, arc[-1] + STANDING_LENGTH)
    end = float(arc[-1])
    t = horizon_times(horizon, step)
    travel = predicted_travel(speed, acceleration, t, max_speed)
    if gap_change is not None and speed > 0.0:
        travel = np.maximum.accumulate(np.maximum(
            travel - (gap_profile(arc_gap, gap_change[0], gap_change[1], t) - arc_gap), 0.0))
    s = np.minimum(start + travel, end)
    if s[-1] - start < STANDING_LENGTH:
        s = start + t / t[-1] * STANDING_LENGTH
    return (t,) + _poses_along(pts, arc, s, smoothing)


def distance_keeping_reference(track, leader_xy, leader_velocity, distance, horizon,
                               step=REFERENCE_STEP, smoothing=0.2, acceleration=0.0,
                               max_speed=math.inf, gap_change=None):
    """The follower's timed reference in ``euclidean`` mode: at each time t of the horizon, the
    point of the leader's track at straight-line distance ``distance`` [m] (the paper's Fig. 13b)
    from where the leader will be at t.

    The leader is predicted from ``leader_xy`` at its ``leader_velocity`` (vx, vy) [m/s], its
    speed changing at ``acceleration`` [m/s^2] within [0, ``max_speed``]
    (:func:`~robust_tracker.perception.follow_reference.predicted_travel`), along the arc of the
    track's curvature between the point at the distance and the leader
    (:func:`track_curvature`), and the track is extended by the prediction; the point at the
    distance (:func:`~robust_tracker.perception.follow_reference.point_at_distance`) then moves
    along the track as the chord geometry says (slower than the leader as the leader turns into
    a curve, faster out of it), never backwards. On the figure-eight (``bench/bench_convoy.py``)
    the convoy's first follower kept 0.94-1.06 m of 1.0 m; fed the leader's own speed along a
    fixed arc it closed in to 0.80 m, and with the leader predicted straight on (no curvature)
    to 0.90 m. ``gap_change`` = (target [m], rate [m/s]): the distance moves towards the target
    over the horizon (:func:`~robust_tracker.perception.follow_reference.gap_profile`).
    Returns ``(t, x, y, theta)`` as :func:`timed_reference` does.
    """
    pts = np.asarray(track, dtype=float).reshape(-1, 2)
    lead = np.asarray(leader_xy, dtype=float).reshape(2)
    vx, vy = (float(v) for v in leader_velocity)
    distance, horizon, step = float(distance), float(horizon), float(step)
    if pts.shape[0] == 0 or not (np.all(np.isfinite(pts)) and np.all(np.isfinite(lead))
                                 and math.isfinite(vx) and math.isfinite(vy)):
        raise FollowerInputError('distance_keeping_reference: track, leader and its velocity must be finite')
    if not (math.isfinite(distance) and distance > 0.0):
        raise FollowerInputError('distance_keeping_reference: distance must be > 0 m, got %r' % distance)
    if not (math.isfinite(horizon) and horizon > 0.0 and math.isfinite(step) and step > 0.0):
        raise FollowerInputError('distance_keeping_reference: horizon and step must be > 0 s')
    if math.hypot(*(pts[-1] - lead)) > 1e-9:
        pts = np.vstack([pts, lead[None, :]])
    now = point_at_distance(pts, lead, distance)
    curvature = 0.0 if now is None else track_curvature(pts, now[3])
    t = horizon_times(horizon, step)
    n = t.shape[0]
    distances = (np.full(n, distance) if gap_change is None
                 else gap_profile(distance, gap_change[0], gap_change[1], t))
    speed, heading = math.hypot(vx, vy), math.atan2(vy, vx)
    travelled = predicted_travel(speed, acceleration, t, max_speed)
    if abs(curvature) * travelled[-1] > 1e-6:
        turn = curvature * travelled
        ahead = np.column_stack([np.sin(turn), 1.0 - np.cos(turn)]) / curvature
    else:
        ahead = np.column_stack([travelled, np.zeros(n)])
    c, s_ = math.cos(heading), math.sin(heading)
    future = lead + ahead @ np.array([[c, s_], [-s_, c]])
    ext = np.vstack([pts, future[1:]])
    arc = _arc(ext)
    last = pts.shape[0] - 1                   # index of the leader at t = 0 in ext
    s = np.empty(n)
    for k in range(n):
        found = now if k == 0 else point_at_distance(ext[:last + k + 1], future[k], distances[k])
        s[k] = arc[0] if found is None else arc[last + k] - found[3]
    np.maximum.accumulate(s, out=s)
    if s[-1] - s[0] < STANDING_LENGTH:
        s = s[0] + t / t[-1] * STANDING_LENGTH
        if s[-1] > arc[-1]:
            ext = np.vstack([ext, ext[-1] + STANDING_LENGTH * np.array([c, s_])])
            arc = _arc(ext)
    return (t,) + _poses_along(ext, arc, s, smoothing)


def track_curvature(track, length):
    """Signed curvature [1/m] (positive: turning left) of the circle through the end of ``track``
    (the leader) and its points ``length / 2`` and ``length`` [m] of arc behind it (Menger
    curvature); 0 for a track shorter than ``length`` or three points in a line."""
    pts = np.asarray(track, dtype=float).reshape(-1, 2)
    if pts.shape[0] < 3:
        return 0.0
    arc = _arc(pts)
    if arc[-1] < length:
        return 0.0
    a, b, c = (_point_at(pts, arc, arc[-1] - d) for d in (length, 0.5 * length, 0.0))
    ab, bc, ca = b - a, c - b, a - c
    cross = ab[0] * bc[1] - ab[1] * bc[0]
    sides = math.hypot(*ab) * math.hypot(*bc) * math.hypot(*ca)
    return 0.0 if sides <= 0.0 else 2.0 * cross / sides


def scan_geometry(msg):
    """What a LeaderTracker is built for: (beam count, angle_min, angle_increment, angle_max,
    range_min, range_max) of a sensor_msgs/LaserScan, or None for a scan whose beam count does not
    match its angles (a bad scan, which the detection skips, not a new geometry)."""
    n = len(msg.ranges)
    low, step, high = float(msg.angle_min), float(msg.angle_increment), float(msg.angle_max)
    if not (math.isfinite(low) and math.isfinite(high) and math.isfinite(step) and step > 0.0):
        return None
    if n != int(round((high - low) / step)) + 1:
        return None
    return (n, low, step, high, float(msg.range_min), float(msg.range_max))


def identity_switch(previous, estimate, jump):
    """Why ``estimate`` looks like another object than the leader of ``previous`` (both valid
    LeaderEstimates of consecutive processed scans), or None: a new ``track_id`` without the
    leader having been LOST, or a position ``jump`` [m] or more away from where ``previous``
    predicts it (its position advanced by its velocity over the time between them)."""
    if previous is None or not (previous.valid and estimate.valid):
        return None
    if estimate.track_id != previous.track_id:
        return 'track %d replaced track %d' % (estimate.track_id, previous.track_id)
    dt = max(0.0, float(estimate.stamp) - float(previous.stamp))
    px = previous.position[0] + previous.velocity[0] * dt
    py = previous.position[1] + previous.velocity[1] * dt
    off = math.hypot(estimate.position[0] - px, estimate.position[1] - py)
    if off >= jump:
        return 'the estimate jumped %.2f m from its prediction in %.2f s' % (off, dt)
    return None


def reference_motion(ref, leader_speed, reference_config, min_leader_speed, follow_distance=None):
    """(speed [m/s], arc gap to the leader [m]) of the timed reference for a FollowReference.

    Following (not holding): from the reference point (``ref.arc_gap`` = follow_distance behind
    the leader) at the leader's speed. Holding while the leader is still moving (at least
    ``min_leader_speed``) and not nearer than ``min_separation``: the follower has merely edged
    ahead of the point follow_distance behind the leader; the reference still starts at that point
    (just behind the follower) and moves at the leader's speed, so the tracker eases off instead
    of the follower stopping dead and lurching on after ``resume_distance`` (a stop-and-go limit
    cycle, measured: follower speed 0..0.6 m/s, distance 0.78..1.24 m on the figure eight).
    Holding otherwise (leader stopped, or too near): a standing reference at the follower's own
    place on the track (``ref.arc_gap``), speed 0. ``follow_distance`` [m]: the gap kept
    (default: the configuration's; a convoy's, :class:`~robust_tracker.perception.follow_reference.FollowGap`).
    """
    if not ref.holding:
        return float(leader_speed), float(ref.arc_gap)
    if leader_speed >= min_leader_speed and ref.distance >= reference_config.min_separation:
        return float(leader_speed), float(reference_config.follow_distance if follow_distance is None
                                          else follow_distance)
    return 0.0, float(ref.arc_gap)


def follow_trajectory(breadcrumbs, ref, estimate, pose, config, params, acceleration=0.0,
                      plan=None):
    """The follower's timed reference (t from 0) for one scan, as ``leader_reference`` carries it.

    ``breadcrumbs``: the :class:`BreadcrumbReference` just updated with the leader's position,
    ``ref`` its :class:`FollowReference`; ``estimate``: the valid LeaderEstimate; ``pose``: the
    follower's (x, y, theta); ``config``: the LeaderFollowerConfig; ``params``: the node's
    ``min_leader_speed``, ``distance_mode`` and ``reference_horizon``; ``acceleration``: the
    leader's along its track [m/s^2]
    (:class:`~robust_tracker.perception.follow_reference.LeaderSpeedTrend`), with which a moving
    leader is predicted over the horizon. Speed and gap from :func:`reference_motion`; in
    ``euclidean`` mode, while the leader moves, the reference keeps
    ``follow_distance`` in a straight line from the leader's predicted positions
    (:func:`distance_keeping_reference`, Fig. 13b), starting behind a follower that is too near
    (the tracker eases off) and ahead of one that lags. ``plan``: the convoy's
    :class:`~robust_tracker.perception.follow_reference.ConvoyPlan` for this scan (``None``: a
    lone follower): the gap it keeps (and where that gap is moving) replaces
    ``follow_distance``, and in cooperative mode the predecessor's own speed and acceleration
    replace the laser estimate's (its direction stays the laser's). The offline convoy bench
    runs the same function.
    """
    leader_xy = tuple(estimate.position)
    velocity = tuple(float(v) for v in estimate.velocity)
    follow, gap_change = breadcrumbs.config.follow_distance, None
    if plan is not None:
        follow, gap_change = plan.gap, (plan.gap_target, plan.gap_rate)
        if plan.motion is not None:
            seen = math.hypot(*velocity)
            direction = math.atan2(velocity[1], velocity[0]) if seen > 1e-3 else ref.heading
            velocity = (plan.motion.speed * math.cos(direction),
                        plan.motion.speed * math.sin(direction))
            acceleration = plan.motion.acceleration
    speed, gap = reference_motion(ref, math.hypot(*velocity), breadcrumbs.config,
                                  params['min_leader_speed'], follow)
    track = leader_track(breadcrumbs.crumbs, leader_xy)
    if params['distance_mode'] == 'euclidean' and speed > 0.0:
        t, x, y, theta = distance_keeping_reference(
            track, leader_xy, velocity, follow, params['reference_horizon'],
            smoothing=config.reference.crumb_spacing, acceleration=acceleration,
            max_speed=config.tracker.max_speed, gap_change=gap_change)
        return Trajectory('leader_reference', t, x, y, theta, timed=True)
    t, x, y, theta = timed_reference(track, gap, speed, params['reference_horizon'],
                                     heading=ref.heading, smoothing=config.reference.crumb_spacing,
                                     acceleration=acceleration if speed > 0.0 else 0.0,
                                     max_speed=config.tracker.max_speed,
                                     gap_change=gap_change if not ref.holding else None)
    return Trajectory('leader_reference', t, x, y, theta, timed=True)


def check_parameters(values, config_loader=load_leader_follower_config):
    """Why the parameter set ``values`` (name -> value) is unusable, or None.

    Builds the detection configuration (which raises for an unusable file) and checks the
    overrides against it: ``follow_distance`` must exceed the breadcrumb spacing and the
    minimum separation, ``lost_timeout`` must not be shorter than the occlusion timeout.
    """
    if values.get('distance_mode', 'euclidean') not in DISTANCE_MODES:
        return 'distance_mode must be one of %s, got %r' % (', '.join(DISTANCE_MODES),
                                                           values['distance_mode'])
    if values.get('spacing_policy', 'constant') not in SPACING_POLICIES:
        return 'spacing_policy must be one of %s, got %r' % (', '.join(SPACING_POLICIES),
                                                            values['spacing_policy'])
    try:
        config, _ = build_config(values, config_loader)
        if 'cooperative' in values:
            build_convoy(values, config)
    except (ConfigError, ValueError) as error:
        return str(error)
    return None


def build_config(values, config_loader=load_leader_follower_config):
    """(LeaderFollowerConfig with the overrides applied, laser mount (x, y, yaw))."""
    config = config_loader(values['config_file'] or None, values['config_profile'] or None)
    follow = float(values['follow_distance'])
    if follow > 0.0:
        ref = config.reference
        if not follow > ref.crumb_spacing:
            raise ConfigError('follow_distance %g m must exceed reference.crumb_spacing %g m'
                              % (follow, ref.crumb_spacing))
        if not follow > ref.min_separation:
            raise ConfigError('follow_distance %g m must exceed reference.min_separation %g m '
                              '(the follower would never move)' % (follow, ref.min_separation))
        config = dataclasses.replace(config, reference=dataclasses.replace(ref, follow_distance=follow))
    lost = float(values['lost_timeout'])
    if lost > 0.0:
        trk = config.tracker
        if lost < trk.occlusion_timeout:
            raise ConfigError('lost_timeout %g s must be >= tracker.occlusion_timeout %g s'
                              % (lost, trk.occlusion_timeout))
        config = dataclasses.replace(config, tracker=dataclasses.replace(trk, lost_timeout=lost))
    laser = load_laser_config(values['laser_file'] or None)
    return config, laser.mount


def build_convoy(values, config):
    """The :class:`~robust_tracker.perception.follow_reference.ConvoyFollower` of the parameter set
    ``values`` for the LeaderFollowerConfig ``config`` (the predecessor's base from
    ``robot_file``)."""
    limits = load_robot_limits(values.get('robot_file') or None)
    headway = float(values['time_headway']) or config.reference.fallback_time_headway
    return ConvoyFollower(config, cooperative=bool(values['cooperative']),
                          policy=values['spacing_policy'], time_headway=headway,
                          timeout=float(values['predecessor_timeout']),
                          max_offset=float(values['predecessor_max_offset']),
                          lag=limits.velocity_time_constant,
                          max_acceleration=limits.max_linear_acceleration)


# ---------------------------------------------------------------------------------------------
# node
# ---------------------------------------------------------------------------------------------
def _descriptor(description, low=None, high=None):
    descriptor = ParameterDescriptor(description=description)
    if low is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    return descriptor


# name: (default, descriptor)
PARAMETERS = {
    'config_file': ('', _descriptor(
        "leader detection/tracking/reference YAML; '' = the packaged config/leader_follower.yaml")),
    'config_profile': ('', _descriptor(
        "profile of config_file's profiles: section ('' = none, 'person' for a walking person)")),
    'laser_file': ('', _descriptor(
        "laser YAML giving the sensor's mounting on the follower; '' = config/laser.yaml")),
    'follow_distance': (0.0, _descriptor(
        'distance [m] kept behind the leader (measured as distance_mode says); 0 = reference.follow_distance '
        'of config_file', 0.0, 20.0)),
    'lost_timeout': (0.0, _descriptor(
        'leader unseen this long [s] -> LOST -> empty path (stop); 0 = tracker.lost_timeout of '
        'config_file', 0.0, 60.0)),
    'odom_timeout': (0.2, _descriptor(
        'a scan without odometry within this many seconds of its stamp is skipped [s]',
        0.01, 5.0)),
    'scan_latency': (0.0, _descriptor(
        'each scan was taken this long before its stamp [s]: the odometry pose is looked up at stamp - '
        'scan_latency (a driver that stamps a scan when it has been read); measure it on a recording '
        'with leader_replay --scan-latency auto', -1.0, 1.0)),
    'reference_rate': (0.0, _descriptor(
        'maximum rate [Hz] of leader_reference; 0 = one path per processed scan', 0.0, 100.0)),
    'min_leader_speed': (0.05, _descriptor(
        'a follower that has caught up (holding) keeps a moving reference while the leader is '
        'faster than this [m/s]; a slower leader gets a standing reference', 0.0, 2.0)),
    'reference_horizon': (2.0, _descriptor(
        'duration [s] of the timed reference path (must outlast the gap between paths)',
        0.2, 20.0)),
    'distance_mode': ('euclidean', _descriptor(
        "how follow_distance is measured: 'euclidean' (straight line to the leader, the paper's "
        "Fig. 13b) or 'along_track' (arc length along the leader's track)")),
    'identity_jump': (0.5, _descriptor(
        'a leader estimate this far [m] from its own prediction one scan later is logged as a '
        'possible identity switch', 0.05, 10.0)),
    'diagnostics_file': ('', _descriptor(
        "thresholds of the /diagnostics levels; '' = the packaged config/diagnostics.yaml")),
    'hardware_id': ('', _descriptor(
        "hardware_id of the node's /diagnostics status; '' = the node's namespace and name")),
    'cooperative': (False, _descriptor(
        'a convoy follower: take the predecessor\'s speed and acceleration from predecessor/odom '
        '(and predecessor/cmd_vel) as feed-forward, the laser still giving the gap and heading; '
        'falls back to laser-only with a string-stable time headway while those data are unusable')),
    'spacing_policy': ('constant', _descriptor(
        "'constant' (follow_distance) or 'time_headway' (follow_distance + time_headway * own "
        'speed)')),
    'time_headway': (0.0, _descriptor(
        'time headway [s] of the time_headway policy; 0 = reference.fallback_time_headway of '
        'config_file (string stable without communication)', 0.0, 10.0)),
    'predecessor_timeout': (0.3, _descriptor(
        'predecessor data older than this [s] at a scan are stale: not used (fallback)', 0.02, 10.0)),
    'predecessor_max_offset': (0.3, _descriptor(
        "predecessor odometry disagreeing with the laser's view of it by more than this [m] is not "
        'used (fallback)', 0.01, 10.0)),
    'robot_file': ('', _descriptor(
        "robot YAML of the predecessor's base (velocity lag, acceleration limit); '' = "
        'config/pioneer2dx.yaml')),
}
DISTANCE_MODES = ('euclidean', 'along_track')
CONVOY_PARAMETERS = ('cooperative', 'spacing_policy', 'time_headway', 'predecessor_timeout',
                     'predecessor_max_offset', 'robot_file')


class LeaderFollowerNode(Node):
    """scan + odom -> LeaderTracker -> BreadcrumbReference -> leader_reference (nav_msgs/Path)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self._params = {}
        for name, (default, descriptor) in PARAMETERS.items():
            self._params[name] = self._declare(name, default, descriptor)
        if self._params['distance_mode'] not in DISTANCE_MODES:
            self.get_logger().error('parameter distance_mode: %s; using the default %r' % (
                check_parameters(self._params), PARAMETERS['distance_mode'][0]))
            self._params['distance_mode'] = PARAMETERS['distance_mode'][0]
        if self._params['spacing_policy'] not in SPACING_POLICIES:
            self.get_logger().error('parameter spacing_policy: %s; using the default %r' % (
                check_parameters(self._params), PARAMETERS['spacing_policy'][0]))
            self._params['spacing_policy'] = PARAMETERS['spacing_policy'][0]
        self._odom = PoseBuffer(ODOM_BUFFER_S)
        self._odom_frame = None
        self._tracker = None
        self._reference = None
        self._following = False       # a non-empty reference is out
        self._stopped_sent = False    # the empty path was published for the current loss
        self._last_publish = None     # stamp of the last reference published
        self._last_scan_wall = None   # node clock at the last processed scan
        self._last_scan_stamp = None  # its stamp
        self._waiting_logged = False
        self._holding = None
        self._candidate = None
        self._geometry = None         # scan_geometry() the detection was built for
        self._previous = None         # last valid LeaderEstimate (identity switch check)
        self._diagnostics_config = diagnostics.load_or_packaged(self._params['diagnostics_file'], self.get_logger())
        self._scan_window = diagnostics.RollingWindow(self._diagnostics_config.window)
        self._track_seen = (0, None)  # (track id, scan stamp it was first seen at)
        self._last_detection = None   # scan stamp of the last scan that detected the leader
        self._last_distance = None    # m, last leader_distance published
        self._skipped_scans = 0       # scans skipped: no odometry within odom_timeout
        self._bad_scans = 0           # scans skipped: malformed
        self._lock_state = None       # lock state last reported on /diagnostics
        self._own_speed = 0.0         # m/s, the follower's, from its odometry (a time headway's v)
        self._convoy = None           # ConvoyFollower: cooperative / laser-only / fallback, the gap
        self._plan = None             # its ConvoyPlan at the last followed scan
        self._predecessor_subs = []   # predecessor/odom and predecessor/cmd_vel while cooperative
        self._refused = 0             # predecessor messages refused (NaN, out of order)
        self._refusals_logged = {}    # kind of refusal -> node time it was last logged
        try:
            self._install(build_config(self._params))
        except (ConfigError, ValueError) as error:
            self.get_logger().error('configuration unusable: %s; using the packaged defaults' % error)
            for name in ('config_file', 'config_profile', 'laser_file', 'follow_distance',
                         'lost_timeout'):
                self._params[name] = PARAMETERS[name][0]
            self._install(build_config(self._params))

        self._path_pub = self.create_publisher(Path, 'leader_reference', PATH_QOS)
        self._distance_pub = self.create_publisher(Float64, 'leader_distance', 10)
        self._pose_pub = self.create_publisher(PointStamped, 'leader_pose', 10)
        self._gap_pub = self.create_publisher(Float64, 'follow_gap', 10)
        self._subscribe_predecessor()
        self.create_subscription(Odometry, 'odom', self._on_odom, qos_profile_sensor_data)
        self.create_subscription(LaserScan, 'scan', self._on_scan, qos_profile_sensor_data)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_timer(0.25, self._watchdog)
        # absolute, as diagnostic_updater (the status name carries the namespace)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, diagnostics.TOPIC, 10)
        self._diagnostics_timer = self.create_timer(
            self._diagnostics_config.period, self._publish_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._publish_diagnostics()
        self.get_logger().info(
            'following the leader seen in %s: reference %g m behind it on %s, lost after %g s'
            % (self.resolve_topic_name('scan'), self._config.reference.follow_distance,
               self.resolve_topic_name('leader_reference'), self._config.tracker.lost_timeout))

    # -- parameters --------------------------------------------------------------------------
    def _declare(self, name, default, descriptor):
        """Declare a parameter; a wrong-typed or out-of-range override is reported and the
        default used instead."""
        try:
            return self.declare_parameter(name, default, descriptor).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            self.get_logger().error('parameter %s: %s; using the default %r' % (name, error, default))
            return self.declare_parameter(name, default, descriptor, ignore_override=True).value

    def _validate_parameters(self, parameters):
        values = dict(self._params)
        for parameter in parameters:
            if parameter.name in PARAMETERS:
                values[parameter.name] = parameter.value
        self._candidate = None
        if values['distance_mode'] not in DISTANCE_MODES or \
                values['spacing_policy'] not in SPACING_POLICIES:
            return SetParametersResult(successful=False, reason=check_parameters(values))
        if 'diagnostics_file' in {p.name for p in parameters}:
            try:
                diagnostics.load_diagnostics_config(values['diagnostics_file'] or None)
            except ConfigError as error:
                return SetParametersResult(successful=False, reason=str(error))
        if {p.name for p in parameters} & set(PARAMETERS):
            try:
                self._candidate = build_config(values)
                build_convoy(values, self._candidate[0])
            except (ConfigError, ValueError) as error:
                self._candidate = None
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        names = {p.name for p in parameters if p.name in PARAMETERS}
        for parameter in parameters:
            if parameter.name in PARAMETERS:
                self._params[parameter.name] = parameter.value
        if 'diagnostics_file' in names:
            self._diagnostics_config = diagnostics.load_or_packaged(self._params['diagnostics_file'], self.get_logger())
            self._diagnostics_timer.timer_period_ns = int(self._diagnostics_config.period * 1e9)
        if names & set(CONVOY_PARAMETERS) and self._candidate is not None:
            self._convoy = build_convoy(self._params, self._candidate[0])
            self._plan = None
            self._subscribe_predecessor()
            self.get_logger().info('convoy: cooperative %s, %s spacing' % (
                'on' if self._params['cooperative'] else 'off', self._params['spacing_policy']))
        if self._candidate is None or not names & {'config_file', 'config_profile', 'laser_file',
                                                   'follow_distance', 'lost_timeout'}:
            return
        config, mount = self._candidate
        self._candidate = None
        if names <= {'follow_distance'}:
            # keeps the leader's track: the reference just moves along it
            self._config = config
            self._reference.config = config.reference
            self._speed_trend.config = config.reference
            self._convoy.config = config.reference
            self._convoy.follow_gap.reset()        # a new follow_distance is taken at once
        else:
            self._install((config, mount))
            self.get_logger().info('configuration reloaded: tracking restarted')
        self.get_logger().info('follow_distance %g m, lost_timeout %g s' % (
            config.reference.follow_distance, config.tracker.lost_timeout))

    def _install(self, built):
        config, mount = built
        self._config = config
        self._mount = mount
        self._tracker = LeaderTracker(config, laser_mount=mount)
        self._reference = BreadcrumbReference(config)
        self._speed_trend = LeaderSpeedTrend(config)
        try:
            self._convoy = build_convoy(self._params, config)
        except (ConfigError, ValueError) as error:
            self.get_logger().error('robot_file unusable: %s; using config/pioneer2dx.yaml' % error)
            self._params['robot_file'] = PARAMETERS['robot_file'][0]
            self._convoy = build_convoy(self._params, config)
        self._plan = None
        self._holding = None
        self._previous = None

    def _subscribe_predecessor(self):
        """predecessor/odom and predecessor/cmd_vel while cooperative, neither otherwise."""
        for subscription in self._predecessor_subs:
            self.destroy_subscription(subscription)
        self._predecessor_subs = []
        if self._params['cooperative']:
            self._predecessor_subs = [
                self.create_subscription(Odometry, 'predecessor/odom', self._on_predecessor_odom,
                                         qos_profile_sensor_data),
                self.create_subscription(Twist, 'predecessor/cmd_vel', self._on_predecessor_command,
                                         10)]

    # -- input -------------------------------------------------------------------------------
    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, msg):
        pose = pose_from_odometry(msg)
        if not all(math.isfinite(v) for v in pose):
            self.get_logger().warning('ignoring odometry with NaN/inf pose',
                                      throttle_duration_sec=_WARN_PERIOD_S)
            return
        self._odom.add(stamp_to_seconds(msg.header.stamp), pose)
        self._odom_frame = msg.header.frame_id
        speed = msg.twist.twist.linear.x
        self._own_speed = speed if math.isfinite(speed) else 0.0

    def _on_predecessor_odom(self, msg):
        link = self._convoy.link
        if link is None:
            return
        self._refuse(link.add_odometry(stamp_to_seconds(msg.header.stamp), pose_from_odometry(msg),
                                       msg.twist.twist.linear.x))

    def _on_predecessor_command(self, msg):
        link = self._convoy.link
        if link is None:
            return
        self._refuse(link.add_command(self._now(), msg.linear.x))

    def _refuse(self, reason):
        """Count a refused predecessor message; log each kind of refusal at most every
        _WARN_PERIOD_S (rclpy's throttle would merge the kinds: one call site)."""
        if reason is None:
            return
        self._refused += 1
        kind, now = reason.split(' (')[0], self._now()
        if now - self._refusals_logged.get(kind, -math.inf) >= _WARN_PERIOD_S:
            self._refusals_logged[kind] = now
            self.get_logger().warning('ignoring a message from %s: %s' % (
                self.resolve_topic_name('predecessor/odom').rsplit('/', 1)[0], reason))

    def _on_scan(self, msg):
        stamp = stamp_to_seconds(msg.header.stamp)
        if not len(self._odom):
            if not self._waiting_logged:
                self.get_logger().info('waiting for odometry on %s' % self.resolve_topic_name('odom'))
                self._waiting_logged = True
            return
        pose = self._odom.pose_at(stamp - self._params['scan_latency'], self._params['odom_timeout'])
        if pose is None:
            self._skipped_scans += 1
            self.get_logger().warning(
                'skipping scan at t=%.3f s: no odometry within odom_timeout = %g s (latest %.3f s)'
                % (stamp, self._params['odom_timeout'], self._odom.latest_stamp),
                throttle_duration_sec=_WARN_PERIOD_S)
            return
        geometry = scan_geometry(msg)
        if geometry is not None and self._geometry is not None and geometry != self._geometry:
            # a new laser driver mode, another sensor: the detection starts over for it
            self.get_logger().info(
                'scan geometry changed (%d beams from %.4f rad by %.5f rad -> %d beams from %.4f '
                'rad by %.5f rad): leader detection re-initialised' % (
                    self._geometry[0], self._geometry[1], self._geometry[2],
                    geometry[0], geometry[1], geometry[2]))
            self._install((self._config, self._mount))
            if self._following:
                self._stop('scan geometry changed: publishing an empty path (stop) until the '
                           'leader is found again')
            self._last_scan_stamp = None
        if geometry is not None:
            self._geometry = geometry
        last = self._last_scan_stamp
        if last is not None and stamp < last - CLOCK_JUMP_S:
            self.get_logger().warning('scan stamps jumped back by %.2f s: tracking restarted'
                                      % (last - stamp))
            self._tracker.reset()
            self._reference.reset()
            self._speed_trend.reset()
            self._convoy.reset()
            self._last_scan_stamp = None
        try:
            estimate = self._tracker.update(stamp, pose, msg.ranges, msg.angle_min,
                                            msg.angle_increment, msg.range_min, msg.range_max,
                                            msg.angle_max)
        except DetectionInputError as error:
            self._bad_scans += 1
            self.get_logger().warning('skipping bad scan: %s' % error,
                                      throttle_duration_sec=_WARN_PERIOD_S)
            return
        self._last_scan_wall = self._now()
        self._last_scan_stamp = stamp
        self._scan_window.add(self._last_scan_wall)
        if estimate.valid and estimate.track_id != self._track_seen[0]:
            self._track_seen = (estimate.track_id, stamp)
        if estimate.detected:
            self._last_detection = stamp
        if estimate.state.value != self._lock_state:
            self._publish_diagnostics()   # every lock change at once, as well as each period
        if estimate.event is not None:
            self.get_logger().info(str(estimate.event))
        if estimate.identity is not None:         # every change of the object under the track
            self.get_logger().warning('possible leader identity switch: %s' % estimate.identity)
        switch = identity_switch(self._previous, estimate, self._params['identity_jump'])
        if switch is not None and estimate.identity is None:
            self.get_logger().warning('possible leader identity switch: %s' % switch,
                                      throttle_duration_sec=_WARN_PERIOD_S)
        self._previous = estimate if estimate.valid else None
        if not estimate.valid:
            self._reference.reset()
            self._speed_trend.reset()
            self._convoy.reset()
            self._stop('leader %s: publishing an empty path (stop)' % estimate.state.value)
            return
        self._follow(stamp, pose, estimate)

    # -- output ------------------------------------------------------------------------------
    def _follow(self, stamp, pose, estimate):
        lx, ly = estimate.position
        plan = self._convoy.plan(stamp, (lx, ly), self._own_speed)
        previous, self._plan = self._plan, plan
        if previous is None or plan.mode != previous.mode:
            text = 'convoy mode %s (%s): gap %.2f m -> %.2f m (time headway %.2f s)' % (
                plan.mode, plan.reason, plan.gap, plan.gap_target, plan.time_headway)
            if plan.mode == 'fallback':         # rclpy: one severity per call site
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        ref = self._reference.update((lx, ly), pose, plan.gap)
        acceleration = self._speed_trend.update(stamp, estimate.velocity)
        header_frame = self._odom_frame or 'odom'
        point = PointStamped()
        point.header.stamp = seconds_to_stamp(stamp)
        point.header.frame_id = header_frame
        point.point.x, point.point.y = float(lx), float(ly)
        self._pose_pub.publish(point)
        self._distance_pub.publish(Float64(data=float(ref.distance)))
        self._gap_pub.publish(Float64(data=float(plan.gap)))
        self._last_distance = float(ref.distance)
        if ref.holding != self._holding:
            self.get_logger().debug('%s (leader %.2f m away, %.2f m ahead along its track)' % (
                'holding' if ref.holding else 'following', ref.distance, ref.arc_gap))
            self._holding = ref.holding
        rate = self._params['reference_rate']
        if rate > 0.0 and self._following and self._last_publish is not None \
                and stamp - self._last_publish < 1.0 / rate - 1e-6:
            return
        trajectory = follow_trajectory(self._reference, ref, estimate, pose, self._config,
                                       self._params, acceleration, plan)
        self._path_pub.publish(trajectory_to_path(trajectory, header_frame, stamp))
        self._last_publish = stamp
        if not self._following:
            self.get_logger().info('following: reference %.2f m behind the leader (%.2f m away)'
                                   % (self._reference.config.follow_distance, ref.distance))
        self._following = True
        self._stopped_sent = False
        if previous is None or plan.mode != previous.mode:
            self._publish_diagnostics()      # every mode change at once, as well as each period

    def _stop(self, text):
        """Publish the empty path (the tracker's stop) once per loss of the leader."""
        if self._stopped_sent or not self._following:
            return
        msg = Path()
        msg.header.frame_id = self._odom_frame or 'odom'
        msg.header.stamp = self.get_clock().now().to_msg()
        self._path_pub.publish(msg)
        self._following = False
        self._stopped_sent = True
        self._last_publish = None
        self.get_logger().warning(text)

    # -- diagnostics -------------------------------------------------------------------------
    def diagnostic_status(self):
        """The node's diagnostic_msgs/DiagnosticStatus now: lock state (its level from
        config/diagnostics.yaml), track age, processed scans per second and scan age."""
        config = self._diagnostics_config
        now = self._now()
        lock = self._tracker.state.value
        self._lock_state = lock
        scan_rate = self._scan_window.rate(now)
        scan_age = math.inf if self._last_scan_wall is None else now - self._last_scan_wall
        level = diagnostics.state_level(lock, config.leader.warn_states, config.leader.error_states)
        checks = diagnostics.leader_checks(config.leader, scan_rate, scan_age)
        mode, reason = self.convoy_mode()
        if mode == 'fallback':
            checks.append((diagnostics.WARN, 'convoy fallback: %s' % reason))
        level, message = diagnostics.summary(lock, level, checks)
        last = self._last_scan_stamp
        track_id, started = self._track_seen
        valid = lock in ('TRACKING', 'OCCLUDED') and track_id == self._tracker.track_id
        plan, link = (self._plan if valid else None), self._convoy.link
        values = [
            ('lock state', lock),
            ('track id', self._tracker.track_id),
            ('track age [s]', last - started if valid and last is not None else None),
            ('since last detection [s]', last - self._last_detection
             if valid and last is not None and self._last_detection is not None else None),
            ('scans per second [Hz]', scan_rate),
            ('scan age [s]', scan_age),
            ('scans skipped (no odometry)', self._skipped_scans),
            ('scans skipped (malformed)', self._bad_scans),
            ('following', 'true' if self._following else 'false'),
            ('leader distance [m]', self._last_distance if valid else None),
            ('follow distance [m]', self._config.reference.follow_distance),
            ('convoy mode', mode),
            ('convoy mode reason', reason),
            ('spacing policy', self._params['spacing_policy']),
            ('time headway [s]', None if plan is None else plan.time_headway),
            ('gap kept [m]', None if plan is None else plan.gap),
            ('gap target [m]', None if plan is None else plan.gap_target),
            ('predecessor data age [s]', None if plan is None or plan.motion is None
             else plan.motion.age),
            ('predecessor command age [s]', None if plan is None or plan.motion is None
             else plan.motion.command_age),
            ('predecessor offset [m]', None if link is None else link.offset),
            ('predecessor messages refused', self._refused),
            ('statistics window [s]', config.window)]
        return diagnostics.status_message(
            diagnostics.status_name(self.get_fully_qualified_name()),
            self._params['hardware_id'] or self.get_fully_qualified_name(), level, message,
            values)

    def convoy_mode(self):
        """(mode, why) of the convoy at the last followed scan: cooperative, laser-only or fallback
        (:class:`~robust_tracker.perception.follow_reference.ConvoyFollower`)."""
        if self._plan is not None and self._following:
            return self._plan.mode, self._plan.reason
        if self._convoy.link is None:
            return 'laser-only', 'cooperative is off'
        return 'fallback', 'no leader followed yet'

    def _publish_diagnostics(self):
        """One DiagnosticArray on /diagnostics."""
        msg = DiagnosticArray(status=[self.diagnostic_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(msg)

    def _watchdog(self):
        """Scans stopped altogether (laser dead): stop after lost_timeout too."""
        if not self._following or self._last_scan_wall is None:
            return
        silent = self._now() - self._last_scan_wall
        if silent > self._config.tracker.lost_timeout:
            self._tracker.reset()
            self._reference.reset()
            self._speed_trend.reset()
            self._convoy.reset()
            self._stop('no usable scan for %.2f s > lost_timeout %g s: publishing an empty path '
                       '(stop)' % (silent, self._config.tracker.lost_timeout))


def main(args=None):
    """``ros2 run robust_tracker leader_follower_node``: SIGINT/SIGTERM at any point end it with
    exit code 0 (:mod:`.shutdown`)."""
    return run(LeaderFollowerNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
