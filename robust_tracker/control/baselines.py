"""What the baseline controllers share: their parameters (``config/baselines.yaml``) and the
per-step helpers (progress along the path, speed estimate from poses).

The baselines are :class:`robust_tracker.control.kanayama.KanayamaController` and
:class:`robust_tracker.control.pure_pursuit.PurePursuitController`; their tuning lives above the
evaluator, in :mod:`robust_tracker.evaluate.tuning`. No rclpy.
"""
import dataclasses
import math
from typing import Optional

from ..config import ConfigError, config_path, load_yaml, require, require_section
from ..reference.angles import wrap_angle
from ..reference.trajectories import Trajectory
from .interface import TrackingInputError


BASELINES_YAML = 'baselines.yaml'
_SECTION = 'baselines'


# ----------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class KanayamaParams:
    """Gains and settings of :class:`KanayamaController` (SI units)."""

    k_x: float             # 1/s, longitudinal gain
    k_y: float             # rad/m^2, lateral gain
    k_theta: float         # rad/m, heading gain
    max_lead: float        # m, untimed paths: reference lead over the robot's projection
    nominal_speed: float   # m/s, untimed paths: speed of the reference along the path
    goal_tolerance: float  # m
    goal_speed: float      # m/s and rad/s: "stopped" below this measured speed
    goal_timeout: float    # s after the reference ends: give up and stop

    def validate(self):
        """Raise :class:`ConfigError` unless every value is finite and > 0."""
        _check_params(self, positive=[f.name for f in dataclasses.fields(self)])
        return self


@dataclasses.dataclass(frozen=True)
class PurePursuitParams:
    """Parameters of :class:`PurePursuitController`, named and meant as in Nav2's RPP (SI units).

    ``desired_linear_vel`` None means "the trajectory's nominal speed" (length / duration for a
    timed trajectory, ``nominal_speed`` for a geometric path), the fair setting for comparison.
    """

    lookahead_dist: float                       # m
    use_velocity_scaled_lookahead_dist: bool
    min_lookahead_dist: float                   # m
    max_lookahead_dist: float                   # m
    lookahead_time: float                       # s
    use_regulated_linear_velocity_scaling: bool
    regulated_linear_scaling_min_radius: float  # m
    regulated_linear_scaling_min_speed: float   # m/s
    approach_velocity_scaling_dist: float       # m
    min_approach_linear_velocity: float         # m/s
    use_rotate_to_heading: bool
    rotate_to_heading_min_angle: float          # rad
    rotate_to_heading_angular_vel: float        # rad/s
    yaw_goal_tolerance: float                   # rad
    max_robot_pose_search_dist: float           # m
    nominal_speed: float                        # m/s
    goal_tolerance: float                       # m
    goal_speed: float                           # m/s and rad/s
    desired_linear_vel: Optional[float] = None  # m/s, None = the trajectory's nominal speed

    _FLAGS = ('use_velocity_scaled_lookahead_dist', 'use_regulated_linear_velocity_scaling',
              'use_rotate_to_heading')
    _NONNEGATIVE = ('regulated_linear_scaling_min_speed', 'min_approach_linear_velocity')

    def validate(self):
        """Raise :class:`ConfigError` unless every value is of the right kind and in range."""
        numbers = [f.name for f in dataclasses.fields(self)
                   if f.name not in self._FLAGS and f.name != 'desired_linear_vel']
        _check_params(self, flags=self._FLAGS, nonnegative=self._NONNEGATIVE,
                      positive=[key for key in numbers if key not in self._NONNEGATIVE])
        if self.min_lookahead_dist > self.max_lookahead_dist:
            raise ConfigError('PurePursuitParams: min_lookahead_dist %r > max_lookahead_dist %r'
                              % (self.min_lookahead_dist, self.max_lookahead_dist))
        if self.desired_linear_vel is not None:
            _check_params(self, positive=('desired_linear_vel',))
        return self


def _check_params(params, positive=(), nonnegative=(), flags=()):
    name = type(params).__name__
    for key in flags:
        if not isinstance(getattr(params, key), bool):
            raise ConfigError('%s.%s must be true or false, got %r'
                              % (name, key, getattr(params, key)))
    for key in tuple(positive) + tuple(nonnegative):
        value = getattr(params, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError('%s.%s must be a finite number, got %r' % (name, key, value))
        if key in positive and not value > 0:
            raise ConfigError('%s.%s must be > 0, got %r' % (name, key, value))
        if key in nonnegative and value < 0:
            raise ConfigError('%s.%s must be >= 0, got %r' % (name, key, value))


_SHARED = ('nominal_speed', 'goal_tolerance', 'goal_speed')


def load_baseline_config(path=None):
    """Read ``config/baselines.yaml``: a dict with ``sample_time`` [s], ``kanayama``
    (:class:`KanayamaParams`), ``pure_pursuit`` (:class:`PurePursuitParams`) and ``tuning``
    (the raw ``tuning:`` section: budget and search spaces, see :func:`tuning_grid`)."""
    path = path or config_path(BASELINES_YAML)
    data = load_yaml(path)
    section = require_section(data, _SECTION, path)
    shared = {key: require(section, key, path, positive=True) for key in _SHARED}
    sample_time = require(section, 'sample_time', path, positive=True)
    kanayama = {key: require(section, 'kanayama.' + key, path, positive=True)
                for key in ('k_x', 'k_y', 'k_theta', 'max_lead', 'goal_timeout')}
    kanayama = KanayamaParams(**kanayama, **shared).validate()
    rpp = {}
    for field in dataclasses.fields(PurePursuitParams):
        if field.name in _SHARED or field.name == 'desired_linear_vel':
            continue
        kind = bool if field.name in PurePursuitParams._FLAGS else float
        rpp[field.name] = require(section, 'pure_pursuit.' + field.name, path, kind=kind)
    pure_pursuit = PurePursuitParams(**rpp, **shared).validate()
    tuning = section.get('tuning', {})
    if not isinstance(tuning, dict):
        raise ConfigError('%s: baselines.tuning must be a mapping' % path)
    return {'sample_time': sample_time, 'kanayama': kanayama, 'pure_pursuit': pure_pursuit,
            'tuning': tuning, 'path': path}


def make_params(params_cls, key, params, overrides):
    """``params`` (default: from the config) with ``overrides`` applied, validated."""
    if params is None:
        params = load_baseline_config()[key]
    if overrides:
        unknown = set(overrides) - {f.name for f in dataclasses.fields(params_cls)}
        if unknown:
            raise ConfigError('%s: unknown parameter(s) %s' % (params_cls.__name__, sorted(unknown)))
        params = dataclasses.replace(params, **overrides)
    return params.validate()


# ----------------------------------------------------------------------------------------------
# Shared per-step helpers
# ----------------------------------------------------------------------------------------------

def check_trajectory(trajectory):
    if not isinstance(trajectory, Trajectory):
        raise TrackingInputError('trajectory must be a robust_tracker.reference.trajectories.Trajectory, '
                                 'got %r' % (type(trajectory).__name__,))
    return trajectory


class PathProgress:
    """Where the robot is along a trajectory's polyline.

    :func:`~robust_tracker.reference.trajectories.project_onto_polyline` (through
    :meth:`Trajectory.project`, which passes the trajectory's stored arc lengths) with the
    previous segment as ``hint``, searching only ``window`` metres of path ahead of the last
    foot point - Nav2's ``transformGlobalPlan`` (closest pose within
    ``max_robot_pose_search_dist``, passed poses pruned). Progress never goes backwards, so a
    self-crossing path (the figure-eight) is not short-cut at the crossing."""

    __slots__ = ('_trajectory', '_arcs', 'window', 'arc', 'segment', 'distance', 'foot')

    def __init__(self, trajectory, window, pose):
        self._trajectory = trajectory
        self._arcs = trajectory.arc_lengths.tolist()
        self.window = window
        self.arc = 0.0
        self.segment = 0
        self.distance = 0.0
        self.foot = (float(trajectory.x[0]), float(trajectory.y[0]))
        self.update(pose[0], pose[1])

    def update(self, px, py):
        """Project (px, py) [m] onto the path near the last projection; returns the arc [m]."""
        # project_onto_polyline counts its window from the start of the hint segment; count it
        # from the last foot point, so that a segment longer than the window can be left
        window = self.window + (self.arc - self._arcs[self.segment])
        arc, distance, segment, fx, fy = self._trajectory.project(
            px, py, hint=self.segment, window=window)
        if arc >= self.arc:
            self.arc, self.segment, self.foot = arc, segment, (fx, fy)
        self.distance = distance
        return self.arc


class SpeedEstimate:
    """Robot speeds (V [m/s], W [rad/s]) from the last two measured poses: the controllers see
    poses only (Nav2 reads them from odometry)."""

    __slots__ = ('linear', 'angular', '_last')

    def __init__(self):
        self.linear = 0.0
        self.angular = 0.0
        self._last = None

    def update(self, time, x, y, theta):
        last = self._last
        if last is not None and time > last[0]:
            dt = time - last[0]
            mid = last[3] + 0.5 * wrap_angle(theta - last[3])
            self.linear = ((x - last[1]) * math.cos(mid) + (y - last[2]) * math.sin(mid)) / dt
            self.angular = wrap_angle(theta - last[3]) / dt
        self._last = (time, x, y, theta)

    def stopped(self, tolerance):
        return abs(self.linear) <= tolerance and abs(self.angular) <= tolerance


def trajectory_nominal_speed(trajectory, default):
    """The trajectory's nominal speed [m/s]: length / duration when timed, else ``default``."""
    if trajectory.timed and trajectory.duration > 0.0:
        return trajectory.length / trajectory.duration
    return default
