"""The paper's control scheme (Fig. 9, eqs. (54)-(55)) around the discrete controller K_rd.

Every sample T0 the tracker

1. takes the reference at sample n and the aim point at n+1 (by time for a timed trajectory, by
   "virtual time" progress along an untimed path, §1); near a corner the feed-forward turn rate
   is the mean over a window (by time, or by arc length on an untimed path) and the speed
   (on an untimed path the reference's progress) slows into the turn;
2. translates and rotates the error so that the controller always sees the 45 deg operating
   point it was designed for: x_d, y_d of eq. (54) and the model orientation theta_0n of eq. (55);
3. runs K_rd (state carried across samples), adds the reference's own velocities when
   feed-forward is on (a two-degree-of-freedom structure), saturates (V, W) to the robot's speed
   and acceleration limits and conditions the controller state on the command actually applied
   (anti-windup);
4. at the end, changes the desired orientation rather than the controller (§1): the orientation is
   frozen and only the error along the robot's heading is regulated, until the robot rests on the
   final point.

No rclpy here: the tracker node only converts messages and calls :class:`HinfTracker`.
"""
import math
import os
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, require_section
from ..reference.angles import wrap_angle
from .controller_file import load_controller
from .interface import TrackingController, TrackingInputError, check_pose, clamp


@dataclass(frozen=True)
class TrackerSettings:
    """The ``tracker:`` section of config/tracker.yaml (SI units)."""

    feedforward: bool
    feedforward_preview: float
    error_frame: str
    aim_samples: int
    max_position_error: float
    heading_gate: bool
    freeze_radius: float
    max_arrival_heading_error: float
    goal_tolerance: float
    goal_speed: float
    goal_timeout: float
    path_speed: float
    wait_start: float
    wait_stop: float
    # error shaping and corner handling (optional keys; the defaults are the previous behaviour)
    max_along_error: float = 0.0      # [m] limit on the along-reference error; 0: max_position_error
    max_cross_error: float = 0.0      # [m] limit on the cross-reference error; 0: max_position_error
    gate_feedforward: bool = True     # heading gate also scales the feed-forward v_r cos(e_theta)
    turn_window: float = 0.0          # [s] feed-forward w averaged over this window (0: w_r)
    corner_slowdown: float = 0.0      # [-] feed-forward v scaled by cos(k * turn within window)
    controller_file: str = ''         # K_rd file used by make_hinf_tracker ('' = controller.yaml)
    arrival_gate: bool = False        # while arriving, V scaled by cos^2 of the turn to the goal
    corner_scope: str = 'all'         # timed: turn_window acts everywhere or only near 'corners'


_OPTIONAL_SETTINGS = {
    'max_along_error': dict(minimum=0.0), 'max_cross_error': dict(minimum=0.0),
    'gate_feedforward': dict(kind=bool), 'turn_window': dict(minimum=0.0),
    'corner_slowdown': dict(minimum=0.0, maximum=1.0), 'controller_file': dict(kind=str),
    'arrival_gate': dict(kind=bool), 'corner_scope': dict(kind=str)}


def load_tracker_settings(path=None, **overrides):
    """Read config/tracker.yaml; keyword arguments override single settings."""
    path = path or config_path('tracker.yaml')
    section = dict(require_section(load_yaml(path), 'tracker', path), **overrides)
    settings = TrackerSettings(
        feedforward=require(section, 'feedforward', path, kind=bool),
        error_frame=require(section, 'error_frame', path, kind=str),
        feedforward_preview=require(section, 'feedforward_preview', path, minimum=0.0),
        aim_samples=require(section, 'aim_samples', path, kind=int, minimum=1, maximum=50),
        max_position_error=require(section, 'max_position_error', path, positive=True),
        heading_gate=require(section, 'heading_gate', path, kind=bool),
        freeze_radius=require(section, 'freeze_radius', path, positive=True),
        max_arrival_heading_error=require(section, 'max_arrival_heading_error', path,
                                          positive=True),
        goal_tolerance=require(section, 'goal_tolerance', path, positive=True),
        goal_speed=require(section, 'goal_speed', path, positive=True),
        goal_timeout=require(section, 'goal_timeout', path, positive=True),
        path_speed=require(section, 'path_speed', path, positive=True),
        wait_start=require(section, 'wait_start', path, minimum=0.0),
        wait_stop=require(section, 'wait_stop', path, positive=True),
        **{key: require(section, key, path, **options)
           for key, options in _OPTIONAL_SETTINGS.items() if key in section})
    if settings.corner_scope not in ('all', 'corners'):
        raise ConfigError("%s: corner_scope must be 'all' or 'corners'" % path)
    if settings.error_frame not in ('bearing', 'reference'):
        raise ConfigError("%s: error_frame must be 'bearing' or 'reference'" % path)
    if settings.wait_stop <= settings.wait_start:
        raise ConfigError('%s: wait_stop must exceed wait_start' % path)
    if not settings.goal_tolerance < settings.freeze_radius:
        raise ConfigError('%s: goal_tolerance must be smaller than freeze_radius' % path)
    return settings


class _StateSpaceRunner:
    """K_rd with its state, in plain Python (a 3-state controller is cheaper without numpy)."""

    def __init__(self, controller):
        self.a = controller.a.tolist()
        self.b = controller.b.tolist()
        self.c = controller.c.tolist()
        self.d = controller.d.tolist()
        # C+ = C^T (C C^T)^-1: the smallest state change that makes C x match an applied output.
        c = controller.c
        self.c_pinv = (c.T @ np.linalg.inv(c @ c.T)).tolist()
        self.n = controller.states
        self.x = [0.0] * self.n

    def reset(self):
        self.x = [0.0] * self.n

    def output(self, e):
        return [sum(ci[j] * self.x[j] for j in range(self.n)) + sum(di[j] * e[j] for j in range(3))
                for ci, di in zip(self.c, self.d)]

    def advance(self, e, output_wanted, output_applied):
        """x <- A (x + C+ (u_applied - u_wanted)) + B e: the state conditioned on what was applied."""
        delta = [output_applied[0] - output_wanted[0], output_applied[1] - output_wanted[1]]
        x = [self.x[i] + self.c_pinv[i][0] * delta[0] + self.c_pinv[i][1] * delta[1]
             for i in range(self.n)]
        self.x = [sum(ai[j] * x[j] for j in range(self.n)) + sum(bi[j] * e[j] for j in range(3))
                  for ai, bi in zip(self.a, self.b)]


class HinfTracker(TrackingController):
    """The robust tracker of Fig. 9: eqs. (54)-(55) around K_rd, with feed-forward and arrival."""

    name = 'hinf'

    def __init__(self, controller, limits, settings):
        super().__init__(limits, controller.sample_time)
        self.controller = controller
        self.settings = settings
        self._runner = _StateSpaceRunner(controller)
        self._cos0 = math.cos(controller.operating_heading)
        self._sin0 = math.sin(controller.operating_heading)
        self.mode = 'idle'
        self.last_command = (0.0, 0.0)
        self.last_error = None

    @property
    def reference_arc(self):
        """Arc length [m] of the virtual-time reference along an untimed path (its progress,
        §1), or None for a timed trajectory (and before :meth:`reset`)."""
        trajectory = getattr(self, 'trajectory', None)
        if trajectory is None or trajectory.timed:
            return None
        return self._arc

    # -- reference ---------------------------------------------------------------------------
    def reset(self, trajectory, pose, time=0.0, keep_state=False):
        """Start tracking ``trajectory``; ``keep_state`` carries K_rd's state and the last command
        over (bumpless switch when a new reference replaces the current one, e.g. every scan
        while following a leader)."""
        x, y, _ = check_pose(pose)
        if not math.isfinite(time):
            raise TrackingInputError('time must be finite, got %r' % (time,))
        last_command = self.last_command if keep_state else (0.0, 0.0)
        self.trajectory = trajectory
        if not keep_state:
            self._runner.reset()
        self._time_origin = float(time) - float(trajectory.t[0])
        if trajectory.timed:
            # plain-Python copies for the per-step arc-length interpolation (cheaper than np.interp)
            self._times = trajectory.t.tolist()
            self._arcs = trajectory.arc_lengths.tolist()
        else:
            self._path_arcs = trajectory.arc_lengths.tolist()
            if trajectory.theta is None:
                # the path's own direction: constant on each segment, turning at the vertices
                dx, dy = np.diff(trajectory.x), np.diff(trajectory.y)
                self._path_headings = np.unwrap(np.arctan2(dy, dx)).tolist()
                self._path_heading_linear = False
            else:
                self._path_headings = np.unwrap(trajectory.theta).tolist()
                self._path_heading_linear = True
        self._corner_times = self._find_corners(trajectory) if trajectory.timed else []
        self._final = trajectory.final_pose()
        self._arc = trajectory.project(x, y)[0] if not trajectory.timed else 0.0
        self._end_time = None
        self._frozen_heading = None
        self._previous_pose = None
        self.goal_reached = False
        self.mode = 'tracking'
        self.last_command = last_command
        self.last_error = None

    def _reference(self, time, x, y):
        """(ref x, ref y, ref heading, aim x, aim y, v_r, w_r, ended) at this sample."""
        trajectory = self.trajectory
        settings = self.settings
        if trajectory.timed:
            tau = time - self._time_origin
            xr, yr, thr, vr, wr = trajectory.sample(tau)
            if settings.error_frame == 'bearing':
                aim = trajectory.sample(tau + settings.aim_samples * self.sample_time)
            else:
                aim = (xr, yr)          # the aim point of eq. (55) is only used by 'bearing'
            if settings.feedforward_preview > 0.0:
                _, _, _, vr, wr = trajectory.sample(tau + settings.feedforward_preview)
            if settings.turn_window > 0.0 and vr != 0.0 and (
                    settings.corner_scope != 'corners' or self._near_corner(tau)):
                # the reference's mean turn rate over a window: a corner's turn spread over the
                # window instead of the two 0.05 s segments next to it
                half = 0.5 * settings.turn_window
                centre = tau + settings.feedforward_preview
                before = trajectory.sample(max(centre - half, float(trajectory.t[0])))[2]
                after = trajectory.sample(centre + half)[2]
                turn = wrap_angle(after - before)
                wr = turn / settings.turn_window
                if settings.corner_slowdown > 0.0:
                    # slow down through a sharp turn so the base can turn it near the path
                    vr *= max(0.0, math.cos(settings.corner_slowdown * turn))
            return xr, yr, thr, aim[0], aim[1], vr, wr, tau >= self._times[-1]
        # virtual time: advance along the path only as fast as the robot keeps up
        xr, yr, _ = trajectory.sample_arc(self._arc)
        error = math.hypot(xr - x, yr - y)
        keep_up = clamp((settings.wait_stop - error) / (settings.wait_stop - settings.wait_start),
                        1.0)
        speed = settings.path_speed * max(0.0, keep_up)
        if settings.turn_window > 0.0:
            # corner handling by arc length: the path's turn over the stretch the reference
            # covers in turn_window at path_speed, centred feedforward_preview ahead; the
            # reference itself slows into a sharp turn (virtual time slows at corners)
            half = 0.5 * settings.path_speed * settings.turn_window
            centre = self._arc + settings.path_speed * settings.feedforward_preview
            turn = self._path_heading(centre + half) - self._path_heading(centre - half)
            if settings.corner_slowdown > 0.0:
                speed *= max(0.0, math.cos(settings.corner_slowdown * turn))
            self._arc = min(trajectory.length, self._arc + speed * self.sample_time)
            xr, yr, _ = trajectory.sample_arc(self._arc)
            thr = wrap_angle(self._path_heading(self._arc))
            wr = speed * turn / (2.0 * half)
        else:
            self._arc = min(trajectory.length, self._arc + speed * self.sample_time)
            xr, yr, thr = trajectory.sample_arc(self._arc)
        step = settings.path_speed * self.sample_time * settings.aim_samples
        xa, ya, tha = trajectory.sample_arc(self._arc + step)
        if settings.turn_window <= 0.0:
            wr = (speed * wrap_angle(tha - thr) / step if self._arc + step <= trajectory.length
                  else 0.0)
        ended = self._arc >= trajectory.length
        return xr, yr, thr, xa, ya, (0.0 if ended else speed), wr, ended

    def _path_heading(self, s):
        """Heading [rad, unwrapped] of an untimed path at arc length ``s`` (clamped to the path):
        the segment's direction, or the given headings interpolated linearly in arc length."""
        arcs, headings = self._path_arcs, self._path_headings
        if s <= arcs[0]:
            return headings[0]
        if s >= arcs[-1]:
            return headings[-1]
        i = bisect_right(arcs, s) - 1
        if not self._path_heading_linear:
            return headings[i]
        return headings[i] + (s - arcs[i]) * (headings[i + 1] - headings[i]) / (
            arcs[i + 1] - arcs[i])

    def _find_corners(self, trajectory):
        """Times [s] of the timed trajectory's corners: its tabulated segments that turn faster
        than the base can (|w_r| above max_angular_velocity)."""
        t = trajectory.t
        rates = np.diff(np.unwrap(trajectory.headings)) / np.diff(t)
        corners = np.flatnonzero(np.abs(rates) > self.limits.max_angular_velocity)
        return (0.5 * (t[corners] + t[corners + 1])).tolist()

    def _near_corner(self, tau):
        """True if a corner lies within the turn window centred feedforward_preview ahead."""
        corners = self._corner_times
        centre = tau + self.settings.feedforward_preview
        half = 0.5 * self.settings.turn_window
        i = bisect_right(corners, centre - half)
        return i < len(corners) and corners[i] <= centre + half

    # -- control -----------------------------------------------------------------------------
    def step(self, time, pose):
        x, y, theta = check_pose(pose)
        if self.trajectory is None:
            raise TrackingInputError('step() before reset(): no trajectory to track')
        if not math.isfinite(time):
            raise TrackingInputError('time must be finite, got %r' % (time,))
        if self.goal_reached or self.mode == 'stopped':
            self.last_command = (0.0, 0.0)
            return 0.0, 0.0
        settings, limits = self.settings, self.limits
        xr, yr, thr, xa, ya, vr, wr, ended = self._reference(time, x, y)
        xf, yf, _ = self._final
        to_goal = math.hypot(xf - x, yf - y)
        if ended and self._end_time is None:
            self._end_time = time
        if ended and self.mode == 'tracking':
            self.mode = 'arriving'
            self._frozen_heading = None

        if self.mode == 'arriving':
            # §1: change the desired orientation instead of the controller. Outside freeze_radius
            # the robot faces the goal (or faces away from it and backs up, whichever is the
            # smaller turn); inside, the orientation is frozen so the bearing cannot flip.
            if to_goal > settings.freeze_radius:
                desired = math.atan2(yf - y, xf - x)
                if abs(wrap_angle(desired - theta)) > 0.5 * math.pi:
                    desired = wrap_angle(desired + math.pi)
                self._frozen_heading = None
            else:
                if self._frozen_heading is None:
                    self._frozen_heading = theta
                desired = self._frozen_heading
            along = (xf - x) * math.cos(theta) + (yf - y) * math.sin(theta)
            distance = clamp(along, settings.max_along_error or settings.max_position_error)
            # turning on the spot, the loop lacks the V-coupling it was designed with
            arrival_turn = wrap_angle(desired - theta)
            heading_error = clamp(arrival_turn, settings.max_arrival_heading_error)
            feedforward = (0.0, 0.0)
        else:
            feedforward = ((vr * math.cos(wrap_angle(thr - theta)), wr)
                           if settings.feedforward else (0.0, 0.0))
        if self.mode == 'arriving':
            error = (distance * self._cos0, distance * self._sin0, heading_error)
        elif settings.error_frame == 'reference':
            # the world error rotated so that the reference heading lies at theta0 = 45 deg
            dx, dy = xr - x, yr - y
            norm = math.hypot(dx, dy)
            if settings.max_along_error > 0.0 or settings.max_cross_error > 0.0:
                # separate limits along and across the reference heading: catch up along the
                # path quickly without a large W from a clamped lateral error
                ct, st = math.cos(thr), math.sin(thr)
                along = clamp(ct * dx + st * dy,
                              settings.max_along_error or settings.max_position_error)
                cross = clamp(-st * dx + ct * dy,
                              settings.max_cross_error or settings.max_position_error)
                c0, s0 = self._cos0, self._sin0
                heading_error = wrap_angle(thr - theta)
                error = (c0 * along - s0 * cross, s0 * along + c0 * cross, heading_error)
            else:
                if norm > settings.max_position_error:
                    dx = dx * settings.max_position_error / norm
                    dy = dy * settings.max_position_error / norm
                rot = self.controller.operating_heading - thr
                c, s = math.cos(rot), math.sin(rot)
                heading_error = wrap_angle(thr - theta)
                error = (c * dx - s * dy, s * dx + c * dy, heading_error)
        else:
            # eq. (54): distance to the reference at n; eq. (55): orientation towards n+1
            distance = min(math.hypot(xr - x, yr - y), settings.max_position_error)
            if math.hypot(xa - x, ya - y) > 1e-9:
                bearing = math.atan2(ya - y, xa - x)
            else:
                bearing = thr
            heading_error = wrap_angle(bearing - theta)
            error = (distance * self._cos0, distance * self._sin0, heading_error)
        wanted = self._runner.output(error)
        v = wanted[0] + feedforward[0]
        w = wanted[1] + feedforward[1]
        if settings.heading_gate and self.mode == 'tracking':
            gate = max(0.0, math.cos(heading_error))
            v = v * gate if settings.gate_feedforward else wanted[0] * gate + feedforward[0]
        elif settings.arrival_gate and self.mode == 'arriving':
            # turn towards the goal before driving to it: the along-heading error alone lets a
            # soft W loop circle the goal
            v *= max(0.0, math.cos(arrival_turn)) ** 2
        if v > 0.0:
            v = min(v, self._stopping_speed(time, x, y, xr, yr, to_goal))
        v, w = self._limit(v, w)
        self._runner.advance(error, wanted, (v - feedforward[0], w - feedforward[1]))

        previous, self._previous_pose = self._previous_pose, (x, y, theta)
        moving = (previous is None or
                  math.hypot(x - previous[0], y - previous[1]) > settings.goal_speed * self.sample_time
                  or abs(wrap_angle(theta - previous[2])) > settings.goal_speed * self.sample_time)
        if self.mode == 'arriving' and to_goal < settings.goal_tolerance and not moving \
                and abs(v) < settings.goal_speed and abs(w) < settings.goal_speed:
            self.goal_reached = True
            v = w = 0.0
        elif self._end_time is not None and time - self._end_time > settings.goal_timeout:
            self.mode = 'stopped'
            v = w = 0.0
        self.last_command = (v, w)
        self.last_error = error
        return v, w

    def _stopping_speed(self, time, x, y, xr, yr, to_goal):
        """Largest forward speed from which the base still stops at the final point.

        The remaining distance is the reference's remaining arc plus the robot's distance to the
        reference (just the distance to the goal once arriving); the base needs v tau for its
        velocity lag and v^2 / (2 a) to brake.
        """
        if self.mode == 'arriving':
            remaining = to_goal
        else:
            trajectory = self.trajectory
            if trajectory.timed:
                arc = self._arc_at(time - self._time_origin)
            else:
                arc = self._arc
            remaining = trajectory.length - arc + math.hypot(xr - x, yr - y)
        limits = self.limits
        margin = max(0.0, remaining - abs(self.last_command[0]) * limits.velocity_time_constant)
        return math.sqrt(2.0 * limits.max_linear_acceleration * margin)

    def _arc_at(self, tau):
        """Reference arc length [m] at trajectory time ``tau``: np.interp(tau, t, arc_lengths)."""
        times, arcs = self._times, self._arcs
        if tau <= times[0]:
            return arcs[0]
        if tau >= times[-1]:
            return arcs[-1]
        i = bisect_right(times, tau) - 1
        return arcs[i] + (tau - times[i]) * (arcs[i + 1] - arcs[i]) / (times[i + 1] - times[i])

    def _limit(self, v, w):
        """Speed limits, then acceleration limits relative to the previous command."""
        limits, dt = self.limits, self.sample_time
        v = clamp(v, limits.max_linear_velocity)
        w = clamp(w, limits.max_angular_velocity)
        v_prev, w_prev = self.last_command
        v = v_prev + clamp(v - v_prev, limits.max_linear_acceleration * dt)
        w = w_prev + clamp(w - w_prev, limits.max_angular_acceleration * dt)
        return v, w


def resolve_controller_file(settings, controller_file=None):
    """Path of the K_rd file a tracker with ``settings`` uses: ``controller_file`` if given
    (non-empty), else the ``controller_file`` setting of tracker.yaml, else controller.yaml; a bare
    name that is not an existing file is looked up in the packaged config/."""
    controller_file = controller_file or settings.controller_file or 'controller.yaml'
    if not os.path.isabs(controller_file) and not os.path.exists(controller_file):
        controller_file = config_path(controller_file)   # a bare name: the packaged config/
    return controller_file


def make_hinf_tracker(limits, controller_file=None, settings_file=None, **overrides):
    """The default H-infinity tracker: tracker.yaml + the controller it names (``controller_file``
    setting, a path or a name in config/) + the robot's limits. An explicit ``controller_file``
    argument wins."""
    settings = load_tracker_settings(settings_file, **overrides)
    return HinfTracker(load_controller(resolve_controller_file(settings, controller_file)),
                       limits, settings)
