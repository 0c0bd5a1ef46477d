"""The paper's control scheme (Fig. 9, eqs. (54)-(55)) around the discrete controller K_rd.

Every sample T0 the tracker

1. takes the reference at this sample and a feed-forward command (``feedforward``):
   ``preview`` (default, timed references): :class:`.preview.PreviewPlanner` plans, over a
   receding horizon of the timed path, the commands the base can execute (the robot file's lag,
   delay, gains, speed and acceleration limits) from its own nominal state, started where the
   robot is; the reference handed to K_rd is the plan's nominal pose and the feed-forward its
   first command, so K_rd only rejects what the plan did not foresee (an untimed path too, along
   a timing of its own: :meth:`HinfTracker._time_path`, its clock waiting for the robot).
   ``lag``: the reference at this sample (by time, or by
   "virtual time" progress along an untimed path, §1) and its velocities one velocity-lag time
   constant (+ the command delay) ahead, so that they act through the base's lag on time; only
   where the reference turns faster than the base can (a corner of the abrupt path; every vertex
   of an untimed polyline) is the feed-forward turn rate the mean over a window and the speed
   slowed into the turn.
   ``none``: no feed-forward;
2. translates and rotates the error so that the controller sees the operating point theta0 it was
   designed for (eq. (7)). ``error_frame: robot`` (default) rotates the world so that the robot's
   own heading lies at theta0, the point the model of eq. (3) is linearised at, whatever the
   heading error; ``reference`` puts the reference heading there; ``bearing`` is eqs. (54)-(55)
   literally (the distance along 45 deg, the orientation towards the reference at n+1);
3. runs K_rd (state carried across samples), adds the feed-forward velocities (a
   two-degree-of-freedom structure) and limits (V, W) to what the base can follow: the speed
   limits, and a command no further from the base's predicted velocity than its acceleration
   limit times its lag time constant, which is where the base's own acceleration limit takes
   over (the base then accelerates at its limit, no faster and no later). The controller state
   is conditioned on the command actually applied (anti-windup);
4. at the end, changes the desired orientation rather than the controller (§1): the robot faces
   the final point, within ``freeze_radius`` the orientation is frozen and only the error along
   the robot's heading is regulated, until the robot rests on the final point.

Every number that reaches the command is checked: a non-finite reference, error, controller
state or command stops the robot (zero command) and sets :attr:`HinfTracker.fault`; the
controller state is then reset. No rclpy here: the tracker node only converts messages and calls
:class:`HinfTracker`.
"""
import math
import os
from bisect import bisect_right
from operator import mul
from dataclasses import dataclass

import numpy as np

from ..config import (ConfigError, config_path, load_yaml, require, require_list,
                      require_section)
from ..reference.angles import wrap_angle
from ..reference.frames import compose
from ..reference.trajectories import Trajectory, TrajectoryError
from ..sim.simulator import band_time, lag_step
from .controller_file import ControllerFileError, load_controller
from .interface import TrackingController, TrackingInputError, check_pose, check_time, clamp
from .preview import PreviewError, PreviewPlanner

ERROR_FRAMES = ('robot', 'reference', 'bearing')
FEEDFORWARDS = ('preview', 'lag', 'none')


@dataclass(frozen=True)
class PreviewSettings:
    """The ``tracker.preview:`` section of config/tracker.yaml (:class:`.preview.PreviewPlanner`)."""

    horizon: float                  # s
    fine: float                     # s, every period's command free this far ahead
    block: float                    # s, beyond: one command per block
    iterations: int                 # Gauss-Newton steps per period
    substeps: int                   # kinematics substeps per period
    smoothness: tuple               # (V, W) weights of a command change
    acceleration_weight: float      # weight of the acceleration-limit penalty
    cross_weight: float             # extra weight of the error across the reference heading
    end_heading_weight: float       # m/rad, weight of the heading held at the path's end


_PREVIEW_SETTINGS = {
    'horizon': dict(positive=True),
    'fine': dict(positive=True),
    'block': dict(positive=True),
    'iterations': dict(kind=int, minimum=1, maximum=20),
    'substeps': dict(kind=int, minimum=1, maximum=20),
    'acceleration_weight': dict(positive=True),
    'cross_weight': dict(minimum=0.0),
    'end_heading_weight': dict(minimum=0.0),
}


@dataclass(frozen=True)
class TrackerSettings:
    """The ``tracker:`` section of config/tracker.yaml (SI units)."""

    feedforward: str
    error_frame: str
    aim_samples: int
    max_position_error: float
    max_along_error: float
    max_cross_error: float
    heading_gate: bool
    turn_window: float
    corner_slowdown: float
    freeze_radius: float
    max_arrival_heading_error: float
    goal_tolerance: float
    goal_speed: float
    goal_timeout: float
    path_speed: float
    wait_start: float
    wait_stop: float
    preview: PreviewSettings
    # K_rd file (or files: a speed schedule) make_hinf_tracker loads ('' = controller.yaml)
    controller_file: object = ''


_SETTINGS = {
    'feedforward': dict(kind=str),
    'error_frame': dict(kind=str),
    'aim_samples': dict(kind=int, minimum=1, maximum=50),
    'max_position_error': dict(positive=True),
    'max_along_error': dict(positive=True),
    'max_cross_error': dict(positive=True),
    'heading_gate': dict(kind=bool),
    'turn_window': dict(minimum=0.0),
    'corner_slowdown': dict(minimum=0.0, maximum=1.0),
    'freeze_radius': dict(positive=True),
    'max_arrival_heading_error': dict(positive=True),
    'goal_tolerance': dict(positive=True),
    'goal_speed': dict(positive=True),
    'goal_timeout': dict(positive=True),
    'path_speed': dict(positive=True),
    'wait_start': dict(minimum=0.0),
    'wait_stop': dict(positive=True),
}


def _controller_files(value, path):
    """The ``controller_file`` setting: one file name, or a list of them (a speed schedule)."""
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)) and value and all(
            isinstance(item, str) and item for item in value):
        return tuple(value)
    raise ConfigError('%s: controller_file must be a file name or a non-empty list of file '
                      'names, got %r' % (path, value))


def _preview_settings(section, path):
    """The ``preview:`` mapping of the tracker section (a :class:`PreviewSettings` passes as is)."""
    preview = section.get('preview')
    if isinstance(preview, PreviewSettings):
        return preview
    if not isinstance(preview, dict):
        raise ConfigError('%s: tracker.preview must be a mapping, got %r' % (path, preview))
    unknown = sorted(set(preview) - set(_PREVIEW_SETTINGS) - {'smoothness'})
    if unknown:
        raise ConfigError('%s: unknown tracker.preview setting(s) %s' % (path, ', '.join(unknown)))
    values = {key: require(preview, key, 'tracker.preview in %s' % path, **options)
              for key, options in _PREVIEW_SETTINGS.items()}
    smoothness = require_list(preview, 'smoothness', 'tracker.preview in %s' % path, length=2)
    if min(smoothness) < 0.0:
        raise ConfigError('%s: tracker.preview.smoothness must be >= 0, got %r' % (
            path, smoothness))
    return PreviewSettings(smoothness=tuple(smoothness), **values)


def load_tracker_settings(path=None, **overrides):
    """Read config/tracker.yaml; keyword arguments override single settings. An unknown key
    (in the file or the overrides) is refused, so a misspelt or retired setting is never
    silently ignored."""
    path = path or config_path('tracker.yaml')
    section = dict(require_section(load_yaml(path), 'tracker', path), **overrides)
    unknown = sorted(set(section) - set(_SETTINGS) - {'controller_file', 'preview'})
    if unknown:
        raise ConfigError('%s: unknown tracker setting(s) %s (known: %s)' % (
            path, ', '.join(unknown), ', '.join(sorted(set(_SETTINGS) | {'preview'}))))
    values = {key: require(section, key, path, **options) for key, options in _SETTINGS.items()}
    if values['feedforward'] not in FEEDFORWARDS:
        raise ConfigError('%s: feedforward must be one of %s, got %r' % (
            path, ', '.join(FEEDFORWARDS), values['feedforward']))
    values['preview'] = _preview_settings(section, path)
    if 'controller_file' in section:
        values['controller_file'] = _controller_files(section['controller_file'], path)
    settings = TrackerSettings(**values)
    if settings.error_frame not in ERROR_FRAMES:
        raise ConfigError('%s: error_frame must be one of %s, got %r' % (
            path, ', '.join(ERROR_FRAMES), settings.error_frame))
    if settings.wait_stop <= settings.wait_start:
        raise ConfigError('%s: wait_stop must exceed wait_start' % path)
    return settings


class _StateSpaceRunner:
    """K_rd with its state, in plain Python (a 3- to 9-state controller is cheaper without numpy).

    Each row is one dot product over [x, e] (output) or [x, delta, e] (update), with
    x <- A (x + C+ delta) + B e folded into [A, A C+, B]."""

    def __init__(self, controller):
        a, b, c, d = controller.a, controller.b, controller.c, controller.d
        # C+ = C^T (C C^T)^-1: the smallest state change that makes C x match an applied output.
        c_pinv = c.T @ np.linalg.inv(c @ c.T)
        self.d = d.tolist()
        self.c_pinv = c_pinv.tolist()
        self._output_rows = np.hstack([c, d]).tolist()
        self._update_rows = np.hstack([a, a @ c_pinv, b]).tolist()
        self.n = controller.states
        self.x = [0.0] * self.n

    def reset(self):
        self.x = [0.0] * self.n

    def match(self, output, e):
        """x <- C+ (u - D e): the state closest to zero whose output for ``e`` is ``output``
        (a bumpless switch from another controller of a speed schedule)."""
        target = [output[0] - sum(map(mul, self.d[0], e)),
                  output[1] - sum(map(mul, self.d[1], e))]
        self.x = [row[0] * target[0] + row[1] * target[1] for row in self.c_pinv]

    def output(self, e):
        z = self.x + list(e)
        rows = self._output_rows
        return [sum(map(mul, rows[0], z)), sum(map(mul, rows[1], z))]

    def advance(self, e, output_wanted, output_applied):
        """x <- A (x + C+ (u_applied - u_wanted)) + B e: the state conditioned on what was applied."""
        z = self.x + [output_applied[0] - output_wanted[0], output_applied[1] - output_wanted[1]]
        z.extend(e)
        self.x = [sum(map(mul, row, z)) for row in self._update_rows]


class HinfTracker(TrackingController):
    """The robust tracker of Fig. 9: K_rd in the rotated error frame of eqs. (54)-(55), with
    feed-forward, limits the base can follow, and arrival by a change of desired orientation."""

    name = 'hinf'

    def __init__(self, controller, limits, settings):
        super().__init__(limits, controller.sample_time)
        if not math.isfinite(controller.operating_heading):
            raise ControllerFileError('the controller\'s operating heading theta0 must be finite, '
                                      'got %r' % (controller.operating_heading,))
        self.controller = controller
        self.settings = settings
        # a speed schedule runs one K_rd at a time: the one whose verified speed range holds
        # the base's speed
        scheduled = getattr(controller, 'controllers', (controller,))
        self._runners = [_StateSpaceRunner(member) for member in scheduled]
        self._speed_ranges = [member.speed_range or (0.0, math.inf) for member in scheduled]
        self._active = 0
        self._runner = self._runners[0]
        self._feedback = (0.0, 0.0)
        self._cos0 = math.cos(controller.operating_heading)
        self._sin0 = math.sin(controller.operating_heading)
        self._lag = float(limits.velocity_time_constant)
        # the feed-forward is sampled this far ahead [s]: a command acts after the base's
        # command_delay and is followed after its lag (a Neato-like base with its free fit, 0.071 s
        # lag + 0.368 s delay: 104 mm RMS on the abrupt path instead of 125 with the lag alone);
        # a command may be band_time times the acceleration limit away from the base's
        # predicted velocity [s] (both from the robot file; bench/bench_ablation.py varies them)
        self._preview = self._lag + float(limits.command_delay)
        self._command_horizon = band_time(self._lag, self.sample_time)
        # the virtual-time reference's speed-up per sample: what the base gains in a sample on
        # a command at the edge of its band (the band of step 3), so that the base, ramping at
        # its limit, keeps up
        rise = float(limits.max_linear_acceleration)
        self._ramp_step = lag_step(0.0, rise * self._command_horizon, self.sample_time,
                                   self._lag, rise)[0]
        # feedforward 'preview': the commands the base can follow, planned over a receding
        # horizon of a timed reference (control/preview.py); 'lag' samples the reference's own
        # velocities self._preview ahead (also the warm start of the plan, and untimed paths)
        preview = settings.preview
        self._planner = (PreviewPlanner(limits, self.sample_time, preview.horizon,
                                        substeps=preview.substeps,
                                        smoothness=preview.smoothness,
                                        iterations=preview.iterations,
                                        acceleration_weight=preview.acceleration_weight,
                                        cross_weight=preview.cross_weight,
                                        hold_weight=preview.end_heading_weight,
                                        fine=preview.fine, block=preview.block)
                         if settings.feedforward == 'preview' else None)
        self._planning = False
        self._reset_on_arrival = True
        self._speed_scale = 1.0
        self.mode = 'idle'
        self._approach = 0   # periods left of the approach after a relocalisation moved the plan
        self._untimed = None     # the untimed path while its timing of its own is tracked
        self._timing_pending = False   # that timing is due at the next step
        self._relocalised = False      # ... after a relocalisation: its plan is an approach
        self.last_command = (0.0, 0.0)
        self.last_error = None
        self.fault = None
        self._base_velocity = (0.0, 0.0)

    @property
    def reference_arc(self):
        """Arc length [m] of the virtual-time reference along an untimed path (its progress,
        §1), or None for a timed trajectory (and before :meth:`reset`)."""
        trajectory = getattr(self, 'trajectory', None)
        if trajectory is None or (trajectory.timed and self._untimed is None):
            return None
        return self._arc

    def take_over(self, previous):
        """Continue from the motion of ``previous`` (the tracker this one replaces, e.g. after a
        parameter change while tracking): its last command and the base's predicted velocity,
        so the first commands stay within what the base can follow (bumpless)."""
        self.last_command = previous.last_command
        self._base_velocity = previous._base_velocity

    @property
    def plans(self):
        """True while the law follows the preview's plan (a timed path, ``feedforward:
        preview``, before the arrival at its end): then :meth:`move_frame` moves the plan, whose
        approach keeps the command changes within the acceleration limits."""
        return self._planning and self.mode == 'tracking'

    @property
    def can_time(self):
        """True while an untimed path is tracked by its virtual-time reference and the preview
        could plan it (``feedforward: preview``, before the arrival at its end): it gets a timing
        of its own (:meth:`_give_timing`) at the next :meth:`step`."""
        trajectory = getattr(self, 'trajectory', None)
        return (self._planner is not None and trajectory is not None and self.mode == 'tracking'
                and (not trajectory.timed or self._untimed is not None))

    def move_frame(self, motion):
        """The poses handed to :meth:`step` moved by the rigid ``motion`` (x, y, theta) of their
        frame (a relocalisation: the map->odom correction changed, and with it the robot's map
        pose): the preview's nominal base moves alike, so it stays where it was relative to the
        robot and the next plan is the approach from there to the path, within what the base can
        do; the H-infinity loop is not handed the jump. Nothing while the preview does not plan
        (``feedforward: lag``/``none``, references replaced while tracking, the arrival at a
        path's end: :attr:`plans`, :attr:`can_time`). An untimed path the preview could plan
        (:attr:`can_time`) gets a timing of its own at the next :meth:`step`, from the robot's
        pose then (already the moved one), and the approach is planned along it; one that has a
        timing is timed afresh and its plan moved."""
        if self._untimed is not None and self.plans and self._plan_time is not None:
            # already timed: timed afresh from where its reference was at the last step (the
            # plan's clock then), so the timing covers the approach that starts now
            self._time_afresh()
        elif self.can_time:
            self._timing_pending = self._relocalised = True
            return
        if not self.plans:
            return
        self._start_approach()
        planner = self._planner
        x, y, _ = compose(motion, planner.pose)
        planner.pose = (x, y, planner.pose[2] + motion[2])      # the plan's heading unwrapped
        if planner.poses is not None:
            planner.poses = np.array([compose(motion, pose)[:2] + (pose[2] + motion[2],)
                                      for pose in planner.poses])

    def _start_approach(self):
        """For one horizon the plan is an approach: its command changes within the acceleration
        limits (and the commands too, :meth:`step`)."""
        planner = self._planner
        self._approach = planner.steps
        planner.limit_changes((self.limits.max_linear_acceleration * self.sample_time,
                               self.limits.max_angular_acceleration * self.sample_time))

    def _give_timing(self, time, pose, approach=False):
        """Give the untimed path a timing of its own and plan along it, as a timed path is: from
        where the virtual-time reference is at ``time`` (:meth:`_time_path`). The preview's
        nominal base starts at the robot's ``pose`` with the motion in force and K_rd's state is
        kept; after a relocalisation (``approach``, :meth:`move_frame`) the plan is an approach
        (:meth:`_start_approach`). The timing covers two horizons at most (a bounded cost,
        however long the path) and is timed afresh from where its reference is once one is left
        (:meth:`step`). Nothing when no path is left to time."""
        if not self._time_path(self._arc, self._base_velocity[0]):
            return
        self._time_origin = float(time)
        self._corner_times = []
        self._planning, self._preview_path = True, None
        self._planner.allow_reverse(False, braking=True)
        self._start_plan(pose, True, self.last_command, self._base_velocity)
        if approach:
            self._start_approach()

    def _time_path(self, start, speed):
        """Track a timing of the untimed path from arc ``start`` on (time 0 there) instead of the
        path: the speed a base can drive it at, sample by sample from ``speed`` [m/s] (the base's,
        below 0 while it still moves the other way after a cusp: the timing waits until it
        would have stopped), growing by at most what the base gains in a sample at its
        acceleration limit (:meth:`_ramped`), at most path_speed slowed into turns
        (:meth:`_corner_factor`), and braking into the end of the path (a stretch's cusp, or
        the goal) within what the base can; two horizons of it at most, up to the end. False
        (nothing changed) when no path is left to time."""
        path = self.trajectory if self._untimed is None else self._untimed
        period, length = self.sample_time, path.length
        arc, speed = min(length, start), float(speed)
        arcs, speeds = [arc], [speed]
        for _ in range(2 * self._planner.steps + 1):
            speed = min(self.settings.path_speed * self._corner_factor(arc),
                        self._reachable_speed(speed, length - arc))
            arc = min(length, arc + max(0.0, speed) * period)
            arcs.append(arc)
            speeds.append(speed)
            if arc >= length:
                break
        arcs = np.array(arcs)
        if not arcs[-1] > arcs[0] + 1e-9:
            return False
        times = period * np.arange(arcs.size)
        x, y, theta = path.sample_arc(arcs)
        timed = Trajectory(path.name, times, x, y, theta)
        self._untimed, self._timing_arc = path, float(arcs[0])
        self._timing_speeds = (times.tolist(), speeds)
        self._timing_to_end = bool(arcs[-1] >= length - 1e-9)
        self.trajectory = timed
        self._times, self._arcs = timed.t.tolist(), timed.arc_lengths.tolist()
        return True

    def _time_afresh(self):
        """Time the untimed path afresh from where its timing's reference was at the last step
        (the plan's clock then), at the timing's speed there; the plan goes on."""
        last = self._time_origin + self._plan_time
        speed = float(np.interp(self._plan_time, *self._timing_speeds))
        if self._time_path(self._arc, speed):
            self._time_origin, self._plan_time = last, 0.0

    def _run_timing_clock(self, x, y):
        """The clock of an untimed path's timing slows and stops, as the virtual-time reference
        does, while the robot at (x, y) falls behind the plan's nominal pose (what K_rd holds it
        to) by wait_start .. wait_stop: the reference waits for the robot. (A safety stop's
        speed scale slows it in the caller, as a timed path's clock: control.navigation.)"""
        settings = self.settings
        nominal = self._planner.pose
        keep_up = clamp((settings.wait_stop - math.hypot(nominal[0] - x, nominal[1] - y)) /
                        (settings.wait_stop - settings.wait_start), 1.0)
        self._time_origin += (1.0 - max(0.0, keep_up)) * self.sample_time

    def _end_timing(self, pose):
        """Back from the timing of :meth:`_give_timing` to the untimed path's virtual-time
        reference (K_rd's state and the motion in force kept), the reference at the foot of the
        plan's nominal pose, which K_rd held the robot to."""
        path, nominal = self._untimed, self._planner.pose
        self._approach = 0
        self._planner.limit_changes(None)
        self.reset(path, (nominal[0], nominal[1], pose[2]), keep_state=True)
        # on at the speed the timing ran at (no ramp: the plan's approach brought the base to it)
        self._virtual_speed = self._advance = self.settings.path_speed * \
            self._corner_factor(self._arc)

    # -- reference ---------------------------------------------------------------------------
    def reset(self, trajectory, pose, time=0.0, keep_state=False, preview_path=None):
        """Start tracking ``trajectory``; ``keep_state`` carries K_rd's state, the last command
        and the base's predicted velocity over (bumpless switch when a new reference replaces the
        current one, e.g. every scan while following a leader). ``preview_path``: a timed path on
        the same clock that goes on beyond ``trajectory`` (a navigation path's next stretches
        after a cusp, in this stretch's frame of travel: driven with V < 0), which the preview
        plans along instead, reversing included."""
        x, y, _ = check_pose(pose)
        if not math.isfinite(time):
            raise TrackingInputError('time must be finite, got %r' % (time,))
        if keep_state and self.fault is None:
            last_command, base_velocity = self.last_command, self._base_velocity
        else:
            last_command = base_velocity = (0.0, 0.0)
            self._reset_controllers()
        self.trajectory = trajectory
        self._time_origin = float(time) - float(trajectory.t[0])
        if not keep_state:
            self._approach = 0
            if self._planner is not None:
                self._planner.limit_changes(None)
        self._untimed = None
        # an untimed path the preview can plan is tracked along a timing of its own from the
        # first step (:meth:`_give_timing`)
        self._timing_pending = not trajectory.timed and self._planner is not None
        self._relocalised = False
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
        # a reference that replaces the current one while tracking (every scan while following
        # a leader: short paths, each a few samples long) keeps the 'lag' feed-forward: the
        # preview plans a whole timed path given at once
        self._planning = self._planner is not None and trajectory.timed and not keep_state
        self._preview_path = preview_path if self._planning else None
        if self._planner is not None:
            self._planner.allow_reverse(self._preview_path is not None)
        if self._planning:
            self._start_plan((x, y, float(pose[2])), keep_state and self.fault is None,
                             last_command, base_velocity)
        self._final = trajectory.final_pose()
        self._arc = trajectory.project(x, y)[0] if not trajectory.timed else 0.0
        # the virtual-time reference's speed starts from the base's (at rest: 0; after a cusp
        # the base may still move the other way: below 0)
        self._virtual_speed = self._advance = float(base_velocity[0])
        self._end_time = None
        self._frozen_heading = None
        self._previous_pose = None
        self._at_rest = False
        self._along_goal = math.inf
        self.goal_reached = False
        self.mode = 'tracking'
        self.fault = None
        self.last_command = last_command
        self._base_velocity = base_velocity
        self.last_error = None

    def _start_plan(self, pose, keep_state, last_command, base_velocity):
        """Start the preview's nominal base at the robot's pose (the plan approaches the path
        from where the robot is) and velocity, the plan warm-started with the reference's own
        velocities one lag ahead (the 'lag' feed-forward)."""
        planner = self._planner
        # the plan's clock starts at the first step (None until then): reset() does not know
        # the time now, only the trajectory's origin
        self._plan_time = None
        start = float(self.trajectory.t[0])
        times = start + self.sample_time * np.arange(planner.steps) + self._preview
        _, _, _, vr, wr = self._plan_path.sample(times)
        in_flight = np.tile(last_command, (planner.past, 1)) if keep_state else None
        planner.reset(pose, base_velocity, in_flight, np.stack([vr, wr], axis=1))

    @property
    def _plan_path(self):
        """The timed path the preview plans along (see :meth:`reset`)."""
        return self.trajectory if self._preview_path is None else self._preview_path

    def plan_state(self):
        """The preview's nominal base and plan, to go on with after a cusp (:meth:`resume_plan`),
        or None while it does not plan."""
        if not self._planning or self._plan_time is None:
            return None
        planner = self._planner
        return (planner.pose, planner.velocity.copy(), planner.in_flight.copy(), planner.commands.copy(),
                self._plan_time, self._approach, planner.change_step)

    def resume_plan(self, state):
        """Go on with the preview's nominal base and plan ``state`` (:meth:`plan_state`) of the
        stretch before a cusp, in the mirrored frame of this one (heading + pi, V negated),
        instead of a plan from rest: the plan through the cusp keeps its reversal (and the
        bounded command changes of an approach after a relocalisation, if one is under way)."""
        if state is None or not self._planning:
            return
        pose, velocity, in_flight, commands, plan_time, approach, change_step = state
        flip = np.array([-1.0, 1.0])
        x, y, theta = pose
        self._planner.reset((x, y, theta + math.pi), velocity * flip, in_flight * flip, commands * flip)
        self._plan_time = plan_time
        self._approach = approach
        self._planner.limit_changes(change_step)

    def _planned_reference(self, tau):
        """The preview's (nominal x, y, heading, aim x, aim y, first command V, W, ended) at
        trajectory time ``tau``: the nominal base is moved on to ``tau`` (whole periods, so a
        late or missed call keeps the plan on the reference's clock) and re-planned against the
        reference positions of the next N samples. Ended once the reference has ended and the
        nominal base rests (or a horizon later)."""
        planner, period = self._planner, self.sample_time
        if self._plan_time is None or tau - self._plan_time > planner.steps * period:
            # the first step, or a jump in time beyond the horizon (a stalled clock): the
            # plan goes on from where its nominal base is
            self._plan_time = tau
        while self._plan_time + 0.5 * period < tau:
            planner.advance()
            self._plan_time += period
        # one sample() call: the reference now, at the next N samples, and the 'lag'
        # feed-forward over the horizon (the second warm start)
        n = planner.steps
        times = self._plan_time + period * np.arange(n + 1)
        x, y, heading, v, w = self._plan_path.sample(np.concatenate([times,
                                                                     times[:n] + self._preview]))
        ref_x, ref_y, ref_heading = x[1:n + 1], y[1:n + 1], heading[1:n + 1]
        ff_v, ff_w = v[n + 1:], w[n + 1:]
        # the cross-track weight only once on the path (within max_cross_error of the
        # reference now): an approach from afar is planned on the position error alone
        xn, yn, _ = planner.pose
        x0, y0 = x[0], y[0]
        on_path = math.hypot(xn - x0, yn - y0) <= self.settings.max_cross_error
        end = self._times[-1]
        # where the path it plans along has ended, the plan holds the final heading (the
        # positions alone leave it free there: a plan that turns to take the last millimetres
        # would stop turned)
        hold = np.where(times[1:] >= self._plan_path.t[-1], ref_heading, np.nan)
        vr, wr = planner.plan(ref_x, ref_y, ref_heading if on_path else None,
                              np.stack([ff_v, ff_w], axis=1), ended=self._plan_time >= end,
                              hold=hold)
        xr, yr, thr = planner.pose
        aim = planner.poses[min(self.settings.aim_samples, planner.steps) - 1]
        resting = max(abs(planner.velocity[0]), abs(planner.velocity[1]), abs(vr), abs(wr)) < \
            self.settings.goal_speed
        ended = tau >= end and (resting or tau >= end + planner.steps * period)
        return xr, yr, wrap_angle(thr), aim[0], aim[1], vr, wr, ended

    def _reference(self, time, x, y):
        """(ref x, ref y, ref heading, aim x, aim y, feed-forward v, feed-forward w, ended)."""
        trajectory = self.trajectory
        settings = self.settings
        if trajectory.timed:
            tau = time - self._time_origin
            if self._planning:
                return self._planned_reference(tau)
            xr, yr, thr, _, _ = trajectory.sample(tau)
            if settings.error_frame == 'bearing':
                aim = trajectory.sample(tau + settings.aim_samples * self.sample_time)
            else:
                aim = (xr, yr)          # the aim point of eq. (55) is only used by 'bearing'
            # the feed-forward one lag time constant ahead: through 1/(tau s + 1) it arrives on
            # time (to first order in tau)
            ahead = tau + self._preview
            _, _, _, vr, wr = trajectory.sample(ahead)
            if settings.turn_window > 0.0 and vr != 0.0 and self._near_corner(ahead):
                # a turn faster than the base can: its mean rate over the window, so the base
                # starts turning before the corner and cuts it by little, slowing into it
                half = 0.5 * settings.turn_window
                before = trajectory.sample(max(ahead - half, float(trajectory.t[0])))[2]
                after = trajectory.sample(ahead + half)[2]
                turn = wrap_angle(after - before)
                wr = turn / settings.turn_window
                vr *= self._slowdown(turn)
            return xr, yr, thr, aim[0], aim[1], vr, wr, tau >= self._times[-1]
        # virtual time: advance along the path only as fast as the robot keeps up
        xr, yr, _ = trajectory.sample_arc(self._arc)
        error = math.hypot(xr - x, yr - y)
        keep_up = clamp((settings.wait_stop - error) / (settings.wait_stop - settings.wait_start),
                        1.0)
        speed = settings.path_speed * max(0.0, keep_up) * self._speed_scale
        if settings.turn_window > 0.0:
            # every vertex of a polyline turns faster than any base can: the path's turn over
            # the stretch the reference covers in turn_window at path_speed, centred one lag
            # ahead; the reference itself slows into a sharp turn (virtual time slows at corners)
            turn = self._corner_turn(self._arc)
            speed *= self._slowdown(turn)
            speed, lead = self._ramped(speed, trajectory.length - self._arc)
            self._arc = min(trajectory.length, self._arc + self._advance * self.sample_time)
            xr, yr, _ = trajectory.sample_arc(self._arc)
            thr = wrap_angle(self._path_heading(self._arc))
            wr = lead * turn / (settings.path_speed * settings.turn_window)
        else:
            speed, lead = self._ramped(speed, trajectory.length - self._arc)
            self._arc = min(trajectory.length, self._arc + self._advance * self.sample_time)
            xr, yr, thr = trajectory.sample_arc(self._arc)
        step = settings.path_speed * self.sample_time * settings.aim_samples
        xa, ya, tha = trajectory.sample_arc(self._arc + step)
        if settings.turn_window <= 0.0:
            wr = (lead * wrap_angle(tha - thr) / step if self._arc + step <= trajectory.length
                  else 0.0)
        ended = self._arc >= trajectory.length
        return xr, yr, thr, xa, ya, (0.0 if ended else lead), wr, ended

    def _ramped(self, speed, remaining):
        """(speed, feed-forward) [m/s] of the virtual-time reference ``remaining`` [m] before the
        end of its path (a stretch's cusp, or the goal), its ``speed`` bounded so that the base,
        at its acceleration limit, keeps up: it grows by at most what the base gains in a sample
        (from the base's velocity at a path's start and after a cusp, where the base may still
        move the other way) and falls to 0 at the end; slowing otherwise is not limited. The
        feed-forward is that speed plus its rise over one velocity lag (+ the command delay),
        the command that makes the lagging base ramp with it (u = v + tau dv/dt). The reference
        advances at the last sample's speed (:attr:`_advance`): the base moves on a command one
        sample after it is issued."""
        previous = self._virtual_speed
        ramped = min(speed, self._reachable_speed(previous, remaining))
        self._virtual_speed = ramped
        self._advance = max(0.0, min(previous, ramped))
        rise = max(0.0, ramped - max(0.0, previous)) / self.sample_time
        return max(0.0, ramped), max(0.0, ramped) + rise * self._preview

    def _reachable_speed(self, previous, remaining):
        """The fastest an untimed path's reference may go a sample after ``previous`` [m/s],
        ``remaining`` [m] before the end of its path: what the base gains in a sample at its
        acceleration limit, and no more than it can brake from within that distance."""
        rate = self._ramp_step / self.sample_time
        return min(previous + self._ramp_step, math.sqrt(2.0 * rate * max(0.0, remaining)))

    def _corner_turn(self, arc):
        """The untimed path's turn [rad] over the stretch the virtual-time reference covers in
        turn_window at path_speed, centred one lag ahead of ``arc`` (turn_window > 0)."""
        settings = self.settings
        half = 0.5 * settings.path_speed * settings.turn_window
        centre = arc + settings.path_speed * self._preview
        return self._path_heading(centre + half) - self._path_heading(centre - half)

    def _corner_factor(self, arc):
        """The virtual-time reference's speed at ``arc`` while the robot keeps up, as a fraction
        of path_speed: slowed into a sharp turn (:meth:`_corner_turn`), 1 without turn_window."""
        if self.settings.turn_window <= 0.0:
            return 1.0
        return self._slowdown(self._corner_turn(arc))

    def _slowdown(self, turn):
        """The share of its speed a reference keeps into a corner that turns by ``turn`` [rad]
        (``corner_slowdown``), timed or untimed."""
        return max(0.0, math.cos(self.settings.corner_slowdown * turn))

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

    def _near_corner(self, centre):
        """True if a corner lies within the turn window centred at trajectory time ``centre``."""
        corners = self._corner_times
        half = 0.5 * self.settings.turn_window
        i = bisect_right(corners, centre - half)
        return i < len(corners) and corners[i] <= centre + half

    # -- control -----------------------------------------------------------------------------
    def step(self, time, pose, speed_scale=1.0):
        """One sample; ``speed_scale`` in [0, 1] (a safety stop's, control.safety) scales the
        whole command, so its curvature holds, and an untimed path's virtual-time speed; the
        controller state is conditioned on the scaled command (a timed path's clock is the
        caller's to slow, control.navigation)."""
        if not 0.0 <= speed_scale <= 1.0:
            raise TrackingInputError('speed_scale must be in [0, 1], got %r' % (speed_scale,))
        self._speed_scale = float(speed_scale)
        x, y, theta = check_pose(pose)
        if self.trajectory is None:
            raise TrackingInputError('step() before reset(): no trajectory to track')
        time = check_time(time)
        if self.goal_reached or self.mode in ('stopped', 'fault'):
            return self._stop()
        settings = self.settings
        try:
            if self._timing_pending:
                self._timing_pending = False
                if self.can_time:
                    self._give_timing(time, (x, y, theta), approach=self._relocalised)
                self._relocalised = False
            elif self._untimed is not None and self._plan_time is not None:
                self._run_timing_clock(x, y)
                if not self._timing_to_end:
                    left = self._times[-1] - (time - self._time_origin)
                    if left <= 0.0:
                        self._end_timing((x, y, theta))      # a jump in time past its end
                    elif left <= self._planner.steps * self.sample_time:
                        self._time_afresh()
            xr, yr, thr, xa, ya, vr, wr, ended = self._reference(time, x, y)
        except (TrajectoryError, PreviewError, np.linalg.LinAlgError) as error:
            # e.g. a path whose projection overflowed, a plan on a non-finite reference
            return self._fail('the reference is unusable at t = %.3f s: %s' % (time, error))
        if self._untimed is not None:
            # the timing's reference along the untimed path (reference_arc)
            self._arc = self._timing_arc + self._arc_at(time - self._time_origin)
        # one sum: NaN and inf propagate (a sum that overflows is refused too: no reference
        # near 1e308 m is usable)
        if not math.isfinite(xr + yr + thr + xa + ya + vr + wr):
            return self._fail('the reference is not finite at t = %.3f s' % time)
        xf, yf, _ = self._final
        to_goal = math.hypot(xf - x, yf - y)
        if ended and self._end_time is None:
            self._end_time = time
        if ended and self.mode == 'tracking':
            self.mode = 'arriving'
            self._frozen_heading = None
            # the state carries what tracking the moving reference needed (the integral action
            # against a gain error, the feed-forward's lag); at rest none of it is needed
            if self._reset_on_arrival:
                self._runner.reset()
                self._feedback = (0.0, 0.0)

        c0, s0 = self._cos0, self._sin0
        if self.mode == 'arriving':
            # §1: change the desired orientation instead of the controller. Outside freeze_radius
            # the robot faces the goal (or faces away from it and backs up, whichever is the
            # smaller turn); inside, the orientation is frozen so the bearing cannot flip.
            desired = math.atan2(yf - y, xf - x)
            if abs(wrap_angle(desired - theta)) > 0.5 * math.pi:
                desired = wrap_angle(desired + math.pi)
            if to_goal > settings.freeze_radius:
                self._frozen_heading = None
            else:
                # the orientation on entering freeze_radius: no turn on the spot near the goal,
                # where the V-coupling of K_rd would move the robot while it turns
                if self._frozen_heading is None:
                    self._frozen_heading = theta
                desired = self._frozen_heading
            along = (xf - x) * math.cos(theta) + (yf - y) * math.sin(theta)
            self._along_goal = along
            distance = clamp(along, settings.max_along_error)
            # turning on the spot, the loop lacks the V-coupling it was designed with
            arrival_turn = wrap_angle(desired - theta)
            heading_error = clamp(arrival_turn, settings.max_arrival_heading_error)
            feedforward = (0.0, 0.0)
            # turn towards the goal, then drive: the distance counts as the robot faces the goal
            # (facing across it, the V-coupling of K_rd would hold the turn in a balance)
            gate = max(0.0, math.cos(arrival_turn)) ** 2
            distance *= gate
            error = (distance * c0, distance * s0, heading_error)
        else:
            heading_error = wrap_angle(thr - theta)
            feedforward = ((vr * math.cos(heading_error), wr) if settings.feedforward != 'none'
                           else (0.0, 0.0))
            if settings.error_frame == 'bearing':
                # eq. (54): distance to the reference at n; eq. (55): orientation towards n+1
                distance = min(math.hypot(xr - x, yr - y), settings.max_position_error)
                bearing = (math.atan2(ya - y, xa - x) if math.hypot(xa - x, ya - y) > 1e-9
                           else thr)
                heading_error = wrap_angle(bearing - theta)
                error = (distance * c0, distance * s0, heading_error)
            else:
                # the world error in the frame of the robot's heading (or the reference's),
                # limited separately along it (V may catch up quickly) and across it (W stays in
                # the linear region), then rotated so that frame's x axis lies at theta0
                frame = theta if settings.error_frame == 'robot' else thr
                cf, sf = math.cos(frame), math.sin(frame)
                dx, dy = xr - x, yr - y
                along = clamp(cf * dx + sf * dy, settings.max_along_error)
                cross = clamp(-sf * dx + cf * dy, settings.max_cross_error)
                error = (c0 * along - s0 * cross, s0 * along + c0 * cross, heading_error)
            gate = max(0.0, math.cos(heading_error)) if settings.heading_gate else 1.0
        if len(self._runners) > 1:
            self._schedule(error)
        wanted = self._runner.output(error)
        if not math.isfinite(wanted[0] + wanted[1] + error[0] + error[1] + error[2]):
            return self._fail('the controller output is not finite (state %s)' % (
                ', '.join('%.3g' % value for value in self._runner.x)))
        # the heading gate holds back the feedback's forward speed while the robot faces away
        v = wanted[0] * gate + feedforward[0]
        w = wanted[1] + feedforward[1]
        if speed_scale != 1.0:
            feedforward = (feedforward[0] * speed_scale, feedforward[1] * speed_scale)
            v *= speed_scale
            w *= speed_scale
        if v > 0.0 and not (self._untimed is not None and self.plans):
            # (an untimed path's timing brakes into its end within what the base can, and the
            # plan of it knows the base's lag: clamped here as well, the base would stop short)
            v = min(v, self._stopping_speed(time, x, y, xr, yr, to_goal))
        if not (math.isfinite(v) and math.isfinite(w)):
            return self._fail('the controller output is not finite (state %s)' % (
                ', '.join('%.3g' % value for value in self._runner.x)))
        if self._approach > 0:
            # for a horizon after a relocalisation the plan is an approach: its commands change
            # by no more than the acceleration limits per period (not while a safety stop
            # slows the robot: that braking stays as prompt as ever)
            self._approach -= 1
            if not self._approach:
                self._planner.limit_changes(None)
            if speed_scale >= 1.0:
                lv, lw = self.last_command
                dt = self.sample_time
                v = lv + clamp(v - lv, self.limits.max_linear_acceleration * dt)
                w = lw + clamp(w - lw, self.limits.max_angular_acceleration * dt)
        v, w = self._limit(v, w)
        self._feedback = (v - feedforward[0], w - feedforward[1])
        self._runner.advance(error, wanted, self._feedback)

        previous, self._previous_pose = self._previous_pose, (x, y, theta)
        moving = (previous is None or
                  math.hypot(x - previous[0], y - previous[1]) > settings.goal_speed * self.sample_time
                  or abs(wrap_angle(theta - previous[2])) > settings.goal_speed * self.sample_time)
        # at rest: the pose, the command and the base's predicted velocity all still
        self._at_rest = (not moving and max(abs(v), abs(w), abs(self._base_velocity[0]),
                                            abs(self._base_velocity[1])) < settings.goal_speed)
        if self.mode == 'arriving' and self._at_rest and self._arrived(x, y, theta, to_goal):
            self.goal_reached = True
            v = w = 0.0
        elif self._end_time is not None and time - self._end_time > settings.goal_timeout:
            self.mode = 'stopped'
            v = w = 0.0
        self.last_command = (v, w)
        self.last_error = error
        return v, w

    def _arrived(self, x, y, theta, to_goal):
        """Is the robot at rest at (x, y, theta) ``to_goal`` [m] from the final point arrived?
        Inside freeze_radius only the error along the frozen line is regulated (a sideways
        residual would need a manoeuvre): arrived with the distance within goal_tolerance, or, on
        the frozen line, with the error along it within goal_tolerance (the distance is then
        below freeze_radius), both where the robot is and where it comes to rest: still slower
        than goal_speed, a lagging, delayed base coasts on by its predicted velocity times
        (lag + delay), up to 8 mm on the Pioneer 3-DX."""
        tolerance = self.settings.goal_tolerance
        xf, yf, _ = self._final
        coast = self._base_velocity[0] * self._preview
        coast_x, coast_y = x + coast * math.cos(theta), y + coast * math.sin(theta)
        if to_goal < tolerance and math.hypot(xf - coast_x, yf - coast_y) < tolerance:
            return True
        return (self._frozen_heading is not None and abs(self._along_goal) < tolerance
                and abs(self._along_goal - coast) < tolerance)

    def _reset_controllers(self):
        for runner in self._runners:
            runner.reset()
        self._active = 0
        self._runner = self._runners[0]
        self._feedback = (0.0, 0.0)

    def _schedule(self, error):
        """Switch to the neighbouring K_rd when the base's speed leaves the active one's verified
        range, bumplessly: the new controller starts from the state that gives the feedback just
        applied."""
        speed = abs(self._base_velocity[0])
        index = self._active
        low, high = self._speed_ranges[index]
        if speed > high and index + 1 < len(self._runners):
            index += 1
        elif speed < low and index > 0:
            index -= 1
        if index != self._active:
            self._runners[index].match(self._feedback, error)
            self._active = index
            self._runner = self._runners[index]

    def _stop(self):
        """Zero command; the base's predicted velocity decays towards it."""
        self._limit(0.0, 0.0, rate_limited=False)
        self.last_command = (0.0, 0.0)
        return 0.0, 0.0

    def _fail(self, reason):
        """A non-finite value on the way to the command: stop, reset K_rd, report ``fault``."""
        self.fault = reason
        self.mode = 'fault'
        self._reset_controllers()
        return self._stop()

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
            if self._untimed is not None:
                # a timing of an untimed path (_give_timing) while arriving: the path's end
                trajectory, arc = self._untimed, self._arc
            elif trajectory.timed:
                arc = self._arc_at(time - self._time_origin)
            else:
                arc = self._arc
            remaining = trajectory.length - arc + math.hypot(xr - x, yr - y)
        margin = max(0.0, remaining - abs(self._base_velocity[0]) * self._lag)
        return math.sqrt(2.0 * self.limits.max_linear_acceleration * margin)

    def _arc_at(self, tau):
        """Reference arc length [m] at trajectory time ``tau``: np.interp(tau, t, arc_lengths)."""
        times, arcs = self._times, self._arcs
        if tau <= times[0]:
            return arcs[0]
        if tau >= times[-1]:
            return arcs[-1]
        i = bisect_right(times, tau) - 1
        return arcs[i] + (tau - times[i]) * (arcs[i + 1] - arcs[i]) / (times[i + 1] - times[i])

    def follow(self, v, w):
        """(v, w) limited to what the base can follow (:meth:`_limit`), the base's predicted
        velocity advanced by it: for a caller that commands the base itself for a sample (a turn
        on the spot to the goal heading, control.navigation)."""
        v, w = self._limit(v, w)
        self.last_command = (v, w)
        return v, w

    def _limit(self, v, w, rate_limited=True):
        """The command the base can follow, and the base's predicted velocity after this sample.

        Speed limits first. Then the base's velocity loop: a first-order lag of time constant tau
        whose acceleration the base itself limits to a_max. A command is held within
        a_max T0 / (1 - exp(-T0/tau)) of the base's current velocity
        (:func:`robust_tracker.sim.simulator.band_time`: beyond it the lag model would promise more
        than a_max T0 over the sample); with tau = 0 this is the plain per-sample rate limit
        a_max T0. The predicted base velocity advances by the rate-limited lag, exactly.
        """
        limits, dt = self.limits, self.sample_time
        v = clamp(v, limits.max_linear_velocity)
        w = clamp(w, limits.max_angular_velocity)
        base_v, base_w = self._base_velocity
        horizon = self._command_horizon
        if rate_limited:
            v = base_v + clamp(v - base_v, limits.max_linear_acceleration * horizon)
            w = base_w + clamp(w - base_w, limits.max_angular_acceleration * horizon)
        lag = self._lag
        self._base_velocity = (lag_step(base_v, v, dt, lag, limits.max_linear_acceleration)[0],
                               lag_step(base_w, w, dt, lag, limits.max_angular_acceleration)[0])
        return v, w


def resolve_controller_file(settings, controller_file=None):
    """Path of the K_rd file a tracker with ``settings`` uses: ``controller_file`` if given
    (non-empty), else the ``controller_file`` setting of tracker.yaml, else controller.yaml; a bare
    name that is not an existing file is looked up in the packaged config/. A list of names (a
    speed schedule) gives the list of paths, which :func:`load_controller` also takes."""
    controller_file = controller_file or settings.controller_file or 'controller.yaml'
    if isinstance(controller_file, (list, tuple)):
        return [resolve_controller_file(settings, name) for name in controller_file]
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
