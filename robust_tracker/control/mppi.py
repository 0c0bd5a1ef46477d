"""Nav2's MPPI controller (``nav2_mppi_controller``, Jazzy) re-implemented in vectorised numpy:
a baseline the H-infinity tracker is compared against. Its parameters are in
``config/baselines.yaml`` (``baselines.mppi``), named as in Nav2. No rclpy.

Sources followed (github.com/ros-navigation/navigation2, package ``nav2_mppi_controller``, read
from the repository's current files; the parts used here have the Jazzy structure) -
``src/optimizer.cpp`` (``getParams`` defaults, ``generateNoisedTrajectories``,
``updateStateVelocities``, ``integrateStateVelocities``, ``updateControlSequence``,
``applyControlSequenceConstraints``, ``shiftControlSequence``, ``setOffset``),
``src/motion_models.cpp`` (``DiffDriveMotionModel::predict``: velocities bounded by the
acceleration limits, written back into the sampled controls), ``src/noise_generator.cpp``
(``regenerate_noises``), ``include/.../tools/utils.hpp`` (``savitskyGolayFilter``,
``findPathFurthestReachedPoint``, ``findClosestPathPt``, ``posePointAngle``) and
``src/critics/{constraint,goal,goal_angle,path_align,path_follow,path_angle,prefer_forward}_critic.cpp``
with the default weights, powers and thresholds of the Nav2 Jazzy configuration guide
(docs.nav2.org, "MPPI Controller").

Per control sample (:meth:`MppiController.step`):

1. the local plan: the path from the robot's projection (:class:`PathProgress`, Nav2's
   ``transformGlobalPlan``) to ``prune_distance`` ahead, resampled every ``path_resolution``
   metres (what Nav2's planners output on a 5 cm costmap, so that the critics' point offsets mean
   what they mean in Nav2);
2. ``batch_size`` control sequences of ``time_steps`` steps: the previous optimal sequence u plus
   Gaussian noise (std ``vx_std``, ``wz_std``; drawn once per reset, Nav2's default, or every
   cycle with ``regenerate_noises``), clamped to [vx_min, vx_max] and [-wz_max, wz_max], then
   rate-limited step by step by the acceleration limits starting from the measured speed (or the
   last command, ``open_loop``) - the motion model; the bounded controls replace the sampled ones,
   as in Nav2;
3. rollouts of the unicycle (eq. (1), explicit Euler with Nav2's ordering: step k moves along the
   heading reached after step k - 1) every ``model_dt``;
4. costs from the critics (see :func:`critic_costs`), plus Nav2's control cost
   gamma / std^2 * sum_k u_k (c_k - u_k) for each channel;
5. softmax weights w = exp(-(c - min c) / temperature) / sum, u <- sum_b w_b c_b; Nav2's
   Savitzky-Golay smoothing (9 points, quadratic, with the 4 last commands as history); the
   sequence clamped and rate-limited again;
6. the command is u_0; the sequence is shifted one step for the next sample.

Where this departs from Nav2, and why:

- ``model_dt`` = the control period 0.1 s (Nav2 default 0.05 s): Nav2 refuses a controller period
  longer than ``model_dt`` (``setOffset``) and shifts the sequence by one step per cycle only when
  they are equal; this robot is controlled at 10 Hz. ``time_steps`` is tuned (28 configured: Nav2's
  2.8 s horizon; Nav2's 56 steps would be 5.6 s here).
- The speed and acceleration limits (``vx_max``, ``wz_max``, ``ax_max``, ``ax_min``, ``az_max``)
  default to the robot's (:class:`~robust_tracker.sim.robot.RobotLimits`), not Nav2's generic
  0.5 m/s, 1.9 rad/s, 3 m/s^2, 3.5 rad/s^2. ``vx_min`` keeps Nav2's -0.35 m/s.
- The command is the first element of the sequence, acting over the sample that starts now; Nav2
  pins element 0 to the measured speed and sends element 1 (its latency bookkeeping). The
  Savitzky-Golay filter is applied as a plain convolution of the averaged sequence (Nav2 filters in
  place, each point seeing its already smoothed predecessors).
- No costmap: the obstacle critics (CostCritic, ObstaclesCritic) and the path-occupancy checks of
  PathAlignCritic / PathFollowCritic are left out; the critics' "close to the goal" tests use the
  remaining path length (``local_path_length`` in Nav2), so that closed paths (circle,
  figure-eight), which end where they start, are not taken as finished at the start.
- PathAngleCritic implements ``mode`` 0 (forward preference) only: reversing is not wanted here.
- Added, for timed trajectories: **TrackingCritic**, (cost_weight * mean_k |p_k - r(t + (k+1)
  model_dt)|)^cost_power, the distance of each rollout point to the reference at that point's own
  time - what a user tracking a timed trajectory with Nav2's MPPI would add as a critic plugin.
  Untimed paths use Nav2's critics only.

Goal (as Kanayama's baseline, plus Nav2's yaw check): once the reference has ended (timed) or the
robot's projection is within ``goal_tolerance`` of the path's end (untimed), and the robot is
within ``goal_tolerance`` of the final point, within ``yaw_goal_tolerance`` of its heading (Nav2's
SimpleGoalChecker) and its measured linear speed is below ``goal_speed``, MPPI hands over to a zero
command (stateful; the sampled rotations would otherwise keep W jittering above ``goal_speed``
for ever); ``goal_reached`` is set once both measured speeds are below ``goal_speed`` (Nav2's
StoppedGoalChecker). ``goal_timeout`` after the end without that: ``stopped``, zero command,
``goal_reached`` False.

``open_loop`` (Nav2's parameter, default false): the rollouts start from the last command instead
of the speed measured from the poses. Behind this plant's 0.46 s velocity lag the measured speed
trails the command, and the acceleration limit then throttles each command to that trailing speed
plus one step; the tuning (docs/baseline_tuning.md) picked true.
"""
import dataclasses
import math
from typing import Optional

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require_section
from ..reference.angles import wrap_angle
from ..sim.robot import load_robot_limits
from .baselines import (BASELINES_YAML, PathProgress, SpeedEstimate, check_trajectory,
                        load_baseline_config)
from .interface import TrackingController, TrackingInputError, check_pose, check_time, clamp


# Savitzky-Golay quadratic, 9-point coefficients (Nav2 utils::savitskyGolayFilter)
_SGF = np.array([-21.0, 14.0, 39.0, 54.0, 59.0, 54.0, 39.0, 14.0, -21.0]) / 231.0

# critic name -> {setting: (kind, Nav2 Jazzy default)}; TrackingCritic is ours (timed trajectories)
CRITICS = {
    'ConstraintCritic': {'enabled': (bool, True), 'cost_weight': (float, 4.0), 'cost_power': (int, 1)},
    'GoalCritic': {'enabled': (bool, True), 'cost_weight': (float, 5.0), 'cost_power': (int, 1),
                   'threshold_to_consider': (float, 1.4)},
    'GoalAngleCritic': {'enabled': (bool, True), 'cost_weight': (float, 3.0), 'cost_power': (int, 1),
                        'threshold_to_consider': (float, 0.5)},
    'PathAlignCritic': {'enabled': (bool, True), 'cost_weight': (float, 10.0), 'cost_power': (int, 1),
                        'threshold_to_consider': (float, 0.5), 'offset_from_furthest': (int, 20),
                        'trajectory_point_step': (int, 4), 'use_path_orientations': (bool, False)},
    'PathFollowCritic': {'enabled': (bool, True), 'cost_weight': (float, 5.0), 'cost_power': (int, 1),
                         'threshold_to_consider': (float, 1.4), 'offset_from_furthest': (int, 6)},
    'PathAngleCritic': {'enabled': (bool, True), 'cost_weight': (float, 2.2), 'cost_power': (int, 1),
                        'threshold_to_consider': (float, 0.5), 'offset_from_furthest': (int, 4),
                        'max_angle_to_furthest': (float, 0.785398), 'mode': (int, 0)},
    'PreferForwardCritic': {'enabled': (bool, True), 'cost_weight': (float, 5.0), 'cost_power': (int, 1),
                            'threshold_to_consider': (float, 0.5)},
    'TrackingCritic': {'enabled': (bool, True), 'cost_weight': (float, 10.0), 'cost_power': (int, 1)},
}

_INTS = ('batch_size', 'time_steps', 'iteration_count', 'seed')
_FLAGS = ('regenerate_noises', 'open_loop')
_OPTIONAL = ('vx_max', 'wz_max', 'ax_max', 'ax_min', 'az_max')   # None: the robot's limit
_SIGNED = ('vx_min', 'ax_min')


@dataclasses.dataclass(frozen=True)
class MppiParams:
    """Parameters of :class:`MppiController`, named and meant as in Nav2's MPPI (SI units).

    ``critics`` maps a critic name of :data:`CRITICS` to its settings (cost_weight, cost_power,
    threshold_to_consider [m], offset_from_furthest [path points], ...)."""

    batch_size: int                 # rollouts per iteration
    time_steps: int                 # steps per rollout
    model_dt: float                 # s, rollout step = control period
    iteration_count: int
    temperature: float
    gamma: float
    vx_std: float                   # m/s
    wz_std: float                   # rad/s
    vx_min: float                   # m/s (negative: reversing allowed)
    regenerate_noises: bool
    open_loop: bool                 # initial rollout speed = last command (else measured speed)
    seed: int
    prune_distance: float           # m, local plan length ahead of the robot's projection
    path_resolution: float          # m, spacing of the local plan's points
    max_robot_pose_search_dist: float  # m, progress search window along the path
    yaw_goal_tolerance: float       # rad
    goal_timeout: float             # s
    goal_tolerance: float           # m
    goal_speed: float               # m/s and rad/s
    critics: dict
    vx_max: Optional[float] = None  # m/s, None = robot max_linear_velocity
    wz_max: Optional[float] = None  # rad/s, None = robot max_angular_velocity
    ax_max: Optional[float] = None  # m/s^2, None = robot max_linear_acceleration
    ax_min: Optional[float] = None  # m/s^2 (<= 0), None = -robot max_linear_acceleration
    az_max: Optional[float] = None  # rad/s^2, None = robot max_angular_acceleration

    def validate(self):
        """Raise :class:`ConfigError` unless every value is of the right kind and in range."""
        name = 'MppiParams'
        for field in dataclasses.fields(self):
            key, value = field.name, getattr(self, field.name)
            if key == 'critics':
                continue
            if key in _OPTIONAL and value is None:
                continue
            if key in _FLAGS:
                if not isinstance(value, bool):
                    raise ConfigError('%s.%s must be true or false, got %r' % (name, key, value))
                continue
            if key in _INTS:
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ConfigError('%s.%s must be an integer, got %r' % (name, key, value))
                if value < (0 if key == 'seed' else 1):
                    raise ConfigError('%s.%s must be >= %d, got %r'
                                      % (name, key, 0 if key == 'seed' else 1, value))
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError('%s.%s must be a finite number, got %r' % (name, key, value))
            if key == 'ax_min':
                if value > 0:
                    raise ConfigError('%s.ax_min must be <= 0, got %r' % (name, value))
            elif key == 'vx_min':
                pass
            elif not value > 0:
                raise ConfigError('%s.%s must be > 0, got %r' % (name, key, value))
        if self.vx_max is not None and self.vx_min >= self.vx_max:
            raise ConfigError('%s: vx_min %r must be < vx_max %r' % (name, self.vx_min, self.vx_max))
        if not isinstance(self.critics, dict):
            raise ConfigError('%s.critics must be a mapping' % name)
        unknown = set(self.critics) - set(CRITICS)
        if unknown:
            raise ConfigError('%s.critics: unknown critic(s) %s (known: %s)'
                              % (name, sorted(unknown), ', '.join(CRITICS)))
        for critic, spec in CRITICS.items():
            settings = self.critics.get(critic, {})
            if not isinstance(settings, dict):
                raise ConfigError('%s.critics.%s must be a mapping' % (name, critic))
            extra = set(settings) - set(spec)
            if extra:
                raise ConfigError('%s.critics.%s: unknown setting(s) %s' % (name, critic, sorted(extra)))
            for key, (kind, _) in spec.items():
                if key not in settings:
                    raise ConfigError('%s.critics.%s.%s is missing' % (name, critic, key))
                value = settings[key]
                label = '%s.critics.%s.%s' % (name, critic, key)
                if kind is bool:
                    if not isinstance(value, bool):
                        raise ConfigError('%s must be true or false, got %r' % (label, value))
                elif kind is int:
                    if isinstance(value, bool) or not isinstance(value, int) or value < (0 if key == 'mode' else 1):
                        raise ConfigError('%s must be a positive integer, got %r' % (label, value))
                elif isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(value) or value < 0:
                    raise ConfigError('%s must be a finite number >= 0, got %r' % (label, value))
            if critic == 'PathAngleCritic' and settings['mode'] != 0:
                raise ConfigError('%s.critics.PathAngleCritic.mode: only 0 (forward preference) '
                                  'is implemented, got %r' % (name, settings['mode']))
        return self


def default_critics():
    """Every critic of :data:`CRITICS` with Nav2's default settings (a fresh dict)."""
    return {critic: {key: default for key, (_, default) in spec.items()}
            for critic, spec in CRITICS.items()}


def load_mppi_params(path=None):
    """Read ``baselines.mppi`` (and the shared goal settings) of ``config/baselines.yaml`` into an
    :class:`MppiParams`; a critic setting not given there keeps Nav2's default."""
    path = path or config_path(BASELINES_YAML)
    section = require_section(load_yaml(path), 'baselines', path)
    mppi = section.get('mppi')
    if not isinstance(mppi, dict):
        raise ConfigError('%s: missing section baselines.mppi:' % path)
    values = dict(mppi)
    critics = default_critics()
    given = values.pop('critics', {}) or {}
    if not isinstance(given, dict):
        raise ConfigError('%s: baselines.mppi.critics must be a mapping' % path)
    for critic, settings in given.items():
        if critic not in critics:
            raise ConfigError('%s: baselines.mppi.critics: unknown critic %r (known: %s)'
                              % (path, critic, ', '.join(CRITICS)))
        if not isinstance(settings, dict):
            raise ConfigError('%s: baselines.mppi.critics.%s must be a mapping' % (path, critic))
        critics[critic].update(settings)
    for key in ('goal_tolerance', 'goal_speed'):
        if key not in section:
            raise ConfigError('%s: missing key baselines.%s' % (path, key))
        values[key] = section[key]
    fields = {f.name for f in dataclasses.fields(MppiParams)} - {'critics'}
    unknown = set(values) - fields
    if unknown:
        raise ConfigError('%s: baselines.mppi: unknown parameter(s) %s' % (path, sorted(unknown)))
    missing = {f.name for f in dataclasses.fields(MppiParams)
               if f.default is dataclasses.MISSING and f.name != 'critics'} - set(values)
    if missing:
        raise ConfigError('%s: baselines.mppi: missing parameter(s) %s' % (path, sorted(missing)))
    try:
        return MppiParams(critics=critics, **values).validate()
    except ConfigError as error:
        raise ConfigError('%s: %s' % (path, error)) from None


def apply_overrides(params, overrides):
    """``params`` with ``overrides`` applied: plain keys are fields of :class:`MppiParams`,
    ``'Critic.setting'`` keys set one critic setting (the tuning search uses both)."""
    if not overrides:
        return params.validate()
    fields = {f.name for f in dataclasses.fields(MppiParams)} - {'critics'}
    plain, critics = {}, {name: dict(settings) for name, settings in params.critics.items()}
    for key, value in overrides.items():
        if '.' in key:
            critic, setting = key.split('.', 1)
            if critic not in CRITICS or setting not in CRITICS[critic]:
                raise ConfigError('MppiParams: unknown critic setting %r' % key)
            critics.setdefault(critic, {})[setting] = value
        elif key in fields:
            plain[key] = value
        else:
            raise ConfigError('MppiParams: unknown parameter %r' % key)
    return dataclasses.replace(params, critics=critics, **plain).validate()


# ----------------------------------------------------------------------------------------------
# Rollouts, critics, update: plain functions of arrays, so the tests can drive them directly
# ----------------------------------------------------------------------------------------------

@dataclasses.dataclass
class Rollouts:
    """A batch of rollouts: (B, T) arrays of the bounded controls (= velocities) and the poses
    reached at the end of each step."""

    vx: np.ndarray    # m/s
    wz: np.ndarray    # rad/s
    x: np.ndarray     # m
    y: np.ndarray     # m
    yaw: np.ndarray   # rad (not wrapped)


def bound_velocities(controls, start, low, high, max_down, max_up):
    """Nav2 ``DiffDriveMotionModel::predict`` for one channel: ``controls`` (B, T) clamped to
    [low, high], then each step's velocity limited to [v_prev + max_down, v_prev + max_up]
    (max_down <= 0 <= max_up: the acceleration limits times ``model_dt``), v_prev of the first
    step = ``start`` (the measured speed). Returns the bounded (B, T) velocities."""
    bounded = np.clip(controls, low, high)
    last = np.full(bounded.shape[0], float(start))
    for k in range(bounded.shape[1]):
        column = np.minimum(np.maximum(bounded[:, k], last + max_down), last + max_up)
        bounded[:, k] = column
        last = column
    return bounded


def integrate(vx, wz, pose, dt):
    """Nav2 ``integrateStateVelocities`` (unicycle, eq. (1), explicit Euler): yaw_k = theta +
    dt sum_{j<=k} wz_j; x_k = x + dt sum_{j<=k} vx_j cos(yaw_{j-1}) (yaw_{-1} = theta), y alike.
    Returns (x, y, yaw), each (B, T)."""
    x0, y0, theta = pose
    yaw = theta + np.cumsum(wz * dt, axis=1)
    heading = np.empty_like(yaw)
    heading[:, 0] = theta
    heading[:, 1:] = yaw[:, :-1]
    step = vx * dt
    return (x0 + np.cumsum(step * np.cos(heading), axis=1),
            y0 + np.cumsum(step * np.sin(heading), axis=1), yaw)


def _wrap(angles):
    return (angles + np.pi) % (2.0 * np.pi) - np.pi


def _scored(cost, settings):
    """Nav2's critic output (cost * weight)^power."""
    value = cost * settings['cost_weight']
    power = settings['cost_power']
    return value if power == 1 else value ** power


def furthest_reached_point(rollouts, path_x, path_y):
    """Nav2 ``findPathFurthestReachedPoint``: the largest, over the batch, of the index of the
    path point nearest to each rollout's last point."""
    dx = path_x[None, :] - rollouts.x[:, -1:]
    dy = path_y[None, :] - rollouts.y[:, -1:]
    return int(np.max(np.argmin(dx * dx + dy * dy, axis=1)))


def closest_path_points(path_distances, distances):
    """Nav2 ``findClosestPathPt`` for many arc lengths at once: the index of the entry of the
    increasing ``path_distances`` nearest to each of ``distances`` (ties: the later one; beyond
    the end: the last)."""
    size = path_distances.size
    index = np.searchsorted(path_distances, distances, side='right')
    inside = index < size
    safe = np.minimum(index, size - 1)
    previous = path_distances[np.maximum(safe - 1, 0)]
    use_previous = inside & (safe > 0) & (distances - previous < path_distances[safe] - distances)
    return np.where(inside, np.where(use_previous, safe - 1, safe), size - 1)


def critic_costs(rollouts, critics, pose, path_x, path_y, goal, remaining, dt, vx_min, vx_max,
                 reference=None):
    """The summed cost (B,) of Nav2's critics on ``rollouts``, and a dict name -> (B,) of each.

    ``path_x``/``path_y``: the local plan (starts at the robot's projection), ``goal`` = (x, y,
    theta) the final pose, ``remaining`` [m] the path length left (Nav2's ``local_path_length``),
    ``reference`` (T, 2) the time-indexed reference at each rollout step's own time, or None for
    an untimed path. Each critic adds (weight * c)^power with c:

    - ConstraintCritic: dt sum_k (max(vx - vx_max, 0) + max(vx_min - vx, 0));
    - GoalCritic (remaining < threshold): mean_k |p_k - goal|;
    - GoalAngleCritic (remaining < threshold): mean_k |wrap(yaw_k - theta_goal)|;
    - PathAlignCritic (remaining >= threshold, furthest reached point f >= offset_from_furthest):
      mean over every ``trajectory_point_step``-th point of the distance to the plan point (of
      the first f) whose arc length is nearest to the rollout's own travelled distance;
    - PathFollowCritic (remaining >= threshold): |p_T - plan[min(f + offset, n - 1)]|;
    - PathAngleCritic (remaining >= threshold, and the robot's bearing to that plan point beyond
      ``max_angle_to_furthest``): mean_k |wrap(yaw_k - bearing of the point from p_k)|;
    - PreferForwardCritic (remaining >= threshold): dt sum_k max(-vx_k, 0);
    - TrackingCritic (timed only): mean_k |p_k - r_k|.
    """
    batch = rollouts.x.shape[0]
    total = np.zeros(batch)
    parts = {}
    furthest = None

    def enabled(name):
        return critics[name]['enabled']

    def add(name, cost):
        scored = _scored(cost, critics[name])
        parts[name] = scored
        total[:] += scored

    if enabled('ConstraintCritic'):
        vx = rollouts.vx
        out = np.maximum(vx - vx_max, 0.0) + np.maximum(vx_min - vx, 0.0)
        add('ConstraintCritic', out.sum(axis=1) * dt)
    c = critics['GoalCritic']
    if enabled('GoalCritic') and remaining < c['threshold_to_consider']:
        add('GoalCritic', np.hypot(rollouts.x - goal[0], rollouts.y - goal[1]).mean(axis=1))
    c = critics['GoalAngleCritic']
    if enabled('GoalAngleCritic') and remaining < c['threshold_to_consider']:
        add('GoalAngleCritic', np.abs(_wrap(rollouts.yaw - goal[2])).mean(axis=1))
    n = path_x.size
    c = critics['PathAlignCritic']
    if enabled('PathAlignCritic') and remaining >= c['threshold_to_consider'] and n >= 2:
        furthest = furthest_reached_point(rollouts, path_x, path_y)
        if furthest >= c['offset_from_furthest']:
            count = furthest  # Nav2: the plan up to the furthest reached point
            px, py = path_x[:count], path_y[:count]
            path_distances = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))))
            step = c['trajectory_point_step']
            tx, ty = rollouts.x[:, ::step], rollouts.y[:, ::step]
            travelled = np.cumsum(np.hypot(np.diff(tx, axis=1), np.diff(ty, axis=1)), axis=1)
            index = closest_path_points(path_distances, travelled)
            distance = np.hypot(px[index] - tx[:, 1:], py[index] - ty[:, 1:])
            if c['use_path_orientations']:
                headings = np.arctan2(np.diff(py), np.diff(px))
                headings = np.concatenate((headings, headings[-1:])) if headings.size else np.zeros(1)
                dyaw = _wrap(rollouts.yaw[:, ::step][:, 1:] - headings[index])
                distance = np.sqrt(distance ** 2 + dyaw ** 2)
            cost = distance.mean(axis=1) if distance.shape[1] else np.zeros(batch)
            add('PathAlignCritic', cost)
    c = critics['PathFollowCritic']
    if enabled('PathFollowCritic') and remaining >= c['threshold_to_consider'] and n >= 2:
        if furthest is None:
            furthest = furthest_reached_point(rollouts, path_x, path_y)
        i = min(furthest + c['offset_from_furthest'], n - 1)
        add('PathFollowCritic', np.hypot(rollouts.x[:, -1] - path_x[i], rollouts.y[:, -1] - path_y[i]))
    c = critics['PathAngleCritic']
    if enabled('PathAngleCritic') and remaining >= c['threshold_to_consider'] and n >= 2:
        if furthest is None:
            furthest = furthest_reached_point(rollouts, path_x, path_y)
        i = min(furthest + c['offset_from_furthest'], n - 1)
        gx, gy = path_x[i], path_y[i]
        bearing = abs(wrap_angle(math.atan2(gy - pose[1], gx - pose[0]) - pose[2]))
        if bearing >= c['max_angle_to_furthest']:
            towards = np.arctan2(gy - rollouts.y, gx - rollouts.x)
            add('PathAngleCritic', np.abs(_wrap(rollouts.yaw - towards)).mean(axis=1))
        else:
            parts['PathAngleCritic'] = np.zeros(batch)
    c = critics['PreferForwardCritic']
    if enabled('PreferForwardCritic') and remaining >= c['threshold_to_consider']:
        add('PreferForwardCritic', np.maximum(-rollouts.vx, 0.0).sum(axis=1) * dt)
    if reference is not None and enabled('TrackingCritic'):
        add('TrackingCritic', np.hypot(rollouts.x - reference[None, :, 0],
                                       rollouts.y - reference[None, :, 1]).mean(axis=1))
    return total, parts


def softmax_update(costs, sampled_vx, sampled_wz, vx, wz, temperature, gamma, vx_std, wz_std):
    """Nav2 ``updateControlSequence``: add the control cost gamma / std^2 * sum_k u_k (c_k - u_k)
    of each channel to ``costs`` (B,), weight the samples by w = exp(-(c - min c) / temperature)
    / sum, and return (new vx (T,), new wz (T,), w (B,))."""
    costs = costs + (gamma / (vx_std * vx_std)) * ((sampled_vx - vx[None, :]) * vx[None, :]).sum(axis=1)
    if wz_std > 0.0:
        costs = costs + (gamma / (wz_std * wz_std)) * ((sampled_wz - wz[None, :]) * wz[None, :]).sum(axis=1)
    weights = np.exp(-(costs - costs.min()) / temperature)
    weights /= weights.sum()
    return weights @ sampled_vx, weights @ sampled_wz, weights


def savitzky_golay(sequence, history):
    """Nav2's 9-point quadratic Savitzky-Golay smoothing of a control sequence (T,), with the 4
    last sent commands ``history`` before it and the last element repeated after it; sequences
    shorter than 21 elements are returned unchanged (Nav2 skips them)."""
    if sequence.size < 21:  # Nav2: fewer than 20 sequences
        return sequence
    extended = np.concatenate((history, sequence, np.repeat(sequence[-1], 4)))
    return np.convolve(extended, _SGF, mode='valid')


def constrain_sequence(sequence, start, low, high, max_down, max_up):
    """Nav2 ``applyControlSequenceConstraints`` for one channel (T,): clamped to [low, high] and
    rate-limited by the acceleration limits from ``start`` (the measured speed)."""
    return bound_velocities(sequence[None, :], start, low, high, max_down, max_up)[0]


# ----------------------------------------------------------------------------------------------
# The controller
# ----------------------------------------------------------------------------------------------

class MppiController(TrackingController):
    """Nav2 MPPI (Jazzy) on the robot's limits, in vectorised numpy; see the module docstring for
    the algorithm, its sources and where it departs from Nav2. Deterministic for a given ``seed``
    (the noise generator is re-seeded by every :meth:`reset`)."""

    name = 'mppi'

    def __init__(self, limits=None, sample_time=None, params=None, **overrides):
        if sample_time is None:
            sample_time = load_baseline_config()['sample_time']
        super().__init__(limits if limits is not None else load_robot_limits(), sample_time)
        base = params if params is not None else load_mppi_params()
        self.params = apply_overrides(base, overrides)
        p = self.params
        if abs(p.model_dt - self.sample_time) > 1e-9:
            raise ConfigError('MppiParams.model_dt %r must equal the control period %r s (Nav2 '
                              'shifts the sequence one step per cycle only then)'
                              % (p.model_dt, self.sample_time))
        lim = self.limits
        self.vx_max = p.vx_max if p.vx_max is not None else lim.max_linear_velocity
        self.wz_max = p.wz_max if p.wz_max is not None else lim.max_angular_velocity
        self.ax_max = p.ax_max if p.ax_max is not None else lim.max_linear_acceleration
        self.ax_min = p.ax_min if p.ax_min is not None else -lim.max_linear_acceleration
        self.az_max = p.az_max if p.az_max is not None else lim.max_angular_acceleration
        self.vx_min = max(p.vx_min, -lim.max_linear_velocity)
        self.vx_max = min(self.vx_max, lim.max_linear_velocity)
        self.wz_max = min(self.wz_max, lim.max_angular_velocity)
        if self.vx_min >= self.vx_max:
            raise ConfigError('MppiParams: vx_min %r must be < vx_max %r' % (self.vx_min, self.vx_max))
        self.stopped = False
        self.rollouts = None      # last batch (Rollouts)
        self.weights = None       # last softmax weights (B,)
        self.critic_parts = None  # last per-critic costs
        self.control_vx = np.zeros(p.time_steps)
        self.control_wz = np.zeros(p.time_steps)

    def reset(self, trajectory, pose, time=0.0):
        """Start tracking ``trajectory`` from ``pose``; its first time t[0] is aligned with
        ``time`` [s]. Zeroes the control sequence and its history and re-seeds the noise."""
        pose = check_pose(pose)
        time = check_time(time)
        self.trajectory = check_trajectory(trajectory)
        p = self.params
        self._time_origin = time - float(trajectory.t[0])
        self._end_time = float(trajectory.t[-1])
        self._final = trajectory.final_pose()
        self._length = trajectory.length
        self._progress = PathProgress(trajectory, p.max_robot_pose_search_dist, pose)
        count = max(int(math.ceil(self._length / p.path_resolution)), 1)
        self._plan_arcs = np.linspace(0.0, self._length, count + 1)
        self._plan_x, self._plan_y, _ = trajectory.sample_arc(self._plan_arcs)
        self._rng = np.random.default_rng(p.seed)
        self._draw_noise()
        self.control_vx = np.zeros(p.time_steps)
        self.control_wz = np.zeros(p.time_steps)
        self._history_vx = np.zeros(4)
        self._history_wz = np.zeros(4)
        self._offsets = (np.arange(p.time_steps) + 1.0) * p.model_dt
        self._speed = SpeedEstimate()
        self._speed.update(time, *pose)
        self._last_command = (0.0, 0.0)
        self._ended_at = None
        self._stopping = False
        self.goal_reached = False
        self.stopped = False
        self.rollouts = None
        self.weights = None
        self.critic_parts = None

    def _draw_noise(self):
        p = self.params
        shape = (p.batch_size, p.time_steps)
        self._noise_vx = self._rng.normal(0.0, p.vx_std, shape)
        self._noise_wz = self._rng.normal(0.0, p.wz_std, shape)

    def local_plan(self, arc):
        """Nav2's pruned plan: the robot's projection onto the path (arc length ``arc`` [m]) and the
        resampled path points up to ``prune_distance`` ahead of it; (x, y) arrays, >= 2 points."""
        arcs = self._plan_arcs
        first = int(np.searchsorted(arcs, arc, side='right'))
        last = int(np.searchsorted(arcs, arc + self.params.prune_distance, side='right'))
        fx, fy = self._progress.foot
        px = np.concatenate(([fx], self._plan_x[first:last]))
        py = np.concatenate(([fy], self._plan_y[first:last]))
        if px.size < 2:
            px = np.append(px, self._final[0])
            py = np.append(py, self._final[1])
        return px, py

    def optimize(self, time, pose, arc):
        """``iteration_count`` MPPI iterations from ``pose`` at ``time`` [s] with the robot's
        projection at arc length ``arc`` [m]; returns the command (V, W) = the first element of the
        optimal sequence, and shifts the sequence."""
        p = self.params
        dt = p.model_dt
        if p.open_loop:
            v0, w0 = self._last_command
        else:
            v0, w0 = self._speed.linear, self._speed.angular
        path_x, path_y = self.local_plan(arc)
        remaining = max(self._length - arc, 0.0)
        reference = None
        if self.trajectory.timed:
            rx, ry, _, _, _ = self.trajectory.sample(time - self._time_origin + self._offsets)
            reference = np.column_stack((rx, ry))
        for _ in range(p.iteration_count):
            if p.regenerate_noises:
                self._draw_noise()
            vx = bound_velocities(self.control_vx[None, :] + self._noise_vx, v0, self.vx_min,
                                  self.vx_max, self.ax_min * dt, self.ax_max * dt)
            wz = bound_velocities(self.control_wz[None, :] + self._noise_wz, w0, -self.wz_max,
                                  self.wz_max, -self.az_max * dt, self.az_max * dt)
            x, y, yaw = integrate(vx, wz, pose, dt)
            rollouts = Rollouts(vx, wz, x, y, yaw)
            costs, parts = critic_costs(rollouts, p.critics, pose, path_x, path_y, self._final,
                                        remaining, dt, self.vx_min, self.vx_max, reference)
            new_vx, new_wz, weights = softmax_update(costs, vx, wz, self.control_vx, self.control_wz,
                                                     p.temperature, p.gamma, p.vx_std, p.wz_std)
            new_vx = savitzky_golay(new_vx, self._history_vx)
            new_wz = savitzky_golay(new_wz, self._history_wz)
            self.control_vx = constrain_sequence(new_vx, v0, self.vx_min, self.vx_max,
                                                 self.ax_min * dt, self.ax_max * dt)
            self.control_wz = constrain_sequence(new_wz, w0, -self.wz_max, self.wz_max,
                                                 -self.az_max * dt, self.az_max * dt)
        self.rollouts, self.weights, self.critic_parts = rollouts, weights, parts
        v, w = float(self.control_vx[0]), float(self.control_wz[0])
        self._last_command = (v, w)
        self._history_vx = np.append(self._history_vx[1:], v)
        self._history_wz = np.append(self._history_wz[1:], w)
        self.control_vx = np.append(self.control_vx[1:], self.control_vx[-1])
        self.control_wz = np.append(self.control_wz[1:], self.control_wz[-1])
        return v, w

    def step(self, time, pose):
        """One control sample for the measured ``pose`` at ``time`` [s]; returns (V, W)."""
        x, y, theta = check_pose(pose)
        time = check_time(time)
        if self.trajectory is None:
            raise TrackingInputError('step() before reset(): no trajectory to track')
        self._speed.update(time, x, y, theta)
        if self.goal_reached or self.stopped:
            return 0.0, 0.0
        p = self.params
        arc = self._progress.update(x, y)
        if self.trajectory.timed:
            ended = time - self._time_origin >= self._end_time
        else:
            ended = self._length - arc <= p.goal_tolerance
        if ended:
            if self._ended_at is None:
                self._ended_at = time
            if math.hypot(self._final[0] - x, self._final[1] - y) <= p.goal_tolerance \
                    and abs(wrap_angle(self._final[2] - theta)) <= p.yaw_goal_tolerance \
                    and abs(self._speed.linear) <= p.goal_speed:
                self._stopping = True  # stateful: hand over to a zero command
            if self._stopping:
                if self._speed.stopped(p.goal_speed):
                    self.goal_reached = True
                return 0.0, 0.0
            if time - self._ended_at > p.goal_timeout:
                self.stopped = True
                return 0.0, 0.0
        v, w = self.optimize(time, (x, y, theta), arc)
        return (clamp(v, self.limits.max_linear_velocity),
                clamp(w, self.limits.max_angular_velocity))

