"""Laser safety stop: the speed scale from the returns in the footprint swept along the plan.

The robot's rectangular footprint is swept along the poses the path plans for the next
``slowdown_time`` seconds (at least the distance the base needs to stop, plus ``stop_distance``):
:func:`free_distance` is how far along them it gets before a laser return lies inside it.
:func:`speed_scale` turns that distance into a factor in [0, 1] on the command:

* 0 (stop) when the distance is at most ``stop_distance``;
* otherwise the smaller of the ramp ``(d - stop_distance) / slowdown_time`` (the speed that
  would reach the stop line in ``slowdown_time``) and the speed from which the base, with its
  velocity lag and acceleration limit, still stops before the stop line after ``reaction_time``
  (:func:`stopping_distance`), as a fraction of the planned speed; 1 when both exceed it.

The scale never exceeds 1: the scan only ever slows the robot. A scan older than
``scan_timeout`` counts as a blocked one (scale 0). Plain numpy, no rclpy.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..config import config_path, load_yaml, require, require_section
from ..reference.frames import compose


@dataclass(frozen=True)
class SafetySettings:
    """Section ``safety:`` of config/navigation.yaml (SI units)."""

    footprint_length: float   # m, along the robot's heading
    footprint_width: float    # m
    footprint_offset: float   # m, centre of the footprint ahead of the base frame's origin
    padding: float            # m, added on every side of the footprint
    laser_x: float            # m, the scan's frame in the base frame
    laser_y: float            # m
    laser_yaw: float          # rad
    scan_timeout: float       # s
    reaction_time: float      # s
    spacing: float            # m, between the swept footprint's poses


def load_safety_settings(path=None):
    """The ``safety:`` section of config/navigation.yaml (or ``path``)."""
    path = path or config_path('navigation.yaml')
    section = require_section(load_yaml(path), 'safety', path)
    positive = ('footprint_length', 'footprint_width', 'scan_timeout', 'spacing')
    values = {key: require(section, key, path, positive=key in positive,
                           minimum=0.0 if key in ('padding', 'reaction_time') else None)
              for key in SafetySettings.__dataclass_fields__}
    return SafetySettings(**values)


def scan_points(ranges, angle_min, angle_increment, range_min, range_max):
    """(n, 2) points [m] of a scan's returns in its own frame. A reading nearer than
    ``range_min`` (also -inf, REP 117) is a return at ``range_min``: something is there, too
    close to measure; +inf, NaN and readings beyond ``range_max`` are no return."""
    ranges = np.asarray(ranges, dtype=float)
    angles = angle_min + angle_increment * np.arange(ranges.size)
    with np.errstate(invalid='ignore'):
        near = (ranges < range_min) & ~np.isnan(ranges)
        valid = np.isfinite(ranges) & (ranges <= range_max) | near
    distance = np.where(near, range_min, ranges)[valid]
    return np.column_stack((distance * np.cos(angles[valid]), distance * np.sin(angles[valid])))


def transform_points(points, pose):
    """Points given in the frame ``pose`` = (x, y, theta) expressed in its parent frame."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack((x + c * points[:, 0] - s * points[:, 1],
                            y + s * points[:, 0] + c * points[:, 1]))


def free_distance(poses, progress, points, settings):
    """How far [m] (in ``progress`` units along the plan) the footprint gets before a point lies
    in it: ``progress[k]`` of the last pose before the first one whose (padded) footprint holds
    one of ``points`` (0 when the first pose's does), ``inf`` when none does. ``poses`` (k, 3)
    are the base frame's poses along the plan, ``points`` (n, 2), both in one frame."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not points.size or not poses.size:
        return math.inf
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    dx = points[None, :, 0] - poses[:, 0:1]
    dy = points[None, :, 1] - poses[:, 1:2]
    along = c * dx + s * dy - settings.footprint_offset
    across = -s * dx + c * dy
    half_length = 0.5 * settings.footprint_length + settings.padding
    half_width = 0.5 * settings.footprint_width + settings.padding
    hit = np.any((np.abs(along) <= half_length) & (np.abs(across) <= half_width), axis=1)
    if not hit.any():
        return math.inf
    first = int(np.argmax(hit))
    return 0.0 if first == 0 else float(progress[first - 1])


def stopping_distance(speed, limits):
    """Distance [m] the base covers after a zero command at ``speed``: its velocity lag tau
    with the acceleration limit a (:class:`robust_tracker.sim.simulator.PioneerSimulator`):
    v tau below a tau, and (v^2 - (a tau)^2) / (2 a) + a tau^2 above, where it brakes at a."""
    speed = abs(speed)
    tau, accel = limits.velocity_time_constant, limits.max_linear_acceleration
    knee = accel * tau
    if speed <= knee:
        return speed * tau
    return (speed * speed - knee * knee) / (2.0 * accel) + knee * tau


def stoppable_speed(distance, limits):
    """The largest speed [m/s] from which the base stops within ``distance`` [m] (the inverse of
    :func:`stopping_distance`)."""
    if not distance > 0.0:
        return 0.0
    tau, accel = limits.velocity_time_constant, limits.max_linear_acceleration
    knee = accel * tau
    if distance <= knee * tau:
        return distance / tau if tau > 0.0 else math.inf
    return math.sqrt(knee * knee + 2.0 * accel * (distance - knee * tau))


def sweep_length(speed, slowdown_time, stop_distance, limits, settings):
    """Length [m] of the plan to sweep at the planned ``speed``: ``slowdown_time`` of it, and at
    least what the base needs to stop from it after the reaction time, plus ``stop_distance``."""
    speed = abs(speed)
    return stop_distance + max(speed * slowdown_time,
                               stopping_distance(speed, limits) + speed * settings.reaction_time)


def speed_scale(distance, speed, slowdown_time, stop_distance, limits, settings):
    """(scale in [0, 1], reason or None) for a free ``distance`` [m] ahead along the plan at the
    planned (or commanded, the larger) ``speed`` [m/s]; the reason says why it is below 1."""
    if distance <= stop_distance:
        return 0.0, 'stopped: an obstacle %.2f m ahead, within stop_distance %.2f m' % (
            distance, stop_distance)
    if not math.isfinite(distance):
        return 1.0, None
    margin = distance - stop_distance
    ramp = margin / slowdown_time
    # the base reacts reaction_time late, then needs its stopping distance
    brake = stoppable_speed(margin - abs(speed) * settings.reaction_time, limits)
    allowed = min(ramp, brake)
    speed = abs(speed)
    if allowed >= speed:
        return 1.0, None
    if allowed <= 0.0:
        return 0.0, ('stopped: an obstacle %.2f m ahead, the base needs the rest to stop before '
                     'stop_distance %.2f m' % (distance, stop_distance))
    return allowed / speed, 'slowed to %.0f %%: an obstacle %.2f m ahead (stop at %.2f m)' % (
        100.0 * allowed / speed, distance, stop_distance)


def returns_in_frame(points, robot, settings, correction=None):
    """A scan's ``points`` (laser frame) in the tracker's frame: the laser mount of ``settings``
    on the robot's odometry pose ``robot`` at the scan's stamp, then the map->odom
    ``correction`` (x, y, theta) when the path is in the map frame."""
    laser = compose(robot, (settings.laser_x, settings.laser_y, settings.laser_yaw))
    points = transform_points(points, laser)
    return points if correction is None else transform_points(points, correction)


def check_plan(tracker, pose, points, now, slowdown_time, stop_distance, limits, settings):
    """(speed scale, reason or None) for the returns ``points`` (the tracker's frame) against the
    footprint swept along the plan of ``tracker`` (a
    :class:`robust_tracker.control.navigation.NavigationTracker`) from ``pose`` at node time
    ``now``: at the planned speed, or the commanded one when faster."""
    speed = max(tracker.nominal_speed(now), abs(tracker.last_command[0]))
    length = sweep_length(speed, slowdown_time, stop_distance, limits, settings)
    poses, progress = tracker.planned_poses(pose, length, settings.spacing)
    distance = free_distance(poses, progress, points, settings)
    return speed_scale(distance, speed, slowdown_time, stop_distance, limits, settings)


def stale_scan(stamp, now, settings, topic='the scan'):
    """Why the newest scan (``stamp`` [s], None: none yet) is too old to drive on at node time
    ``now``, or None: a stale scan counts as blocked."""
    if stamp is None:
        return 'scan stale: none on %s yet (scan_timeout %g s)' % (topic, settings.scan_timeout)
    if now - stamp > settings.scan_timeout:
        return 'scan stale: the newest is %.2f s old (scan_timeout %g s)' % (
            now - stamp, settings.scan_timeout)
    return None
