"""Paths as a navigation stack plans them: cusps driven backwards, the goal heading, a slowed clock.

:class:`NavigationTracker` runs the forward H-infinity law (:class:`.hinf.HinfTracker`) along
each stretch of a path between its cusps (:func:`robust_tracker.reference.cusps.split_at_cusps`).

* **Backwards by the mirrored frame.** Driving backwards at V < 0 with heading theta is, for
  eq. (1), driving forwards at -V with heading theta + pi: x' = V cos(theta) = (-V) cos(theta +
  pi), likewise y', and theta' = W. The linearisation of eqs. (2)-(8) at (V0 < 0, theta0) is the
  forward one at (-V0, theta0 + pi) with the input (V, W) -> (-V, W) (docs/navigation.md shows
  it), so the forward K_rd, fed the mirrored pose (x, y, theta + pi) and the stretch's headings
  turned by pi, gives (-V, W): the same loop, margins and uncertainty family as forwards.
* **Cusps.** A timed path switches to the next stretch when its clock reaches the cusp; an
  untimed one when its virtual-time reference has reached the cusp and the robot is within
  ``cusp_tolerance`` of it along the path. The base's predicted velocity and last command are
  handed over mirrored, so the acceleration limits rate-limit the reversal and the robot stops
  only as long as the reversal of its velocity takes.
* **Goal heading.** With ``goal_heading_tolerance`` > 0, once the last stretch's goal is reached
  the robot turns on the spot to the final pose's heading, within the acceleration limits and
  the base's lag, and the goal is declared only at rest within the tolerance.
* **Speed scale.** :meth:`NavigationTracker.step`'s ``speed_scale`` (a safety stop's,
  :mod:`.safety`) scales the command (:meth:`HinfTracker.step`) and slows a timed path's clock
  by the same factor, so the reference waits for the robot and nothing is caught up afterwards.

A path driven forwards all the way, without a goal heading and at scale 1, is tracked exactly
as by the H-infinity tracker alone. No rclpy.
"""
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..config import config_path, load_yaml, require, require_section
from ..reference.angles import wrap_angle
from ..reference.cusps import split_at_cusps
from ..reference.frames import PoseHistory, compose, inverse
from ..reference.trajectories import Trajectory
from . import safety
from .interface import TrackingController, TrackingInputError, check_pose, check_time, clamp
from .localization import MapOdomCorrection


@dataclass(frozen=True)
class NavigationSettings:
    """Sections ``cusps:`` and ``goal_heading:`` of config/navigation.yaml (SI units)."""

    cusp_tolerance: float      # m
    turn_gain: float           # 1/s
    turn_rate: float           # rad/s


def load_navigation_settings(path=None):
    """The cusp and goal-heading settings of config/navigation.yaml (or ``path``)."""
    path = path or config_path('navigation.yaml')
    data = load_yaml(path)
    cusps = require_section(data, 'cusps', path)
    turn = require_section(data, 'goal_heading', path)
    return NavigationSettings(
        cusp_tolerance=require(cusps, 'tolerance', path, positive=True),
        turn_gain=require(turn, 'gain', path, positive=True),
        turn_rate=require(turn, 'max_rate', path, positive=True))


def _mirror(pose):
    """The pose of the mirrored frame: heading turned by pi."""
    return pose[0], pose[1], wrap_angle(pose[2] + math.pi)


class NavigationTracker(TrackingController):
    """The H-infinity tracker ``tracker`` along a path's stretches between cusps (backwards ones in
    the mirrored frame), the turn to the goal heading and the safety stop's speed scale."""

    name = 'hinf'

    def __init__(self, tracker, settings, goal_heading_tolerance=0.0):
        super().__init__(tracker.limits, tracker.sample_time)
        if not (math.isfinite(goal_heading_tolerance) and goal_heading_tolerance >= 0.0):
            raise TrackingInputError('goal_heading_tolerance must be >= 0 rad, got %r' % (
                goal_heading_tolerance,))
        self.tracker = tracker
        self.settings = tracker.settings
        self.navigation = settings
        self.goal_heading_tolerance = float(goal_heading_tolerance)
        self.mode = 'idle'
        self.fault = None
        self._sign = 1.0           # -1 while a stretch is driven backwards (mirrored frame)
        self._pieces = []
        self._index = 0
        self._lost = 0.0           # s the timed path's clock lags the node's (speed scale < 1)
        self._last_time = None
        self._last_scale = 1.0
        self._turn_start = None

    # -- the motion in force, in the robot's own (unmirrored) sense ---------------------------
    @property
    def last_command(self):
        v, w = self.tracker.last_command
        return self._sign * v, w

    @last_command.setter
    def last_command(self, command):
        self.tracker.last_command = (self._sign * command[0], command[1])

    @property
    def _base_velocity(self):
        v, w = self.tracker._base_velocity
        return self._sign * v, w

    @property
    def plans(self):
        """True while the law's preview plans the commands (:attr:`.hinf.HinfTracker.plans`), or
        would plan them along an untimed stretch given a timing of its own
        (:attr:`.hinf.HinfTracker.can_time`); not in the turn to the goal heading, which starts
        after the law's arrival. A relocalisation is then taken whole
        (:class:`NavigationInputs`)."""
        return self.tracker.plans or self.tracker.can_time

    def move_frame(self, motion):
        """The poses handed to :meth:`step` moved by the rigid ``motion`` of their frame: the law's
        plan moves alike (:meth:`.hinf.HinfTracker.move_frame`; a mirrored stretch's plan too: the
        mirror turns headings only), an untimed stretch gets a timing of its own to plan the
        approach along; nothing while it does not plan (:attr:`plans`)."""
        self.tracker.move_frame(motion)

    def take_over(self, previous):
        """Continue from the motion of ``previous`` (a tracker this one replaces): its last
        command and the base's predicted velocity (bumpless, as :meth:`HinfTracker.take_over`)."""
        self._hand_over(previous.last_command, previous._base_velocity)

    def _hand_over(self, command, base_velocity):
        sign = self._sign
        self.tracker.take_over(SimpleNamespace(
            last_command=(sign * command[0], command[1]),
            _base_velocity=(sign * base_velocity[0], base_velocity[1])))

    # -- reference ---------------------------------------------------------------------------
    @property
    def piece(self):
        """The stretch being tracked (:class:`robust_tracker.reference.cusps.Piece`)."""
        return self._pieces[self._index]

    @property
    def stretches(self):
        """(number of the stretch being tracked, from 1; stretches of the path)."""
        return self._index + 1, len(self._pieces)

    @property
    def reversing(self):
        """True while the robot drives a stretch backwards."""
        return self._sign < 0.0

    @property
    def turning(self):
        """True while the robot turns on the spot to the goal heading."""
        return self._turn_start is not None

    @property
    def reference_arc(self):
        """Arc length [m] of the virtual-time reference along an untimed path (None: timed)."""
        arc = self.tracker.reference_arc
        return None if arc is None else self.piece.arc_offset + arc

    def path_time(self, time):
        """The timed path's clock at node time ``time`` [s]: behind it by the time the speed
        scale has held the reference back."""
        return time - self._lost

    def reference_pose(self, time):
        """The reference (x, y, heading) on the path as given (headings unmirrored) at ``time``."""
        trajectory = self.trajectory
        if self.turning:
            return trajectory.final_pose()
        if trajectory.timed:
            xr, yr, thr, _, _ = trajectory.sample(self.path_time(time) - self._time_origin)
            return xr, yr, thr
        return trajectory.sample_arc(self.reference_arc)

    def nominal_speed(self, time):
        """The speed [m/s] the path plans now: a timed path's |v| at its clock, an untimed one's
        virtual-time speed, 0 while turning to the goal heading."""
        if self.turning:
            return 0.0
        if self.trajectory.timed:
            return abs(self.trajectory.sample(self.path_time(time) - self._time_origin)[3])
        return self.settings.path_speed

    def progress(self, pose):
        """Arc length [m] along the path of the robot's foot on the current stretch."""
        piece = self.piece
        return piece.arc_offset + piece.trajectory.project(float(pose[0]), float(pose[1]))[0]

    def planned_poses(self, pose, length, spacing):
        """(poses (k, 3), progress (k,)): the motion the robot plans from ``pose``, the poses
        ``spacing`` apart along the path (pose headings as given) over ``length`` [m] ahead of
        its foot, after ``pose`` itself at progress 0; while turning to the goal heading, the
        turn's headings at the spot, all at progress 0 (the safety sweep, :mod:`.safety`)."""
        x, y, theta = pose
        if self.turning:
            turn = wrap_angle(self.trajectory.final_pose()[2] - theta)
            count = max(2, int(math.ceil(abs(turn) / 0.1)) + 1)
            headings = theta + turn * np.linspace(0.0, 1.0, count)
            return (np.column_stack((np.full(count, x), np.full(count, y), headings)),
                    np.zeros(count))
        start = self.progress(pose)
        end = min(self.trajectory.length, start + length)
        arcs = np.arange(start + spacing, end + 0.5 * spacing, spacing)
        xs, ys, headings = self.trajectory.sample_arc(np.minimum(arcs, end))
        poses = np.vstack(((x, y, theta), np.column_stack((xs, ys, headings))))
        return poses, np.concatenate(([0.0], arcs - start))

    def reset(self, trajectory, pose, time=0.0, keep_state=False):
        """Start tracking ``trajectory`` from ``pose``, its first point due at ``time`` (timed);
        ``keep_state`` carries the motion in force over (and K_rd's state when the first
        stretch runs in the same direction as the one in force)."""
        check_pose(pose)
        time = check_time(time)
        command, base_velocity = self.last_command, self._base_velocity
        self.trajectory = trajectory
        self._pieces = split_at_cusps(trajectory)
        self._time_origin = time - float(trajectory.t[0])
        self._lost = 0.0
        self._last_time = None
        self._last_scale = 1.0
        self._turn_start = None
        self.goal_reached = False
        self.fault = None
        self.mode = 'tracking'
        self._start_piece(0, pose, time, keep_state, command, base_velocity, at_cusp=False)

    def _start_piece(self, index, pose, time, keep_state, command, base_velocity, at_cusp=True):
        """Reset the law on stretch ``index`` (mirrored if backwards) at node time ``time``;
        the motion in force (``command``, ``base_velocity``, unmirrored) is handed over when
        ``keep_state``; K_rd's state only when the direction stays; the preview's plan, mirrored,
        only ``at_cusp`` of the same path (a new path has a clock of its own)."""
        piece = self._pieces[index]
        sign = -1.0 if piece.reverse else 1.0
        same = sign == self._sign
        self._index, self._sign = index, sign
        due = (self._time_origin + float(piece.trajectory.t[0]) if self.trajectory.timed
               else time)
        plan = self.tracker.plan_state() if at_cusp and keep_state and not same else None
        self.tracker.reset(piece.trajectory, _mirror(pose) if piece.reverse else pose, due,
                           keep_state=keep_state and same, preview_path=self._preview_path(piece, index))
        if keep_state and not same:
            self._hand_over(command, base_velocity)
            self.tracker.resume_plan(plan)

    def _preview_path(self, piece, index):
        """The timed path from stretch ``index`` (``piece``) on to the goal, in its frame of travel
        (headings turned by pi for a stretch driven backwards): the preview plans through the
        cusps ahead, the reversal at each (V < 0 in this frame), as the physical limit does. None
        for the last stretch and untimed paths."""
        path = self.trajectory
        if not path.timed or index + 1 >= len(self._pieces) or path.theta is None:
            return None
        k = piece.first
        return Trajectory(piece.trajectory.name, path.t[k:], path.x[k:], path.y[k:],
                          np.asarray(path.theta[k:]) + (math.pi if piece.reverse else 0.0))

    # -- control -----------------------------------------------------------------------------
    def step(self, time, pose, speed_scale=1.0):
        """One sample at node time ``time`` for the measured ``pose``; ``speed_scale`` in [0, 1]
        (the safety stop's) scales the command and the path's pace. Returns (V, W)."""
        x, y, theta = check_pose(pose)
        if self.trajectory is None:
            raise TrackingInputError('step() before reset(): no trajectory to track')
        time = check_time(time)
        if not 0.0 <= speed_scale <= 1.0:
            raise TrackingInputError('speed_scale must be in [0, 1], got %r' % (speed_scale,))
        if self._last_time is not None and self._last_scale != 1.0:
            # the clock ran at the last sample's scale since then
            self._lost += (1.0 - self._last_scale) * max(0.0, time - self._last_time)
        self._last_time, self._last_scale = time, float(speed_scale)
        if self.goal_reached or self.mode in ('stopped', 'fault'):
            return self._hold(time, (x, y, theta))
        if self.turning:
            return self._turn(time, (x, y, theta), speed_scale)
        if self._index + 1 < len(self._pieces) and self._at_cusp(time, x, y):
            self._start_piece(self._index + 1, pose, time, True, self.last_command,
                              self._base_velocity)
        tracker = self.tracker
        v, w = self._law(time, (x, y, theta), speed_scale)
        self.mode = tracker.mode
        if tracker.fault is not None:
            self.fault = tracker.fault
        elif tracker.goal_reached and self._index + 1 == len(self._pieces):
            if self._heading_error(theta) is None:
                self.goal_reached = True
            else:
                self._turn_start = time
                self.mode = 'turning'
        return v, w

    def _at_cusp(self, time, x, y):
        """True when the stretch in force has reached its cusp: a timed path's clock passed
        it; an untimed path's reference reached it with the robot within cusp_tolerance of it
        along the path (or past it); either when the law declared the stretch's goal."""
        tracker, piece = self.tracker, self.piece
        if tracker.goal_reached:
            return True
        trajectory = piece.trajectory
        if self.trajectory.timed:
            return self.path_time(time) - self._time_origin >= float(trajectory.t[-1])
        if tracker.reference_arc is None or tracker.reference_arc < trajectory.length:
            return False
        xc, yc, heading = trajectory.final_pose()      # heading along the travel
        along = (xc - x) * math.cos(heading) + (yc - y) * math.sin(heading)
        return along <= self.navigation.cusp_tolerance

    def _heading_error(self, theta):
        """The turn [rad] still needed to the final pose's heading, or None when none is asked
        for or it lies within goal_heading_tolerance."""
        if self.goal_heading_tolerance <= 0.0:
            return None
        error = wrap_angle(self.trajectory.final_pose()[2] - theta)
        return error if abs(error) > self.goal_heading_tolerance else None

    def _law(self, time, pose, speed_scale=1.0):
        """The H-infinity law's command on the stretch in force, unmirrored."""
        seen = _mirror(pose) if self.reversing else pose
        v, w = self.tracker.step(self.path_time(time), seen, speed_scale)
        return self._sign * v, w

    def _hold(self, time, pose):
        """At the goal, given up or after a fault: the law's zero command (it holds)."""
        return self._law(time, pose)

    def _turn(self, time, pose, speed_scale):
        """Turn on the spot to the goal heading: the rate the base can still stop from at the
        heading (its lag and angular acceleration limit), at most turn_rate and gain x error;
        the goal at rest within the tolerance."""
        tracker, limits = self.tracker, self.limits
        settings = self.settings
        error = wrap_angle(self.trajectory.final_pose()[2] - pose[2])
        base_w = tracker._base_velocity[1]
        still = max(abs(base_w), abs(tracker.last_command[1])) < settings.goal_speed
        if abs(error) <= self.goal_heading_tolerance and still:
            self.goal_reached = True
            self.mode = 'arriving'
            return self._hold(time, pose)
        if time - self._turn_start > settings.goal_timeout:
            self.mode = 'stopped'
            return self._hold(time, pose)
        # the base turns on for its lag time after a command to stop (towards the goal: less
        # room to brake; away from it: the full error)
        coasting = base_w * math.copysign(1.0, error) * limits.velocity_time_constant
        margin = max(0.0, abs(error) - max(0.0, coasting))
        rate = min(self.navigation.turn_rate, limits.max_angular_velocity,
                   math.sqrt(2.0 * limits.max_angular_acceleration * margin),
                   self.navigation.turn_gain * abs(error))
        w = clamp(math.copysign(rate, error) * speed_scale, limits.max_angular_velocity)
        return tracker.follow(0.0, w)


class NavigationInputs:
    """What a navigation tracker needs besides the path and the odometry pose: the odometry by
    stamp, the map->odom correction from a localiser (``localization``) and the newest scan of a
    safety laser (``scanning``); the pure core of tracker_node's localisation and safety stop.

    ``localization``, ``safety``: the :class:`.localization.LocalizationSettings` and
    :class:`.safety.SafetySettings` (``history`` of the first sizes the odometry kept)."""

    def __init__(self, localization, safety_settings, localizing=False, scanning=False):
        self.history = PoseHistory(localization.history, tolerance=localization.history)
        self.correction = MapOdomCorrection(localization, self.history) if localizing else None
        self.safety = safety_settings
        self.scanning = scanning
        self.scan = None           # (stamp, points in the laser frame)
        self.odometry = None       # the newest odometry pose
        self._control_correction = None   # the correction of the last control_pose in the map
        self._control_jumps = 0           # ... the relocalisations it had taken
        self._control_relocalising = False  # ... and whether it was absorbing one

    def add_odometry(self, stamp, pose):
        """Keep an odometry pose; returns why a localisation waiting for it was refused, or
        None."""
        self.odometry = tuple(pose)
        if self.correction is not None:
            return self.correction.add_odometry(stamp, pose)
        self.history.add(stamp, pose)
        return None

    def add_scan(self, stamp, points):
        """Keep the newest scan's returns (laser frame); returns why it was refused, or None."""
        if self.scan is not None and not stamp > self.scan[0]:
            return 'out of order: stamp %.3f s after %.3f s' % (stamp, self.scan[0])
        self.scan = (float(stamp), points)
        return None

    def advance(self, dt, pose, tracker=None):
        """Move the map->odom correction on by ``dt`` [s] at odometry ``pose``
        (:meth:`.localization.MapOdomCorrection.advance`). A relocalisation is taken at once
        while ``tracker`` plans: :meth:`control_pose` then moves the plan with it, and the plan's
        approach, not the correction's rate, keeps the commands within the acceleration limits
        (the rate would only delay the approach; bench/bench_navigation.py, table 2)."""
        if self.correction is None:
            return None
        return self.correction.advance(dt, pose, at_once=tracker is not None and tracker.plans)

    def control_pose(self, pose, in_map, tracker=None):
        """The odometry ``pose`` in the path's frame: through the correction when ``in_map``.
        With ``tracker``, its plan is moved with the correction's change since the last call
        while that absorbs a relocalisation (:meth:`.hinf.HinfTracker.move_frame`: the plan is
        the robot's in the odometry frame); the low-passed localisation noise is the law's."""
        if not in_map:
            self._control_correction = None
            return pose
        correction = self.correction
        applied = correction.applied
        # (the last step of an absorption ends it: relocalising then was, and is no more)
        relocalised = (correction.relocalising or self._control_relocalising
                       or correction.jumps != self._control_jumps)
        if (tracker is not None and relocalised and self._control_correction is not None
                and applied != self._control_correction):
            tracker.move_frame(compose(applied, inverse(self._control_correction)))
        self._control_correction, self._control_jumps = applied, correction.jumps
        self._control_relocalising = correction.relocalising
        return correction.to_map(pose)

    def speed_scale(self, tracker, pose, now, in_map, slowdown_time, stop_distance, limits,
                    topic='the scan'):
        """(scale, reason): the safety stop for this sample (1, None without a safety laser)."""
        if not self.scanning:
            return 1.0, None
        stale = safety.stale_scan(None if self.scan is None else self.scan[0], now, self.safety,
                                  topic)
        if stale is not None:
            return 0.0, stale
        stamp, points = self.scan
        robot = self.history.at(stamp)
        if robot is None:   # newer than every odometry pose kept: the newest
            robot = self.odometry
        points = safety.returns_in_frame(points, robot, self.safety,
                                         self.correction.applied if in_map else None)
        return safety.check_plan(tracker, pose, points, now, slowdown_time, stop_distance,
                                 limits, self.safety)
