"""Identification of a differential-drive base's velocity loop from recorded cmd_vel and odometry.

The model is the simulator's velocity loop (:mod:`.simulator`, the stand-in for the paper's
onboard PID velocity controller, Sect. 6) without its rate limit, fitted per channel (V and W):

    measured(t) = K * [1 / (tau s + 1)] u(t - d)

with the commands u held between messages (zero before the first), the steady gain K, the
velocity-lag time constant tau and the transport delay d. The response is
:func:`.simulator.velocity_lag_response` (each odometry sample the mean over the interval since
the previous one when ``average``), evaluated on the excited segments only, with the commands of
``history`` seconds before each; the gain is solved in closed form at every (tau, d) (least
squares: the response is linear in K), and (tau, d) is found as
:func:`.simulator.fit_velocity_lag` starts, on a coarse grid, then refined by a bounded
Nelder-Mead simplex to ``resolution``. The model has no rate limit: steps larger than the base's
acceleration limit times its lag turn into ramps and bias tau upwards (the recording plan of
``config/identify_base.yaml`` keeps its steps below that).

* :func:`find_segments` finds where a channel is excited: command changes of at least
  ``min_step`` (steps, turns), with changes closer than ``merge_gap`` merged into one excitation
  (a ramp, a staircase), each segment running to the next excitation or ``max_segment``.
* :func:`fit_channel` fits (K, tau, d) on all of a channel's segments together, again with d
  held at 0 (the lag-only model of ``config/pioneer2dx.yaml``), and on each segment alone (the
  spread across segments is the confidence figure, beside the residual RMS).
* :func:`identify` runs both channels, the joint fit (one tau and d for V and W, one gain per
  channel, residuals scaled by each channel's median step) and the observed limits, and raises
  :class:`IdentificationError` with one sentence when the recording cannot identify the base.
* :func:`robot_yaml_text` writes the result as a robot file that
  :func:`.robot.load_robot_limits` reads, with an ``identification:`` section of the figures.

Pure numpy; no rosbags or rclpy (``robust_tracker/bags/identify_base.py`` reads the bag).
"""
import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, require_list, require_section
from .simulator import velocity_lag_response

UNITS = {'linear': 'm/s', 'angular': 'rad/s'}
_CHANGE_TOLERANCE = 1e-9   # command changes below this are not changes (float noise)


class IdentificationError(ValueError):
    """The recording cannot identify the base; the message says why, in one sentence."""


# ---------------------------------------------------------------------------------------------
# Settings (config/identify_base.yaml)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class IdentificationSettings:
    """Thresholds and search ranges of the identification (SI units, see the YAML)."""

    min_step_linear: float       # m/s
    min_step_angular: float      # rad/s
    merge_gap: float             # s
    max_segment: float           # s
    min_segment_samples: int     # -
    min_segments: int            # -
    min_odom_rate: float         # Hz
    max_odom_gap: float          # s
    average: bool                # odometry velocity = mean over the interval
    velocity_source: str         # twist | pose | auto
    pose_motion: float           # m
    max_command_gap: float       # s
    max_time_constant: float     # s
    max_delay: float             # s
    coarse_step: float           # s
    resolution: float            # s
    history: float               # s
    min_gain: float              # -
    max_relative_rms: float      # -
    accel_window: float          # s
    median_samples: int          # -
    fold_delay: bool             # robot file: velocity_time_constant = lag-only fit
    min_time_constant: float     # s
    source: str                  # the YAML it came from

    def min_step(self, channel):
        """The smallest command change that counts as excitation on ``channel``."""
        return self.min_step_linear if channel == 'linear' else self.min_step_angular


def load_identification_settings(path=None):
    """Read and validate ``config/identify_base.yaml`` (one :class:`ConfigError` line if not)."""
    path = path or config_path('identify_base.yaml')
    d = require_section(load_yaml(path), 'identify_base', path)
    velocity = require(d, 'odometry.velocity', path, kind=str)
    if velocity not in ('mean', 'instantaneous'):
        raise ConfigError("%s: odometry.velocity must be 'mean' or 'instantaneous', got %r"
                          % (path, velocity))
    source = require(d, 'odometry.velocity_source', path, kind=str)
    if source not in ('auto', 'twist', 'pose'):
        raise ConfigError("%s: odometry.velocity_source must be 'auto', 'twist' or 'pose', got %r"
                          % (path, source))
    settings = IdentificationSettings(
        min_step_linear=require(d, 'excitation.min_step_linear', path, positive=True),
        min_step_angular=require(d, 'excitation.min_step_angular', path, positive=True),
        merge_gap=require(d, 'excitation.merge_gap', path, minimum=0.0),
        max_segment=require(d, 'excitation.max_segment', path, positive=True),
        min_segment_samples=require(d, 'excitation.min_segment_samples', path, kind=int,
                                    minimum=3),
        min_segments=require(d, 'excitation.min_segments', path, kind=int, minimum=1),
        min_odom_rate=require(d, 'odometry.min_rate', path, positive=True),
        max_odom_gap=require(d, 'odometry.max_gap', path, positive=True),
        average=velocity == 'mean',
        velocity_source=source,
        pose_motion=require(d, 'odometry.pose_motion', path, positive=True),
        max_command_gap=require(d, 'commands.max_gap', path, positive=True),
        max_time_constant=require(d, 'fit.max_time_constant', path, positive=True),
        max_delay=require(d, 'fit.max_delay', path, minimum=0.0),
        coarse_step=require(d, 'fit.coarse_step', path, positive=True),
        resolution=require(d, 'fit.resolution', path, positive=True),
        history=require(d, 'fit.history', path, positive=True),
        min_gain=require(d, 'fit.min_gain', path, minimum=0.0),
        max_relative_rms=require(d, 'fit.max_relative_rms', path, positive=True),
        accel_window=require(d, 'limits.accel_window', path, positive=True),
        median_samples=require(d, 'limits.median_samples', path, kind=int, minimum=1,
                               maximum=99),
        fold_delay=require(d, 'robot_file.fold_delay', path, kind=bool),
        min_time_constant=require(d, 'robot_file.min_time_constant', path, positive=True),
        source=path)
    if settings.resolution > settings.coarse_step:
        raise ConfigError('%s: fit.resolution (%g s) must not exceed fit.coarse_step (%g s)'
                          % (path, settings.resolution, settings.coarse_step))
    if settings.median_samples % 2 == 0:
        raise ConfigError('%s: limits.median_samples must be odd, got %d'
                          % (path, settings.median_samples))
    if settings.history < 5.0 * settings.max_time_constant:
        raise ConfigError('%s: fit.history (%g s) must be at least 5 x fit.max_time_constant'
                          % (path, settings.history))
    return settings


# ---------------------------------------------------------------------------------------------
# Series checks and the velocity from poses
# ---------------------------------------------------------------------------------------------

def _series(times, values, what):
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.ndim != 1 or values.shape != times.shape:
        raise IdentificationError('%s: times and values must be 1-D arrays of one length' % what)
    keep = np.isfinite(times) & np.isfinite(values)
    times, values = times[keep], values[keep]
    order = np.argsort(times, kind='stable')
    return times[order], values[order]


def velocities_from_poses(times, x, y, theta):
    """(times[1:], V, W): the mean velocities over each interval between consecutive poses,
    V the displacement along the mean heading over dt, W the wrapped heading change over dt.
    Intervals of zero length are dropped."""
    times, x, y, theta = (np.asarray(a, dtype=float) for a in (times, x, y, theta))
    dt = np.diff(times)
    turn = np.diff(np.unwrap(theta))
    heading = theta[:-1] + 0.5 * turn
    along = np.diff(x) * np.cos(heading) + np.diff(y) * np.sin(heading)
    keep = dt > 0.0
    return times[1:][keep], along[keep] / dt[keep], turn[keep] / dt[keep]


# ---------------------------------------------------------------------------------------------
# Excited segments
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Segment:
    """An excited stretch of one channel: from the start of an excitation to the next one."""

    channel: str        # 'linear' (V) or 'angular' (W)
    start: float        # s, the first command change of the excitation
    end: float          # s
    kind: str           # 'step' (one change), 'ramp' (monotone changes), 'mixed'
    amplitude: float    # |command range| over the excitation [m/s or rad/s]
    samples: int        # odometry samples in (start, end]


def _command_at(cmd_t, cmd_u, time):
    """The command in force at ``time`` (zero before the first)."""
    index = int(np.searchsorted(cmd_t, time, side='right')) - 1
    return float(cmd_u[index]) if index >= 0 else 0.0


def _excitations(cmd_t, cmd_u, merge_gap):
    """[(first change index, last change index)] of changes merged when closer than merge_gap."""
    previous = np.concatenate(([0.0], cmd_u[:-1]))
    changes = np.flatnonzero(np.abs(cmd_u - previous) > _CHANGE_TOLERANCE)
    groups = []
    for index in changes:
        if groups and cmd_t[index] - cmd_t[groups[-1][1]] <= merge_gap:
            groups[-1][1] = index
        else:
            groups.append([index, index])
    return groups


def find_segments(channel, cmd_t, cmd_u, odom_t, settings):
    """The excited segments of one channel (list of :class:`Segment`).

    An excitation is a run of command changes each within ``merge_gap`` of the previous one;
    it counts when the command's range over it (from the value before it) reaches
    ``min_step``. Its segment lasts until the next counted excitation, at most
    ``max_segment``, and ends early at a cmd_vel gap longer than ``max_command_gap`` while the
    held command is not zero and at an odometry gap longer than ``max_odom_gap``; segments with
    fewer than ``min_segment_samples`` odometry samples are dropped.
    """
    cmd_t, cmd_u = _series(cmd_t, cmd_u, 'commands')
    odom_t = np.sort(np.asarray(odom_t, dtype=float))
    if cmd_t.size == 0 or odom_t.size == 0:
        return []
    events = []
    for first, last in _excitations(cmd_t, cmd_u, settings.merge_gap):
        before = float(cmd_u[first - 1]) if first > 0 else 0.0
        values = np.concatenate(([before], cmd_u[first:last + 1]))
        amplitude = float(np.max(values) - np.min(values))
        if amplitude < settings.min_step(channel) - 1e-12:
            continue
        steps = np.diff(values)
        steps = steps[np.abs(steps) > _CHANGE_TOLERANCE]
        kind = ('step' if steps.size == 1 else
                'ramp' if np.all(steps > 0) or np.all(steps < 0) else 'mixed')
        events.append((float(cmd_t[first]), kind, amplitude))
    # where the command is unknown: a gap in cmd_vel while a non-zero command is held
    gaps = np.flatnonzero((np.diff(cmd_t) > settings.max_command_gap)
                          & (np.abs(cmd_u[:-1]) > _CHANGE_TOLERANCE))
    unknown_from = list(cmd_t[gaps] + settings.max_command_gap)
    if abs(cmd_u[-1]) > _CHANGE_TOLERANCE:
        unknown_from.append(float(cmd_t[-1]) + settings.max_command_gap)
    odom_gaps = np.flatnonzero(np.diff(odom_t) > settings.max_odom_gap)
    previous = np.concatenate(([0.0], cmd_u[:-1]))
    change_times = cmd_t[np.abs(cmd_u - previous) > _CHANGE_TOLERANCE]
    segments = []
    for number, (start, kind, amplitude) in enumerate(events):
        limit = events[number + 1][0] if number + 1 < len(events) else odom_t[-1]
        pieces = []
        piece_start = start
        while piece_start < limit - 1e-9:
            pieces.append((piece_start, min(limit, piece_start + settings.max_segment)))
            piece_start += settings.max_segment
        for piece_number, (begin, end) in enumerate(pieces):
            if piece_number and not np.any((change_times > begin) & (change_times < end)):
                break   # the command is steady: the segment ends after max_segment
            end = min([end] + [u for u in unknown_from if u > begin])
            later_gaps = [odom_t[g] for g in odom_gaps if odom_t[g + 1] > begin and odom_t[g] < end]
            if later_gaps:
                end = max(begin, float(later_gaps[0]))
            count = int(np.count_nonzero((odom_t > begin) & (odom_t <= end)))
            if count >= settings.min_segment_samples:
                segments.append(Segment(channel, begin, end, kind if piece_number == 0 else
                                        'continued', amplitude, count))
    return segments


# ---------------------------------------------------------------------------------------------
# The model on a segment and the grid search
# ---------------------------------------------------------------------------------------------

_BLOCK_ELEMENTS = 200000   # samples x command changes of one response evaluation (memory bound)


class _Block:
    """Segments evaluated in one :func:`.simulator.velocity_lag_response` call: the contiguous
    odometry from the sample before the first segment to the end of the last (so each sample's
    interval mean starts at its true predecessor), the segments' samples picked by a mask, and
    the commands from ``history`` seconds before the first segment to the end of the last."""

    __slots__ = ('times', 'mask', 'measured', 'cmd_t', 'cmd_u')

    def __init__(self, cmd_t, cmd_u, odom_t, odom_y, segments, history):
        start, end = segments[0].start, segments[-1].end
        first = int(np.searchsorted(odom_t, start, side='right'))
        last = int(np.searchsorted(odom_t, end, side='right'))
        previous = odom_t[first - 1] if first > 0 else odom_t[first] - (
            float(np.median(np.diff(odom_t))) if odom_t.size > 1 else 1e-3)
        inside = odom_t[first:last]
        mask = np.zeros(inside.size, dtype=bool)
        for segment in segments:
            mask |= (inside > segment.start) & (inside <= segment.end)
        self.times = np.concatenate(([previous], inside))
        self.mask = mask
        self.measured = odom_y[first:last][mask]
        self.cmd_t, self.cmd_u = _command_window(cmd_t, cmd_u, start - history, end)

    def response(self, time_constant, delay, average):
        """The unit-gain model response at the segments' odometry samples."""
        if self.cmd_t.size == 0:
            return np.zeros(self.measured.size)
        return velocity_lag_response(self.cmd_t, self.cmd_u, self.times, time_constant, delay,
                                     average)[1:][self.mask]


def _blocks(cmd_t, cmd_u, odom_t, odom_y, segments, history):
    """The segments as :class:`_Block` s, neighbours merged while one evaluation stays within
    ``_BLOCK_ELEMENTS`` (few long evaluations for a sparse recording, bounded for a long one)."""
    blocks, run = [], []
    previous = np.concatenate(([0.0], cmd_u[:-1]))
    change_times = cmd_t[np.abs(cmd_u - previous) > _CHANGE_TOLERANCE]

    def cost(members):
        begin, end = members[0].start - history, members[-1].end
        changes = int(np.count_nonzero((change_times > begin) & (change_times <= end))) + 1
        samples = int(np.count_nonzero((odom_t > members[0].start) & (odom_t <= end))) + 1
        return changes * samples

    for segment in sorted(segments, key=lambda s: s.start):
        if run and cost(run + [segment]) > _BLOCK_ELEMENTS:
            blocks.append(_Block(cmd_t, cmd_u, odom_t, odom_y, run, history))
            run = []
        run.append(segment)
    if run:
        blocks.append(_Block(cmd_t, cmd_u, odom_t, odom_y, run, history))
    return tuple(blocks)


def _command_window(cmd_t, cmd_u, begin, end):
    """The commands in [begin, end], led by the command in force at ``begin`` (held since then:
    for samples ``history`` later the older commands matter only through it)."""
    inside = (cmd_t > begin) & (cmd_t <= end)
    held = _command_at(cmd_t, cmd_u, begin)
    times = np.concatenate(([begin], cmd_t[inside]))
    values = np.concatenate(([held], cmd_u[inside]))
    if held == 0.0:
        times, values = times[1:], values[1:]
    return times, values


def model_response(cmd_t, cmd_u, sample_times, gain, time_constant, delay=0.0, average=True,
                   history=20.0, chunk=400):
    """``gain`` x :func:`.simulator.velocity_lag_response` at ``sample_times``, computed in
    chunks of samples with the commands of ``history`` seconds before each chunk (memory stays
    bounded for long recordings)."""
    cmd_t, cmd_u = _series(cmd_t, cmd_u, 'commands')
    sample_times = np.asarray(sample_times, dtype=float)
    out = np.zeros(sample_times.size)
    if cmd_t.size == 0 or sample_times.size == 0:
        return out
    step = float(np.median(np.diff(sample_times))) if sample_times.size > 1 else 1e-3
    for begin in range(0, sample_times.size, chunk):
        times = sample_times[begin:begin + chunk]
        before = sample_times[begin - 1] if begin > 0 else times[0] - step
        window_t, window_u = _command_window(cmd_t, cmd_u, before - history, times[-1])
        if window_t.size:
            out[begin:begin + chunk] = velocity_lag_response(
                window_t, window_u, np.concatenate(([before], times)), time_constant, delay,
                average)[1:]
    return gain * out


@dataclass(frozen=True)
class _Group:
    """Windows that share one gain, their residuals scaled by ``scale``."""

    windows: tuple
    scale: float = 1.0


def _evaluate(groups, time_constant, delay, average):
    """(cost, gains): the least-squares gain of each group for this (tau, d) and the RMS of the
    scaled residuals over all samples."""
    total, count, gains = 0.0, 0, []
    for group in groups:
        responses = [window.response(time_constant, delay, average) for window in group.windows]
        r = np.concatenate(responses)
        y = np.concatenate([window.measured for window in group.windows])
        energy = float(r @ r)
        gain = float(r @ y) / energy if energy > 1e-12 * max(float(y @ y), 1e-300) else 0.0
        error = (gain * r - y) / group.scale
        total += float(error @ error)
        count += error.size
        gains.append(gain)
    return math.sqrt(total / max(count, 1)), gains


def _search(groups, settings, fit_delay=True, start=None):
    """Least-squares (tau, d): a grid of ``coarse_step`` over the search ranges (as
    :func:`.simulator.fit_velocity_lag` starts), or the point ``start`` (tau, d), refined by a
    bounded Nelder-Mead simplex down to ``resolution``. Returns (cost, tau, d, gains)."""
    from scipy.optimize import minimize
    upper = (settings.max_time_constant, settings.max_delay if fit_delay else 0.0)

    def clipped(point):
        return (min(max(float(point[0]), 0.0), upper[0]),
                min(max(float(point[1]), 0.0), upper[1]) if fit_delay else 0.0)

    def cost(point):
        tau, delay = clipped(point if fit_delay else (point[0], 0.0))
        return _evaluate(groups, tau, delay, settings.average)[0]

    if start is None:
        coarse = settings.coarse_step
        taus = np.arange(0.0, upper[0] + 1e-12, coarse)
        delays = np.arange(0.0, upper[1] + 1e-12, coarse) if fit_delay else np.zeros(1)
        start = min(((cost((tau, delay)), (tau, delay)) for tau in taus for delay in delays),
                    key=lambda pair: pair[0])[1]
    start = clipped(start)
    dims = 2 if fit_delay else 1
    step = settings.coarse_step
    simplex = [list(start[:dims])]
    for k in range(dims):
        vertex = list(start[:dims])
        vertex[k] = vertex[k] + step if vertex[k] + step <= upper[k] else vertex[k] - step
        simplex.append(vertex)
    found = minimize(cost, np.array(start[:dims]), method='Nelder-Mead',
                     bounds=[(0.0, upper[k]) for k in range(dims)],
                     options={'xatol': settings.resolution, 'fatol': 1e-12,
                              'initial_simplex': np.array(simplex), 'maxiter': 400})
    best = clipped(found.x if fit_delay else (found.x[0], 0.0))
    if cost(start) < cost(best):
        best = start
    value, gains = _evaluate(groups, best[0], best[1], settings.average)
    tau = round(best[0] / settings.resolution) * settings.resolution
    delay = round(best[1] / settings.resolution) * settings.resolution
    rounded, rounded_gains = _evaluate(groups, tau, delay, settings.average)
    if rounded <= value * (1 + 1e-6):
        return rounded, round(tau, 9), round(delay, 9), rounded_gains
    return value, best[0], best[1], gains


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Spread:
    """A figure's values across the segments fitted one by one."""

    low: float
    high: float
    std: float

    @classmethod
    def of(cls, values):
        values = np.asarray(values, dtype=float)
        if values.size == 0:
            return cls(math.nan, math.nan, math.nan)
        return cls(float(values.min()), float(values.max()), float(values.std()))


@dataclass(frozen=True)
class ChannelFit:
    """The fit of one channel: K, tau, d on all its segments, the lag-only fit (d = 0), the
    per-segment fits and their spread."""

    channel: str
    gain: float                 # -
    time_constant: float        # s
    delay: float                # s
    rms: float                  # [channel unit] residual over the segments
    relative_rms: float         # rms / median step amplitude
    lag_only_gain: float        # -
    lag_only_time_constant: float  # s, d held at 0
    lag_only_rms: float         # [channel unit]
    segments: tuple             # Segment
    segment_fits: tuple         # (gain, tau, d, rms) per segment
    median_step: float          # [channel unit]
    samples: int                # odometry samples in the segments
    lag_only_segment_fits: tuple = ()   # (gain, tau, rms) per segment, d held at 0

    @property
    def gain_spread(self):
        return Spread.of([fit[0] for fit in self.segment_fits])

    @property
    def time_constant_spread(self):
        return Spread.of([fit[1] for fit in self.segment_fits])

    @property
    def delay_spread(self):
        return Spread.of([fit[2] for fit in self.segment_fits])

    @property
    def lag_only_gain_spread(self):
        return Spread.of([fit[0] for fit in self.lag_only_segment_fits])

    @property
    def lag_only_time_constant_spread(self):
        return Spread.of([fit[1] for fit in self.lag_only_segment_fits])


@dataclass(frozen=True)
class JointFit:
    """One tau and d for both channels (a gain each), residuals scaled by the median steps."""

    time_constant: float        # s
    delay: float                # s
    gains: tuple                # (K_V, K_W)
    relative_rms: float         # -
    lag_only_time_constant: float   # s, d held at 0
    lag_only_gains: tuple
    lag_only_relative_rms: float


@dataclass(frozen=True)
class ObservedLimits:
    """The largest speeds and accelerations the odometry showed."""

    max_linear_velocity: float       # m/s
    max_angular_velocity: float      # rad/s
    max_linear_acceleration: float   # m/s^2
    max_angular_acceleration: float  # rad/s^2


@dataclass
class BaseIdentification:
    """Everything :func:`identify` found."""

    linear: ChannelFit
    angular: ChannelFit
    joint: JointFit
    limits: ObservedLimits
    odom_rate: float                  # Hz, median
    duration: float                   # s, of the odometry
    velocity_source: str              # 'twist' or 'pose'
    settings: IdentificationSettings
    series: dict = field(default_factory=dict)   # the series fitted (for the figure)

    def channel(self, name):
        return self.linear if name == 'linear' else self.angular

    def robot_time_constant(self):
        """velocity_time_constant and command_delay of the robot file (``fold_delay``: the
        joint lag-only tau and no delay; else the joint tau and d)."""
        floor = self.settings.min_time_constant
        if self.settings.fold_delay:
            return max(floor, self.joint.lag_only_time_constant), 0.0
        return max(floor, self.joint.time_constant), self.joint.delay


def _running_median(values, width):
    """Median of each sample with its neighbours (``width`` samples, odd; the ends shrink)."""
    values = np.asarray(values, dtype=float)
    half = width // 2
    if half == 0 or values.size < 3:
        return values
    padded = np.concatenate((np.full(half, values[0]), values, np.full(half, values[-1])))
    stacked = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return np.median(stacked, axis=1)


def observed_limits(odom_t, odom_v, odom_w, window, median_samples=3):
    """:class:`ObservedLimits` of the odometry: max |V|, |W| and max |dV/dt|, |dW/dt|, after a
    running median over ``median_samples`` samples (one noisy sample is not a speed the base
    reached); each acceleration the velocity change from a sample to the first one at least
    ``window`` seconds later over their distance in time."""
    odom_t = np.asarray(odom_t, dtype=float)
    order = np.argsort(odom_t, kind='stable')
    odom_t = odom_t[order]
    odom_v = _running_median(np.asarray(odom_v, dtype=float)[order], median_samples)
    odom_w = _running_median(np.asarray(odom_w, dtype=float)[order], median_samples)
    later = np.searchsorted(odom_t, odom_t + window, side='left')
    valid = later < odom_t.size
    first, second = np.flatnonzero(valid), later[valid]
    dt = odom_t[second] - odom_t[first]

    def peak(values):
        return float(np.max(np.abs(values))) if np.size(values) else 0.0

    return ObservedLimits(peak(odom_v), peak(odom_w),
                          peak((odom_v[second] - odom_v[first]) / dt),
                          peak((odom_w[second] - odom_w[first]) / dt))


def _progress_none(_text):
    pass


def fit_channel(channel, cmd_t, cmd_u, odom_t, odom_y, settings, segments=None,
                progress=_progress_none):
    """Fit (K, tau, d) of one channel on its excited segments (:class:`ChannelFit`).

    Raises :class:`IdentificationError` when the channel has fewer than ``min_segments``
    segments, follows its commands with a gain below ``min_gain``, leaves a relative residual
    above ``max_relative_rms``, or puts tau or d on the upper end of the search range.
    """
    label = 'V' if channel == 'linear' else 'W'
    cmd_t, cmd_u = _series(cmd_t, cmd_u, 'commands')
    odom_t, odom_y = _series(odom_t, odom_y, 'odometry')
    if segments is None:
        segments = find_segments(channel, cmd_t, cmd_u, odom_t, settings)
    if len(segments) < settings.min_segments:
        raise IdentificationError(
            'no excitation on %s: %d segment(s) with a command change of at least %g %s and '
            '%d odometry samples, %d needed (drive steps, ramps and turns)' % (
                label, len(segments), settings.min_step(channel), UNITS[channel],
                settings.min_segment_samples, settings.min_segments))
    blocks = _blocks(cmd_t, cmd_u, odom_t, odom_y, segments, settings.history)
    samples = int(sum(block.measured.size for block in blocks))
    median_step = float(np.median([s.amplitude for s in segments]))
    progress('%s: fitting gain, lag and delay on %d segments (%d odometry samples)' % (
        label, len(segments), samples))
    cost, tau, delay, (gain,) = _search((_Group(blocks),), settings)
    lag_cost, lag_tau, _, (lag_gain,) = _search((_Group(blocks),), settings, fit_delay=False)
    segment_fits, lag_only_fits = [], []
    for number, segment in enumerate(segments):
        block = (_Group((_Block(cmd_t, cmd_u, odom_t, odom_y, [segment], settings.history),)),)
        s_cost, s_tau, s_delay, (s_gain,) = _search(block, settings, start=(tau, delay))
        segment_fits.append((s_gain, s_tau, s_delay, s_cost))
        s_cost, s_tau, _, (s_gain,) = _search(block, settings, fit_delay=False,
                                              start=(lag_tau, 0.0))
        lag_only_fits.append((s_gain, s_tau, s_cost))
        if (number + 1) % 10 == 0 and number + 1 < len(segments):
            progress('%s: segment %d of %d fitted alone' % (label, number + 1, len(segments)))
    fit = ChannelFit(channel, gain, tau, delay, cost, cost / median_step, lag_gain, lag_tau,
                     lag_cost, tuple(segments), tuple(segment_fits), median_step, samples,
                     tuple(lag_only_fits))
    if gain < settings.min_gain:
        raise IdentificationError(
            'the base did not follow cmd_vel on %s: steady gain %.3g (below %g)' % (
                label, gain, settings.min_gain))
    if fit.relative_rms > settings.max_relative_rms:
        raise IdentificationError(
            'the lag model does not explain the odometry on %s: residual %.3g %s is %.0f %% of '
            'the median step (at most %.0f %%)' % (label, cost, UNITS[channel],
                                                  100 * fit.relative_rms,
                                                  100 * settings.max_relative_rms))
    if tau >= settings.max_time_constant - settings.resolution or (
            settings.max_delay > 0 and delay >= settings.max_delay - settings.resolution):
        raise IdentificationError(
            'the fit on %s ran into the search range (tau %.3g s of at most %g s, delay %.3g s '
            'of at most %g s): the segments are too short for the base\'s response' % (
                label, tau, settings.max_time_constant, delay, settings.max_delay))
    return fit


def identify(cmd_t, cmd_v, cmd_w, odom_t, odom_v, odom_w, settings=None,
             progress=_progress_none, velocity_source='twist'):
    """Identify both channels and the observed limits (:class:`BaseIdentification`).

    Times in seconds on one clock. Raises :class:`IdentificationError` (one sentence) when
    there are no commands, when the odometry is too sparse (median rate below
    ``min_odom_rate``) and from :func:`fit_channel`.
    """
    settings = settings or load_identification_settings()
    cmd_t = np.asarray(cmd_t, dtype=float)
    if cmd_t.size == 0:
        raise IdentificationError('no cmd_vel messages: nothing to identify the base from')
    odom_t = np.asarray(odom_t, dtype=float)
    if odom_t.size < settings.min_segment_samples * settings.min_segments:
        raise IdentificationError('odometry too sparse: %d samples' % odom_t.size)
    rate = 1.0 / float(np.median(np.diff(np.sort(odom_t))))
    if not rate >= settings.min_odom_rate:
        raise IdentificationError('odometry too sparse: %.2f Hz median rate, at least %g Hz '
                                  'needed to resolve a velocity lag' % (rate,
                                                                         settings.min_odom_rate))
    fits = {}
    for channel, cmd_u, odom_y in (('linear', cmd_v, odom_v), ('angular', cmd_w, odom_w)):
        fits[channel] = fit_channel(channel, cmd_t, cmd_u, odom_t, odom_y, settings,
                                    progress=progress)
    progress('V and W: fitting one lag and delay for both channels')
    groups = []
    for channel, cmd_u, odom_y in (('linear', cmd_v, odom_v), ('angular', cmd_w, odom_w)):
        c_t, c_u = _series(cmd_t, cmd_u, 'commands')
        o_t, o_y = _series(odom_t, odom_y, 'odometry')
        fit = fits[channel]
        groups.append(_Group(_blocks(c_t, c_u, o_t, o_y, fit.segments, settings.history),
                             fit.median_step))
    cost, tau, delay, gains = _search(tuple(groups), settings)
    lag_cost, lag_tau, _, lag_gains = _search(tuple(groups), settings, fit_delay=False)
    joint = JointFit(tau, delay, tuple(gains), cost, lag_tau, tuple(lag_gains), lag_cost)
    limits = observed_limits(odom_t, odom_v, odom_w, settings.accel_window,
                             settings.median_samples)
    return BaseIdentification(fits['linear'], fits['angular'], joint, limits, rate,
                              float(np.ptp(odom_t)), velocity_source, settings,
                              series={'cmd_t': cmd_t, 'cmd_v': np.asarray(cmd_v, dtype=float),
                                      'cmd_w': np.asarray(cmd_w, dtype=float), 'odom_t': odom_t,
                                      'odom_v': np.asarray(odom_v, dtype=float),
                                      'odom_w': np.asarray(odom_w, dtype=float)})


def fitted_series(result, channel, lag_only=False):
    """The fitted model's velocity at the odometry samples of ``channel`` (for the figure)."""
    fit = result.channel(channel)
    series = result.series
    cmd = series['cmd_v'] if channel == 'linear' else series['cmd_w']
    if lag_only:
        return model_response(series['cmd_t'], cmd, series['odom_t'], fit.lag_only_gain,
                              fit.lag_only_time_constant, 0.0, result.settings.average,
                              result.settings.history)
    return model_response(series['cmd_t'], cmd, series['odom_t'], fit.gain, fit.time_constant,
                          fit.delay, result.settings.average, result.settings.history)


# ---------------------------------------------------------------------------------------------
# Synthetic recordings (tests, bench/bench_identify.py)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RecordingPlan:
    """``identify_base.recording_plan``: steps and turns to drive a base through."""

    linear: tuple           # m/s
    angular: tuple          # rad/s
    hold: float             # s
    command_rate: float     # Hz
    odometry_rate: float    # Hz
    odometry_noise: tuple   # (m/s, rad/s)

    def schedule(self):
        """(times [s], V, W) of the plan's commands (:func:`step_schedule`)."""
        return step_schedule(self.linear, self.angular, self.hold, self.command_rate)


def load_recording_plan(path=None):
    """``recording_plan`` of ``config/identify_base.yaml`` as a :class:`RecordingPlan`."""
    path = path or config_path('identify_base.yaml')
    d = require_section(load_yaml(path), 'identify_base', path)
    linear = require_list(d, 'recording_plan.linear', path)
    angular = require_list(d, 'recording_plan.angular', path, length=len(linear))
    noise = require_list(d, 'recording_plan.odometry_noise', path, length=2)
    if min(noise) < 0.0:
        raise ConfigError('%s: recording_plan.odometry_noise must be >= 0' % path)
    return RecordingPlan(tuple(linear), tuple(angular),
                         require(d, 'recording_plan.hold', path, positive=True),
                         require(d, 'recording_plan.command_rate', path, positive=True),
                         require(d, 'recording_plan.odometry_rate', path, positive=True),
                         tuple(noise))


def step_schedule(linear_levels, angular_levels, hold, rate, lead=1.0):
    """A recording plan of steps: each (V [m/s], W [rad/s]) pair of ``linear_levels`` and
    ``angular_levels`` (same length) held ``hold`` seconds, commands published at ``rate`` Hz,
    after ``lead`` seconds of zero commands and followed by ``hold`` seconds of zero.
    Returns (times [s], V, W)."""
    linear_levels = list(linear_levels) + [0.0]
    angular_levels = list(angular_levels) + [0.0]
    if len(linear_levels) != len(angular_levels):
        raise ValueError('linear_levels and angular_levels must have one length')
    count = int(round((lead + hold * len(linear_levels)) * rate))
    times = np.arange(count) / float(rate)
    index = np.clip(np.floor((times - lead) / hold).astype(int), -1, len(linear_levels) - 1)
    v = np.where(index >= 0, np.asarray(linear_levels)[np.maximum(index, 0)], 0.0)
    w = np.where(index >= 0, np.asarray(angular_levels)[np.maximum(index, 0)], 0.0)
    return times, v, w


def simulate_recording(limits, cmd_t, cmd_v, cmd_w, odom_rate, gains=(1.0, 1.0),
                       noise=(0.0, 0.0), seed=0, substeps=4):
    """What a recorder would store from a simulated base driven by these commands.

    A :class:`.simulator.PioneerSimulator` with ``limits`` (its velocity lag, command delay and
    rate limits) and input gains ``gains`` (``v_scale``, ``w_scale``) takes each command at its
    time; the odometry at ``odom_rate`` Hz reports the true pose and, as encoder odometry does,
    the mean V and W over the interval since the previous sample (:func:`velocities_from_poses`),
    plus Gaussian noise of std ``noise`` (m/s, rad/s) from ``seed``. Returns a dict of arrays
    ``t, v, w, x, y, theta`` (the first sample at the first command, at rest).
    """
    from .simulator import PioneerSimulator
    simulator = PioneerSimulator(limits, v_scale=gains[0], w_scale=gains[1])
    cmd_t, cmd_v, cmd_w = (np.asarray(a, dtype=float) for a in (cmd_t, cmd_v, cmd_w))
    period = 1.0 / float(odom_rate)
    start = float(cmd_t[0])
    simulator.reset(time=start)
    count = int(math.floor((cmd_t[-1] - start) / period)) + 1
    times = start + period * np.arange(count)
    poses = np.zeros((count, 3))
    poses[0] = simulator.pose
    events = np.concatenate((cmd_t, times[1:]))
    kinds = np.concatenate((np.zeros(cmd_t.size, dtype=int), np.arange(1, count)))
    order = np.lexsort((kinds != 0, events))   # at a tie, the command first
    for index in order:
        due = events[index]
        while simulator.time < due - 1e-12:
            simulator.step(now=min(due, simulator.time + period / substeps))
        if kinds[index] == 0:
            simulator.command(cmd_v[index], cmd_w[index], stamp=due)
        else:
            poses[kinds[index]] = simulator.pose
    theta = np.unwrap(poses[:, 2])
    rows_t, v, w = velocities_from_poses(times, poses[:, 0], poses[:, 1], theta)
    rng = np.random.default_rng(seed)
    v = v + noise[0] * rng.standard_normal(v.size)
    w = w + noise[1] * rng.standard_normal(w.size)
    return {'t': np.concatenate(([times[0]], rows_t)), 'v': np.concatenate(([0.0], v)),
            'w': np.concatenate(([0.0], w)), 'x': poses[:, 0], 'y': poses[:, 1],
            'theta': poses[:, 2]}


# ---------------------------------------------------------------------------------------------
# The robot file
# ---------------------------------------------------------------------------------------------

def _number(value, digits=4):
    text = '%.*g' % (digits, float(value))
    return text if any(c in text for c in '.en') else text + '.0'


def _quoted(text):
    """``text`` as a YAML double-quoted scalar (JSON strings are YAML)."""
    return json.dumps(str(text))


def _entry(indent, key, value, comment=''):
    """One ``key: value`` line, its comment aligned."""
    text = '%s%s:%s' % ('  ' * indent, key, ' %s' % value if value != '' else '')
    return '%-40s # %s' % (text, comment) if comment else text


def _pair(spread):
    return '[%s, %s]' % (_number(spread.low), _number(spread.high))


def _channel_lines(fit):
    unit = UNITS[fit.channel]
    return [
        _entry(1, fit.channel, ''),
        _entry(2, 'gain', _number(fit.gain), '[-] steady gain, applied / commanded'),
        _entry(2, 'time_constant', _number(fit.time_constant), '[s] tau, with the delay below'),
        _entry(2, 'delay', _number(fit.delay), '[s] transport delay'),
        _entry(2, 'rms', _number(fit.rms), '[%s] residual, %d segments, %d odometry samples' % (
            unit, len(fit.segments), fit.samples)),
        _entry(2, 'relative_rms', _number(fit.relative_rms), '[-] rms / median step (%s %s)' % (
            _number(fit.median_step), unit)),
        _entry(2, 'segments', '%d' % len(fit.segments), '[-] excited segments (%s)' % (
            ', '.join(sorted({s.kind for s in fit.segments})))),
        _entry(2, 'gain_range', _pair(fit.gain_spread),
               '[-] each segment fitted alone (std %s)' % _number(fit.gain_spread.std)),
        _entry(2, 'time_constant_range', _pair(fit.time_constant_spread),
               '[s] (std %s)' % _number(fit.time_constant_spread.std)),
        _entry(2, 'delay_range', _pair(fit.delay_spread),
               '[s] (std %s)' % _number(fit.delay_spread.std)),
        _entry(2, 'lag_only_gain', _number(fit.lag_only_gain), '[-] the fit with delay held at 0'),
        _entry(2, 'lag_only_time_constant', _number(fit.lag_only_time_constant), '[s]'),
        _entry(2, 'lag_only_rms', _number(fit.lag_only_rms), '[%s]' % unit),
        _entry(2, 'lag_only_gain_range', _pair(fit.lag_only_gain_spread),
               '[-] each segment alone (std %s)' % _number(fit.lag_only_gain_spread.std)),
        _entry(2, 'lag_only_time_constant_range', _pair(fit.lag_only_time_constant_spread),
               '[s] (std %s)' % _number(fit.lag_only_time_constant_spread.std)),
    ]


def robot_yaml_text(result, template, noise, name, bag, topics, template_path):
    """The robot file of an identification: ``robot:`` in the format of
    ``config/pioneer2dx.yaml`` (:func:`.robot.load_robot_limits` reads it), ``odometry_noise:``
    and the non-identifiable fields copied from ``template`` (a :class:`.robot.RobotLimits`) and
    ``noise`` (an :class:`.robot.OdometryNoise`), and ``identification:`` with the figures."""
    tau, delay = result.robot_time_constant()
    limits = result.limits
    joint = result.joint
    fold = result.settings.fold_delay
    floor = 1e-3   # the loader wants > 0; a channel never moved is refused before this
    lines = [
        '# Robot file of the base recorded in %s, written by `identify_base`.' % (
            ' '.join(str(bag).split())),
        '# cmd_vel: %s, odometry: %s (velocity from its %s, %.2f Hz, %.1f s).' % (
            topics[0], topics[1], result.velocity_source, result.odom_rate, result.duration),
        '# Identified: the velocity lag (and delay) and the limits the odometry showed. The speed',
        '# and acceleration limits are the largest SEEN in the recording, a lower bound of what',
        '# the base can do: raise them if you know better. command_timeout, wheel_base,',
        '# footprint_radius and odometry_noise are NOT identifiable from cmd_vel and odometry:',
        '# they are copied from %s; set your base\'s own.' % template_path,
        'robot:',
        _entry(1, 'name', _quoted(name)),
        _entry(1, 'max_linear_velocity', _number(max(limits.max_linear_velocity, floor)),
               'm/s, observed max |V|'),
        _entry(1, 'max_angular_velocity', _number(max(limits.max_angular_velocity, floor)),
               'rad/s, observed max |W|'),
        _entry(1, 'max_linear_acceleration',
               _number(max(limits.max_linear_acceleration, floor)), 'm/s^2, observed max |dV/dt|'),
        _entry(1, 'max_angular_acceleration',
               _number(max(limits.max_angular_acceleration, floor)),
               'rad/s^2, observed max |dW/dt|'),
    ]
    if fold:
        lines += [
            _entry(1, 'velocity_time_constant', _number(tau),
                   's, joint V+W fit with the delay held at 0: tau'),
            '%-40s # absorbs the dead time (as in pioneer2dx.yaml; the' % '',
            '%-40s # tracker previews the reference this far ahead).' % '',
            '%-40s # Free fit: tau %s s + delay %s s (identification).' % (
                '', _number(joint.time_constant), _number(joint.delay)),
            _entry(1, 'command_delay', '0.0', 's, folded into velocity_time_constant'),
        ]
    else:
        lines += [
            _entry(1, 'velocity_time_constant', _number(tau), 's, joint V+W fit, free delay'),
            _entry(1, 'command_delay', _number(delay), 's, the transport delay of that fit'),
        ]
    lines += [
        _entry(1, 'command_timeout', _number(template.command_timeout),
               's, from the template (not identifiable)'),
        _entry(1, 'wheel_base', _number(template.wheel_base),
               'm, from the template (not identifiable)'),
        _entry(1, 'footprint_radius', _number(template.footprint_radius),
               'm, from the template (not identifiable)'),
        '',
        '# Assumed wheel-odometry errors, from the template (not identified).',
        'odometry_noise:',
        _entry(1, 'distance_sigma', _number(noise.distance_sigma), 'm / sqrt(m)'),
        _entry(1, 'rotation_sigma', _number(noise.rotation_sigma), 'rad / sqrt(rad)'),
        _entry(1, 'rotation_per_distance_sigma', _number(noise.rotation_per_distance_sigma),
               'rad / sqrt(m)'),
        _entry(1, 'heading_drift', _number(noise.heading_drift), 'rad / m'),
        '',
        '# The fit (robust_tracker.sim.identification): per channel measured = gain x',
        '# 1/(tau s + 1) cmd(t - delay) on the excited segments, and again with the delay held',
        '# at 0 (lag_only_*); joint = one tau and delay for V and W (a gain each), residuals',
        '# scaled by each channel\'s median step. The ranges are the segments fitted one by one',
        '# (the confidence figure beside the rms). design_controller --robot reads the gains,',
        '# the ranges and the free fit from here.',
        'identification:',
        _entry(1, 'bag', _quoted(bag)),
        _entry(1, 'cmd_topic', _quoted(topics[0])),
        _entry(1, 'odom_topic', _quoted(topics[1])),
        _entry(1, 'odom_rate', _number(result.odom_rate), '[Hz] median'),
        _entry(1, 'velocity_source', result.velocity_source),
        _entry(1, 'fold_delay', 'true' if fold else 'false',
               'velocity_time_constant is the lag-only fit'),
        _entry(1, 'joint', ''),
        _entry(2, 'time_constant', _number(joint.time_constant), '[s]'),
        _entry(2, 'delay', _number(joint.delay), '[s]'),
        _entry(2, 'gains', '[%s, %s]' % tuple(_number(g) for g in joint.gains), '[-] V, W'),
        _entry(2, 'relative_rms', _number(joint.relative_rms), '[-]'),
        _entry(2, 'lag_only_time_constant', _number(joint.lag_only_time_constant),
               '[s] delay held at 0'),
        _entry(2, 'lag_only_gains', '[%s, %s]' % tuple(_number(g) for g in joint.lag_only_gains),
               '[-] V, W'),
        _entry(2, 'lag_only_relative_rms', _number(joint.lag_only_relative_rms), '[-]'),
    ]
    lines += _channel_lines(result.linear) + _channel_lines(result.angular)
    return '\n'.join(lines) + '\n'


def summary_lines(result):
    """Human-readable lines of the identified figures."""
    rows = []
    for fit in (result.linear, result.angular):
        unit = UNITS[fit.channel]
        label = 'V' if fit.channel == 'linear' else 'W'
        tau, delay, gain = fit.time_constant_spread, fit.delay_spread, fit.gain_spread
        rows.append('%s: gain %.3f, tau %.3f s, delay %.3f s, rms %.4f %s (%.0f %% of the median '
                    'step %.3g %s), %d segments: gain %.3f..%.3f, tau %.3f..%.3f s, delay '
                    '%.3f..%.3f s' % (label, fit.gain, fit.time_constant, fit.delay, fit.rms,
                                       unit, 100 * fit.relative_rms, fit.median_step, unit,
                                       len(fit.segments), gain.low, gain.high, tau.low,
                                       tau.high, delay.low, delay.high))
        rows.append('%s, delay held at 0: gain %.3f, tau %.3f s, rms %.4f %s' % (
            label, fit.lag_only_gain, fit.lag_only_time_constant, fit.lag_only_rms, unit))
    joint = result.joint
    rows.append('V+W joint: tau %.3f s, delay %.3f s (relative rms %.3f); delay held at 0: '
                'tau %.3f s (relative rms %.3f)' % (joint.time_constant, joint.delay,
                                                    joint.relative_rms,
                                                    joint.lag_only_time_constant,
                                                    joint.lag_only_relative_rms))
    limits = result.limits
    rows.append('observed: |V| <= %.3f m/s, |W| <= %.3f rad/s, |dV/dt| <= %.3f m/s^2, '
                '|dW/dt| <= %.3f rad/s^2' % (limits.max_linear_velocity,
                                            limits.max_angular_velocity,
                                            limits.max_linear_acceleration,
                                            limits.max_angular_acceleration))
    return rows
