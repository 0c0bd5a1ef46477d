"""Kinematic simulator of a Pioneer 2DX, and the fit of its velocity lag to real odometry.

:class:`PioneerSimulator` integrates the unicycle model of the seed paper, eq. (1),

    x' = V cos(theta),   y' = V sin(theta),   theta' = W,

behind a stand-in for the robot's onboard PID velocity loop (Sect. 6: "The PIONEER 2DX has a PID
velocity controller"): each commanded velocity is clamped to the speed limits, optionally
delayed by ``command_delay`` (exactly: a command issued at t acts from t + delay on, inside a
step if that is where it falls) and then followed through a first-order lag of time constant
``velocity_time_constant`` whose rate of change is limited by the acceleration limits.
A plant that differs from its nominal model (wheel radius or track width error, wheel slip) is
simulated with ``v_scale``, ``w_scale`` (applied V, W = scale x command, the speed and
acceleration limits scaled with them) and ``slip`` (a multiplicative Gaussian error on each
command's applied V and W).
Everything is integrated in closed form over each step (no Euler error):

* the rate-limited first-order lag is solved exactly for the step's constant target (a linear
  ramp while the error exceeds ``a_max * tau``, then the exponential);
* the pose advances along the exact arc (or straight line) of eq. (1) for the step-mean
  velocities (V, W), so the travelled distance and the heading change are exact, and the pose is
  exact whenever the velocities are constant over the step (the settled case).

:func:`fit_velocity_lag` fits the lag's time constant (and a dead time) to recorded
``cmd_vel``/``odom`` pairs; the value used in ``config/pioneer2dx.yaml`` comes from it.

Pure Python ``math`` in the stepping hot path; no rclpy.
"""
from collections import deque
import math
from typing import NamedTuple

import numpy as np

from .robot import OdometryNoise, RobotLimits
from ..reference.angles import wrap_angle

_SMALL_HALF_ANGLE = 1e-4  # rad; below it sin(a)/a uses its Taylor series (error < 1e-20)
_NOISE_BLOCK = 4096       # standard normal draws fetched from the generator at a time
_TIME_EPS = 1e-9          # s; a delayed command due within this of a step boundary acts at it


class SimulatorError(ValueError):
    """A command, step or pose handed to the simulator is unusable (NaN, inf, negative dt)."""


def _finite(value, what):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise SimulatorError('%s must be a number, got %r' % (what, value)) from None
    if not math.isfinite(value):
        raise SimulatorError('%s must be finite, got %r' % (what, value))
    return value


def arc_step(x, y, theta, distance, rotation):
    """Exact pose increment of eq. (1) for constant (V, W) over one step.

    ``distance = V dt`` [m] and ``rotation = W dt`` [rad]. The robot moves along a circular arc
    whose chord has length ``distance * sinc(rotation / 2)`` and direction
    ``theta + rotation / 2``; for ``rotation -> 0`` the Taylor series of ``sin(a)/a`` is used, so
    the straight line is the exact limit without any division by ``W``.
    Returns the new (x, y, theta) (theta not wrapped).
    """
    half = 0.5 * rotation
    if -_SMALL_HALF_ANGLE < half < _SMALL_HALF_ANGLE:
        chord = distance * (1.0 - half * half / 6.0)
    else:
        chord = distance * math.sin(half) / half
    heading = theta + half
    return x + chord * math.cos(heading), y + chord * math.sin(heading), theta + rotation


def lag_step(value, target, h, tau, accel):
    """Exact solution of ``v' = clip((u - v) / tau, -a, a)`` over ``h`` seconds for constant u.

    Returns (v(h), mean of v over the step). ``tau = 0`` is a pure rate limit, ``accel = inf``
    a pure first-order lag.
    """
    error = target - value
    if error == 0.0:
        return value, value
    magnitude = abs(error)
    sign = 1.0 if error > 0.0 else -1.0
    ramp_time = (magnitude - accel * tau) / accel if accel != math.inf else 0.0
    if ramp_time > 0.0:
        if h <= ramp_time:
            end = value + sign * accel * h
            return end, 0.5 * (value + end)
        ramp_end = value + sign * accel * ramp_time
        integral = 0.5 * (value + ramp_end) * ramp_time
        rest = h - ramp_time
        error = target - ramp_end
    else:
        integral = 0.0
        rest = h
    if tau > 0.0:
        decay = math.exp(-rest / tau)
        end = target - error * decay
        integral += target * rest - error * tau * (1.0 - decay)
    else:
        end = target
        integral += target * rest
    return end, integral / h


def band_time(tau, period):
    """The command band per unit of acceleration limit [s]: T0 / (1 - exp(-T0 / tau)), T0 for
    tau = 0. A command a_max times this above the base's velocity makes the unsaturated lag gain
    a_max T0 over the period, the most a base limited to a_max can gain, so a plan on the lag
    model inside the band asks for nothing the base cannot do. Up to a_max tau the base lags
    without ramping; beyond, it ramps for part of the period (:func:`lag_step`) and gains a
    little less than the lag model says (at the band's edge 0.976 a_max T0 for tau = 0.46 s and
    T0 = 0.1 s)."""
    if tau <= 0.0:
        return float(period)
    return float(period) / -math.expm1(-float(period) / tau)


def lag_substeps(value, changes, period, substeps, tau, accel):
    """The rate-limited lag of :func:`lag_step` over one period from ``value`` under a target
    that changes at ``changes`` ((time [s] from the period's start, target), sorted, the first at
    or before 0): the velocity at the period's end and the mean velocity over each of
    ``substeps`` equal parts (a list)."""
    h = period / substeps
    index = 0
    while index + 1 < len(changes) and changes[index + 1][0] <= _TIME_EPS:
        index += 1
    velocity, start, means = value, 0.0, []
    for part in range(1, substeps + 1):
        end = part * h
        area = 0.0
        while True:
            switch = changes[index + 1][0] if index + 1 < len(changes) else math.inf
            stop = end if switch > end - _TIME_EPS else switch
            if stop > start:
                velocity, mean = lag_step(velocity, changes[index][1], stop - start, tau, accel)
                area += mean * (stop - start)
                start = stop
            if switch <= end + _TIME_EPS:
                index += 1
            if stop == end:
                break
        means.append(area / h)
    return velocity, means


class PioneerSimulator:
    """One differential-drive robot: eq. (1) behind a rate-limited first-order velocity loop.

    Parameters
    ----------
    limits : RobotLimits
        Speed and acceleration limits, ``velocity_time_constant`` [s], ``command_timeout`` [s]
        and ``command_delay`` [s].
    pose : (x [m], y [m], theta [rad])
        Initial true pose (the odometry starts there too).
    seed : int or None
        Seed of the ``numpy.random.Generator`` used for the odometry noise.
    odom_noise : OdometryNoise or None
        Odometry error model; ``None`` (or an all-zero model) makes ``odom_pose == pose``.
    v_scale, w_scale : float > 0
        Applied linear / angular velocity per unit of command (1: the nominal plant). The
        command is clamped to the speed limits first and then scaled, and the acceleration
        limits are scaled too, as a wheel-radius (``v_scale``) or track-width (``w_scale``)
        error scales everything the wheels do.
    slip : float >= 0
        Standard deviation ``sigma`` of the multiplicative wheel-slip error: each command's
        applied V and W are multiplied by ``max(0, 1 + sigma n)`` with independent standard
        normal ``n`` drawn once per :meth:`command` (so the error does not depend on the step
        size), from a generator of its own seeded by ``seed`` (the odometry noise's draws do
        not change with it). ``0`` draws nothing.

    Commands are held (zero-order hold) between calls of :meth:`command`; the target falls to
    zero when the newest command is older than ``command_timeout`` at the start of a step (with a
    ``command_delay``, counted from the moment the command takes effect). A delayed command
    takes effect exactly at its stamp + ``command_delay``: a step across that instant is split
    there. Times are on the simulator's own clock (:attr:`time`, advanced by :meth:`step`).
    """

    __slots__ = ('limits', '_vmax', '_wmax', '_amax', '_alpha_max', '_tau', '_timeout', '_delay',
                 '_x', '_y', '_th', '_ox', '_oy', '_oth', '_v', '_w', '_t',
                 '_uv', '_uw', '_ustamp', '_pending', '_noise', '_rng', '_normals', '_ni',
                 '_h', '_dv', '_bv', '_bandv', '_bandw', '_steps',
                 '_v_scale', '_w_scale', '_slip', '_slip_rng', '_slip_normals', '_si')

    def __init__(self, limits, pose=(0.0, 0.0, 0.0), seed=None, odom_noise=None, v_scale=1.0,
                 w_scale=1.0, slip=0.0):
        if not isinstance(limits, RobotLimits):
            raise SimulatorError('limits must be a RobotLimits, got %r' % (type(limits).__name__,))
        self.limits = limits
        self._vmax = _finite(limits.max_linear_velocity, 'max_linear_velocity')
        self._wmax = _finite(limits.max_angular_velocity, 'max_angular_velocity')
        self._amax = _finite(limits.max_linear_acceleration, 'max_linear_acceleration')
        self._alpha_max = _finite(limits.max_angular_acceleration, 'max_angular_acceleration')
        self._tau = _finite(limits.velocity_time_constant, 'velocity_time_constant')
        self._timeout = _finite(limits.command_timeout, 'command_timeout')
        self._delay = _finite(getattr(limits, 'command_delay', 0.0), 'command_delay')
        if min(self._vmax, self._wmax, self._amax, self._alpha_max, self._timeout) <= 0.0:
            raise SimulatorError('speed, acceleration limits and command_timeout must be > 0')
        if self._tau < 0.0 or self._delay < 0.0:
            raise SimulatorError('velocity_time_constant and command_delay must be >= 0')
        if odom_noise is not None and not isinstance(odom_noise, OdometryNoise):
            raise SimulatorError('odom_noise must be an OdometryNoise or None, got %r'
                                 % (type(odom_noise).__name__,))
        self._noise = None if odom_noise is None or odom_noise.is_zero else odom_noise
        # the robot file's own gains (an identified base) times the plant variation's
        self._v_scale = _finite(v_scale, 'v_scale') * _finite(
            getattr(limits, 'linear_gain', 1.0), 'linear_gain')
        self._w_scale = _finite(w_scale, 'w_scale') * _finite(
            getattr(limits, 'angular_gain', 1.0), 'angular_gain')
        self._slip = _finite(slip, 'slip')
        if self._v_scale <= 0.0 or self._w_scale <= 0.0:
            raise SimulatorError('v_scale and w_scale must be > 0, got %r and %r'
                                 % (self._v_scale, self._w_scale))
        if self._slip < 0.0:
            raise SimulatorError('slip must be >= 0, got %r' % (self._slip,))
        self._amax *= self._v_scale         # the wheels' limits, seen in the body's velocities
        self._alpha_max *= self._w_scale
        self._rng = np.random.default_rng(seed)
        # the slip's own stream: a child of the seed, so the odometry draws stay those of `seed`
        self._slip_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        self._h = math.nan  # step size the cached lag constants belong to (NaN: none yet)
        self._bandv = self._amax * self._tau        # |error| below which the lag is unsaturated
        self._bandw = self._alpha_max * self._tau
        self.reset(pose)

    # -- state ---------------------------------------------------------------------------------
    def reset(self, pose=(0.0, 0.0, 0.0), time=0.0):
        """Put the robot at rest at ``pose`` at simulated ``time`` [s]; forget all commands."""
        try:
            x, y, theta = pose
        except (TypeError, ValueError):
            raise SimulatorError('pose must be (x, y, theta), got %r' % (pose,)) from None
        self._x = _finite(x, 'pose x')
        self._y = _finite(y, 'pose y')
        self._th = _finite(theta, 'pose theta')
        self._ox, self._oy, self._oth = self._x, self._y, self._th
        self._t = _finite(time, 'time')
        self._v = 0.0
        self._w = 0.0
        self._uv = 0.0
        self._uw = 0.0
        self._ustamp = -math.inf
        self._pending = deque()
        self._normals = []
        self._ni = 0
        self._slip_normals = []
        self._si = 0
        self._steps = 0

    def stop_at(self, pose):
        """A collision: the body is put back at ``pose`` (where it was before the step that hit
        something) at rest; the command in force stays (the base pushes on against the obstacle)
        and the odometry keeps the step's increments (wheels slipping on the spot)."""
        self._x, self._y, self._th = (_finite(value, 'pose') for value in pose)
        self._v = 0.0
        self._w = 0.0

    @property
    def pose(self):
        """True pose (x [m], y [m], theta [rad] wrapped to (-pi, pi])."""
        return self._x, self._y, wrap_angle(self._th)

    @property
    def odom_pose(self):
        """Pose the robot's odometry reports (equal to :attr:`pose` without noise)."""
        if self._noise is None:
            return self._x, self._y, wrap_angle(self._th)
        return self._ox, self._oy, wrap_angle(self._oth)

    @property
    def velocity(self):
        """Actual (V [m/s], W [rad/s]) at the end of the last step."""
        return self._v, self._w

    @property
    def time(self):
        """Simulated time [s]."""
        return self._t

    @property
    def steps(self):
        """Number of steps taken since the last :meth:`reset`."""
        return self._steps

    @property
    def target(self):
        """Applied (V, W) the velocity loop currently follows (after clamping, scaling, slip,
        delay and timeout)."""
        if self._t - self._ustamp > self._timeout:
            return 0.0, 0.0
        return self._uv, self._uw

    # -- input ---------------------------------------------------------------------------------
    def command(self, v, w, stamp=None):
        """Command linear ``v`` [m/s] and angular ``w`` [rad/s] velocities issued at ``stamp``
        [s, simulated clock; default: now]. Values beyond the speed limits are clamped, then
        scaled by ``v_scale`` / ``w_scale`` and the slip factors; NaN or inf raise
        :class:`SimulatorError`."""
        try:
            v = float(v)
            w = float(w)
        except (TypeError, ValueError):
            v, w = _finite(v, 'commanded v'), _finite(w, 'commanded w')  # raises, naming which
        if v - v != 0.0 or w - w != 0.0:   # NaN or inf (x - x is NaN for both)
            _finite(v, 'commanded v')
            _finite(w, 'commanded w')
        stamp = self._t if stamp is None else _finite(stamp, 'command stamp')
        vmax = self._vmax
        wmax = self._wmax
        v = vmax if v > vmax else (-vmax if v < -vmax else v)
        w = wmax if w > wmax else (-wmax if w < -wmax else w)
        if self._v_scale != 1.0:
            v *= self._v_scale
        if self._w_scale != 1.0:
            w *= self._w_scale
        if self._slip > 0.0:
            i = self._si
            normals = self._slip_normals
            if i + 2 > len(normals):
                normals = self._slip_normals = self._slip_rng.standard_normal(_NOISE_BLOCK).tolist()
                i = 0
            self._si = i + 2
            v *= max(0.0, 1.0 + self._slip * normals[i])
            w *= max(0.0, 1.0 + self._slip * normals[i + 1])
        if self._delay > 0.0:
            self._pending.append((stamp + self._delay, v, w))
        else:
            self._uv = v
            self._uw = w
            self._ustamp = stamp

    # -- integration ---------------------------------------------------------------------------
    def _set_step(self, h):
        tau = self._tau
        self._h = h
        if tau > 0.0:
            decay = math.exp(-h / tau)
            self._dv = decay                          # v(h) = u - e0 * decay
            self._bv = tau * (1.0 - decay) / h        # mean(v) = u - e0 * bv
        else:
            self._dv = 0.0
            self._bv = 0.0

    def step(self, dt=None, now=None):
        """Advance the simulation by ``dt`` seconds (or up to simulated time ``now``).

        The command in force at the start of the step is held over the whole step; read the
        result from :attr:`pose`, :attr:`odom_pose` and :attr:`velocity`.
        """
        if now is not None:
            if dt is not None:
                raise SimulatorError('give dt or now, not both')
            h = _finite(now, 'now') - self._t
        else:
            h = dt
        if h != self._h:
            h = _finite(h, 'dt')
            if h <= 0.0:
                if h == 0.0:
                    return
                raise SimulatorError('dt must be > 0 s (time cannot run backwards), got %r' % (h,))
            self._set_step(h)
        t0 = self._t
        if self._delay > 0.0:
            self._advance_delayed(t0, h)
        else:
            self._advance(t0, h)
        self._t = t0 + h
        self._steps += 1

    def _advance_delayed(self, t0, h):
        """Advance from ``t0`` by ``h`` seconds, splitting the step wherever a delayed command
        falls due, so that each command acts from exactly its stamp + ``command_delay``."""
        pending = self._pending
        end = t0 + h
        start = t0
        while True:
            while pending and pending[0][0] <= start + _TIME_EPS:
                self._ustamp, self._uv, self._uw = pending.popleft()
            if pending and pending[0][0] < end - _TIME_EPS:
                due = pending[0][0]
                span = due - start
            else:
                due = None
                span = h if start == t0 else end - start
            if span != self._h:
                self._set_step(span)
            self._advance(start, span)
            if due is None:
                return
            start = due

    def _advance(self, t0, h):
        """Integrate the velocity loop and eq. (1) over ``h`` seconds from ``t0`` with the
        command in force at ``t0`` (the lag constants of :meth:`_set_step` are those of ``h``)."""
        if t0 - self._ustamp > self._timeout:
            uv = 0.0
            uw = 0.0
        else:
            uv = self._uv
            uw = self._uw
        # velocity loop: exact rate-limited first-order lag over the step
        v = self._v
        ev = uv - v
        if ev == 0.0:
            vm = v
        elif -self._bandv <= ev <= self._bandv:
            vm = uv - ev * self._bv
            v = uv - ev * self._dv
        else:
            v, vm = lag_step(v, uv, h, self._tau, self._amax)
        w = self._w
        ew = uw - w
        if ew == 0.0:
            wm = w
        elif -self._bandw <= ew <= self._bandw:
            wm = uw - ew * self._bv
            w = uw - ew * self._dv
        else:
            w, wm = lag_step(w, uw, h, self._tau, self._alpha_max)
        self._v = v
        self._w = w
        # pose: exact arc of eq. (1) for the step-mean (V, W)
        ds = vm * h
        dth = wm * h
        half = 0.5 * dth
        if -_SMALL_HALF_ANGLE < half < _SMALL_HALF_ANGLE:
            chord = ds * (1.0 - half * half * 0.16666666666666666)
        else:
            chord = ds * math.sin(half) / half
        heading = self._th + half
        self._x += chord * math.cos(heading)
        self._y += chord * math.sin(heading)
        self._th += dth
        if self._noise is not None:
            self._odom_step(ds, dth)

    def _odom_step(self, ds, dth):
        """Integrate the odometry with the noisy increments of :class:`OdometryNoise`."""
        i = self._ni
        normals = self._normals
        if i + 2 > len(normals):
            normals = self._normals = self._rng.standard_normal(_NOISE_BLOCK).tolist()
            i = 0
        self._ni = i + 2
        noise = self._noise
        ads = ds if ds >= 0.0 else -ds
        ds_o = ds + noise.distance_sigma * math.sqrt(ads) * normals[i]
        variance = (noise.rotation_sigma * noise.rotation_sigma * (dth if dth >= 0.0 else -dth)
                    + noise.rotation_per_distance_sigma * noise.rotation_per_distance_sigma * ads)
        dth_o = dth + math.sqrt(variance) * normals[i + 1] + noise.heading_drift * ads
        half = 0.5 * dth_o
        if -_SMALL_HALF_ANGLE < half < _SMALL_HALF_ANGLE:
            chord = ds_o * (1.0 - half * half * 0.16666666666666666)
        else:
            chord = ds_o * math.sin(half) / half
        heading = self._oth + half
        self._ox += chord * math.cos(heading)
        self._oy += chord * math.sin(heading)
        self._oth += dth_o

    def run(self, duration, dt):
        """Step with the current command held for ``duration`` seconds at step ``dt``;
        returns the number of steps taken."""
        duration = _finite(duration, 'duration')
        dt = _finite(dt, 'dt')
        if dt <= 0.0 or duration < 0.0:
            raise SimulatorError('run needs dt > 0 and duration >= 0')
        count = int(round(duration / dt))
        step = self.step
        for _ in range(count):
            step(dt)
        return count


# ---------------------------------------------------------------------------------------------
# Velocity-lag identification from recorded cmd_vel / odom
# ---------------------------------------------------------------------------------------------
class LagFit(NamedTuple):
    """Result of :func:`fit_velocity_lag`."""

    time_constant_s: float  # first-order time constant tau [s]
    delay_s: float          # pure dead time before the lag [s]
    rms_error: float        # RMS of (model - measured) over the odometry samples [unit of v]


def _as_series(times, values, what):
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.ndim != 1 or values.ndim != 1 or times.shape != values.shape:
        raise ValueError('%s: times and values must be 1-D arrays of the same length, got %s and %s'
                         % (what, times.shape, values.shape))
    if times.size == 0:
        raise ValueError('%s: no samples' % what)
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
        raise ValueError('%s: times and values must be finite (no NaN/inf)' % what)
    if np.any(np.diff(times) < 0.0):
        raise ValueError('%s: times must be non-decreasing' % what)
    return times, values


def _interval_starts(sample_times):
    if sample_times.size > 1:
        first = sample_times[0] - float(np.median(np.diff(sample_times)))
    else:
        first = sample_times[0] - 1e-3
    return np.concatenate(([first], sample_times[:-1]))


def velocity_lag_response(cmd_times, cmd_values, sample_times, time_constant, delay=0.0,
                          average=True):
    """Velocity of a delayed first-order lag driven by zero-order-held commands.

    The commands (value ``cmd_values[k]`` from ``cmd_times[k]`` on, zero before the first one)
    are delayed by ``delay`` [s] and filtered by ``1 / (tau s + 1)``; the response is evaluated in
    closed form as a sum of step responses. With ``average=True`` each sample is the mean of the
    response over the interval since the previous sample, as odometry computed from encoder
    increments reports it; otherwise the instantaneous value at each sample time.
    """
    cmd_times, cmd_values = _as_series(cmd_times, cmd_values, 'commands')
    sample_times = np.asarray(sample_times, dtype=float)
    tau = float(time_constant)
    steps = np.diff(np.concatenate(([0.0], cmd_values)))
    keep = steps != 0.0
    steps = steps[keep]
    onsets = cmd_times[keep] + float(delay)
    if steps.size == 0:
        return np.zeros_like(sample_times)

    def integral(span):  # integral of the unit step response over [0, span]
        span = np.maximum(span, 0.0)
        if tau <= 0.0:
            return span
        return span + tau * np.expm1(-span / tau)

    if not average:
        span = np.maximum(sample_times[:, None] - onsets[None, :], 0.0)
        unit = (span > 0.0).astype(float) if tau <= 0.0 else -np.expm1(-span / tau)
        return unit @ steps
    starts = _interval_starts(sample_times)
    width = sample_times - starts
    width = np.where(width > 0.0, width, 1e-9)
    areas = (integral(sample_times[:, None] - onsets[None, :])
             - integral(starts[:, None] - onsets[None, :])) @ steps
    return areas / width


def fit_velocity_lag(cmd_times, cmd_v, odom_times, odom_v, fit_delay=True, average=True,
                     max_time_constant=2.0, max_delay=1.0, resolution=0.001):
    """Fit a first-order lag (and a dead time) from commanded to measured velocity.

    Least-squares fit of :func:`velocity_lag_response` to the odometry velocity ``odom_v`` at
    ``odom_times`` for the commands ``cmd_v`` at ``cmd_times`` (same clock, seconds): a grid
    search on (tau, delay) at 0.02 s, refined to ``resolution`` around the best point. With
    ``fit_delay=False`` the delay is held at 0 and tau alone absorbs the whole lag (the model the
    simulator's ``velocity_time_constant`` uses). Pure numpy.

    Returns a :class:`LagFit` (time_constant_s, delay_s, rms_error).
    """
    cmd_times, cmd_v = _as_series(cmd_times, cmd_v, 'commands')
    odom_times, odom_v = _as_series(odom_times, odom_v, 'odometry')
    if odom_times.size < 3:
        raise ValueError('odometry: need at least 3 samples to fit a lag, got %d' % odom_times.size)
    if not np.any(np.diff(np.concatenate(([0.0], cmd_v))) != 0.0):
        raise ValueError('commands: the command never changes, so no lag can be identified')
    if not (max_time_constant > 0 and max_delay >= 0 and resolution > 0):
        raise ValueError('max_time_constant > 0, max_delay >= 0 and resolution > 0 are required')

    def rms(tau, delay):
        error = velocity_lag_response(cmd_times, cmd_v, odom_times, tau, delay, average) - odom_v
        return float(np.sqrt(np.mean(error * error)))

    def search(taus, delays):
        best = None
        for tau in taus:
            for delay in delays:
                value = rms(tau, delay)
                if best is None or value < best[0]:
                    best = (value, float(tau), float(delay))
        return best

    coarse = 0.02
    taus = np.arange(0.0, max_time_constant + 1e-12, coarse)
    delays = np.arange(0.0, max_delay + 1e-12, coarse) if fit_delay else np.array([0.0])
    _, tau, delay = search(taus, delays)
    fine = np.arange(-coarse, coarse + 1e-12, resolution)
    taus = np.clip(tau + fine, 0.0, max_time_constant)
    delays = np.clip(delay + fine, 0.0, max_delay) if fit_delay else np.array([0.0])
    value, tau, delay = search(np.unique(taus), np.unique(delays))
    return LagFit(round(tau, 9), round(delay, 9), value)
