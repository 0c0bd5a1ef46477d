"""What ``tracker_node`` and ``leader_follower_node`` publish on ``/diagnostics``: rolling statistics
and the OK / WARN / ERROR decisions, from numbers and the thresholds of ``config/diagnostics.yaml``.

Everything here is plain Python and needs no running ROS graph (unit-tested in
test/test_diagnostics.py); the nodes feed it their timestamps and states and publish
:func:`status_message`'s ``diagnostic_msgs/DiagnosticStatus``, one per node, named
``robust_tracker: <namespace/node>`` (what ``rqt_robot_monitor`` and ``diagnostic_aggregator``
list), the way ``diagnostic_updater`` would: on the absolute topic ``/diagnostics``, every
``period`` seconds and on every state change.

The level of a status is the worst of its checks (:func:`summary`); its message is the node's
state, followed by every value beyond its threshold (``"tracking; odometry rate 3.2 Hz < 5 Hz"``).
"""
import collections
import dataclasses
import math

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from ..config import ConfigError, config_path, load_yaml, require, require_section

OK, WARN, ERROR = 0, 1, 2          # diagnostic_msgs/DiagnosticStatus levels
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR'}
TOPIC = '/diagnostics'             # absolute, as diagnostic_updater: one topic for every robot
STATUS_PREFIX = 'robust_tracker: '


# ---------------------------------------------------------------------------------------------
# thresholds (config/diagnostics.yaml)
# ---------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TrackerThresholds:
    """tracker_node's thresholds (see config/diagnostics.yaml for each one's meaning and unit)."""
    warn_states: tuple
    error_states: tuple
    odom_age_warn: float          # s
    odom_age_error: float         # s
    odom_rate_warn: float         # Hz
    odom_rate_error: float        # Hz
    path_age_warn: float          # s, 0 = not judged
    period_mean_tolerance: float  # fraction of T0
    period_max_warn: float        # multiples of T0
    period_max_error: float       # multiples of T0
    compute_warn: float           # fraction of T0
    compute_error: float          # fraction of T0
    tracking_error_warn: float    # m
    tracking_error_error: float   # m


@dataclasses.dataclass(frozen=True)
class LeaderThresholds:
    """leader_follower_node's thresholds (config/diagnostics.yaml)."""
    warn_states: tuple
    error_states: tuple
    scan_rate_warn: float         # Hz
    scan_rate_error: float        # Hz
    scan_age_warn: float          # s
    scan_age_error: float         # s


@dataclasses.dataclass(frozen=True)
class DiagnosticsConfig:
    period: float                 # s between publications
    window: float                 # s of the rolling statistics
    tracker: TrackerThresholds
    leader: LeaderThresholds


def _states(section, key, path):
    value = section.get(key)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError('%s: %s must be a list of state names, got %r' % (path, key, value))
    return tuple(value)


def _pair(section, warn_key, error_key, path, falling=False):
    """(warn, error) thresholds, both >= 0 and ordered: error beyond warn in the bad direction."""
    warn = require(section, warn_key, path, minimum=0.0)
    error = require(section, error_key, path, minimum=0.0)
    if (error > warn) if falling else (error < warn):
        raise ConfigError('%s: %s (%g) must be %s %s (%g)' % (
            path, error_key, error, 'below' if falling else 'at least', warn_key, warn))
    return warn, error


def load_diagnostics_config(path=None):
    """``config/diagnostics.yaml`` (or ``path``) as a :class:`DiagnosticsConfig`; raises
    :class:`~robust_tracker.config.ConfigError` naming the file and the bad key."""
    source = path or config_path('diagnostics.yaml')
    data = load_yaml(source)
    common = require_section(data, 'diagnostics', source)
    trk = require_section(data, 'tracker', source)
    lead = require_section(data, 'leader', source)
    odom_age = _pair(trk, 'odom_age_warn', 'odom_age_error', source)
    odom_rate = _pair(trk, 'odom_rate_warn', 'odom_rate_error', source, falling=True)
    period_max = _pair(trk, 'period_max_warn', 'period_max_error', source)
    compute = _pair(trk, 'compute_warn', 'compute_error', source)
    error = _pair(trk, 'tracking_error_warn', 'tracking_error_error', source)
    scan_rate = _pair(lead, 'scan_rate_warn', 'scan_rate_error', source, falling=True)
    scan_age = _pair(lead, 'scan_age_warn', 'scan_age_error', source)
    tracker = TrackerThresholds(
        _states(trk, 'warn_states', source), _states(trk, 'error_states', source),
        odom_age[0], odom_age[1], odom_rate[0], odom_rate[1],
        require(trk, 'path_age_warn', source, minimum=0.0),
        require(trk, 'period_mean_tolerance', source, positive=True),
        period_max[0], period_max[1], compute[0], compute[1], error[0], error[1])
    leader = LeaderThresholds(
        _states(lead, 'warn_states', source), _states(lead, 'error_states', source),
        scan_rate[0], scan_rate[1], scan_age[0], scan_age[1])
    return DiagnosticsConfig(period=require(common, 'period', source, positive=True),
                             window=require(common, 'window', source, positive=True),
                             tracker=tracker, leader=leader)


def load_or_packaged(path, logger):
    """The thresholds of ``path`` ('' = the packaged file); a file that does not load is logged
    as one error line and the packaged thresholds are used instead (a node keeps running)."""
    try:
        return load_diagnostics_config(path or None)
    except ConfigError as error:
        logger.error('diagnostics_file: %s; using the packaged thresholds' % error)
        return load_diagnostics_config()


# ---------------------------------------------------------------------------------------------
# rolling statistics
# ---------------------------------------------------------------------------------------------
class RollingWindow:
    """Events (time [s], optional value) of the last ``window`` seconds.

    :meth:`rate` is events per second from their spacing ((n - 1) / (t_n - t_1), 0 with fewer
    than two in the window: a stream that stopped reads 0 once its last events left the window);
    :meth:`intervals` the mean and longest gap between consecutive events (a control loop's
    period); :meth:`values` the mean and largest value (a compute time).
    """

    def __init__(self, window):
        if not (math.isfinite(window) and window > 0.0):
            raise ValueError('window must be a positive number of seconds, got %r' % (window,))
        self.window = float(window)
        self._times = collections.deque()
        self._values = collections.deque()

    def add(self, time, value=None):
        """Record an event; an event older than the newest one (a clock reset) clears the window."""
        time = float(time)
        if self._times and time < self._times[-1]:
            self.clear()
        self._times.append(time)
        self._values.append(value)

    def clear(self):
        self._times.clear()
        self._values.clear()

    def _prune(self, now):
        start = float(now) - self.window
        while self._times and self._times[0] < start:
            self._times.popleft()
            self._values.popleft()

    def count(self, now):
        self._prune(now)
        return len(self._times)

    @property
    def latest(self):
        """Time of the newest event, or None."""
        return self._times[-1] if self._times else None

    def rate(self, now):
        """Events per second in the window ending at ``now`` (0.0 with fewer than two)."""
        self._prune(now)
        if len(self._times) < 2:
            return 0.0
        span = self._times[-1] - self._times[0]
        return (len(self._times) - 1) / span if span > 0.0 else math.inf

    def intervals(self, now):
        """(mean, max) [s] of the gaps between consecutive events in the window, or (nan, nan)."""
        self._prune(now)
        if len(self._times) < 2:
            return math.nan, math.nan
        times = list(self._times)
        gaps = [b - a for a, b in zip(times, times[1:])]
        return (times[-1] - times[0]) / len(gaps), max(gaps)

    def values(self, now):
        """(mean, max) of the values recorded in the window, or (nan, nan)."""
        self._prune(now)
        values = [v for v in self._values if v is not None]
        if not values:
            return math.nan, math.nan
        return sum(values) / len(values), max(values)


# ---------------------------------------------------------------------------------------------
# level decisions
# ---------------------------------------------------------------------------------------------
def state_level(state, warn_states, error_states):
    """ERROR, WARN or OK for a state name, by the lists of config/diagnostics.yaml."""
    if state in error_states:
        return ERROR
    if state in warn_states:
        return WARN
    return OK


def above(name, value, warn, error, unit, digits=3, missing=None):
    """(level, text) of a value that is bad when large: ERROR beyond ``error``, WARN beyond
    ``warn``, else (OK, None). A non-finite value (nothing measured yet) is judged as infinite,
    its text ``missing`` when given."""
    value = math.inf if not math.isfinite(value) else value
    if missing is not None and math.isinf(value):
        return (ERROR if math.isfinite(error) else WARN), missing
    if value > error:
        return ERROR, '%s %s %s > %s %s' % (name, _number(value, digits), unit,
                                            _number(error, digits), unit)
    if value > warn:
        return WARN, '%s %s %s > %s %s' % (name, _number(value, digits), unit,
                                           _number(warn, digits), unit)
    return OK, None


def below(name, value, warn, error, unit, digits=1):
    """(level, text) of a value that is bad when small (a rate): ERROR below ``error``, WARN
    below ``warn``; NaN reads as 0."""
    value = 0.0 if math.isnan(value) else value
    if value < error:
        return ERROR, '%s %s %s < %s %s' % (name, _number(value, digits), unit,
                                            _number(error, digits), unit)
    if value < warn:
        return WARN, '%s %s %s < %s %s' % (name, _number(value, digits), unit,
                                           _number(warn, digits), unit)
    return OK, None


def summary(state, level, checks):
    """(level, message): the worst of ``level`` (the state's) and the ``checks``' levels; the
    message is ``state`` followed by the text of every check that is not OK, ``; ``-separated."""
    texts = [text for check_level, text in checks if check_level > OK and text]
    worst = max([level] + [check_level for check_level, _ in checks])
    return worst, '; '.join([state] + texts)


def tracker_checks(thresholds, sample_time, odom_age, odom_rate, path_age, period_mean,
                   period_max, compute_max, tracking_error):
    """The checks of an active tracker_node, as [(level, text)].

    ``sample_time`` T0 [s] scales the loop checks; ``odom_age`` [s] (inf: none yet), ``odom_rate``
    [Hz], ``path_age`` [s] (None: no path), ``period_mean``/``period_max`` [s] of the control loop
    and ``compute_max`` [s] over the window (NaN: not measured yet, not judged), ``tracking_error``
    [m] (None: not tracking, not judged).
    """
    t = thresholds
    checks = [above('odometry age', odom_age, t.odom_age_warn, t.odom_age_error, 's',
                    missing='no odometry received')]
    if math.isfinite(odom_age):     # (no odometry at all: one text, not two)
        checks.append(below('odometry rate', odom_rate, t.odom_rate_warn, t.odom_rate_error, 'Hz'))
    if path_age is not None and t.path_age_warn > 0.0:
        checks.append(above('path age', path_age, t.path_age_warn, math.inf, 's', 1))
    if math.isfinite(period_mean) and \
            abs(period_mean - sample_time) > t.period_mean_tolerance * sample_time:
        checks.append((WARN, 'loop period mean %.4f s differs from T0 = %g s by more than %g %%' % (
            period_mean, sample_time, 100.0 * t.period_mean_tolerance)))
    if math.isfinite(period_max):
        checks.append(above('loop period max', period_max, t.period_max_warn * sample_time,
                            t.period_max_error * sample_time, 's'))
    if math.isfinite(compute_max):
        checks.append(above('compute time max', compute_max, t.compute_warn * sample_time,
                            t.compute_error * sample_time, 's', 4))
    if tracking_error is not None:
        checks.append(above('tracking error', tracking_error, t.tracking_error_warn,
                            t.tracking_error_error, 'm'))
    return checks


def leader_checks(thresholds, scan_rate, scan_age):
    """The checks of leader_follower_node: processed ``scan_rate`` [Hz] and ``scan_age`` [s]
    (inf: no scan processed yet)."""
    t = thresholds
    checks = [above('scan age', scan_age, t.scan_age_warn, t.scan_age_error, 's',
                    missing='no scan processed')]
    if math.isfinite(scan_age):
        checks.append(below('scan rate', scan_rate, t.scan_rate_warn, t.scan_rate_error, 'Hz'))
    return checks


# ---------------------------------------------------------------------------------------------
# the message
# ---------------------------------------------------------------------------------------------
def _number(value, digits=3):
    if value is None:
        return 'none'
    if isinstance(value, float):
        if math.isinf(value):
            return 'inf' if value > 0 else '-inf'
        if math.isnan(value):
            return 'nan'
        return '%.*f' % (digits, value)
    return str(value)


def status_name(fully_qualified_name):
    """``robust_tracker: tracker_node`` for ``/tracker_node``, ``robust_tracker:
    robot_1/tracker_node`` in a namespace (names stay unique across robots on /diagnostics)."""
    return STATUS_PREFIX + fully_qualified_name.lstrip('/')


def status_message(name, hardware_id, level, message, values, digits=3):
    """A ``diagnostic_msgs/DiagnosticStatus``; ``values`` is a list of (key, value) with numbers
    formatted to ``digits`` decimals (inf, nan and None spelled out)."""
    return DiagnosticStatus(
        level=bytes([int(level)]), name=name, message=message, hardware_id=hardware_id,
        values=[KeyValue(key=key, value=_number(value, digits)) for key, value in values])
