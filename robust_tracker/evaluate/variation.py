"""Plant variation for the evaluator, and the family of varied plants the robustness benchmark runs.

:class:`PlantVariation` says how the simulated plant differs from the robot file: its velocity
lag, a pure command delay, gain errors on the applied V and W, a multiplicative wheel slip, and a
start pose displaced from the trajectory's initial pose. Only the plant changes; the controller
keeps its nominal model and settings (the evaluator builds it from the unvaried robot limits).

:func:`load_robustness_config` reads ``config/robustness.yaml``; :func:`family_draws` samples its
fixed-seed Latin hypercube of joint draws and :func:`sweep_corners` lists its one-factor sweeps.
"""
import dataclasses
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, require_list, require_section

ZERO_OFFSET = (0.0, 0.0, 0.0)


class PlantVariationError(ConfigError):
    """A plant variation value is unusable (negative lag or delay, non-finite, malformed offset)."""


def _number(value, what, minimum=None, positive=False, unit=''):
    unit = ' ' + unit if unit else ''
    if isinstance(value, bool):
        raise PlantVariationError('%s must be a number, got %r' % (what, value))
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PlantVariationError('%s must be a number, got %r' % (what, value)) from None
    if not math.isfinite(value):
        raise PlantVariationError('%s must be finite, got %r' % (what, value))
    if positive and not value > 0.0:
        raise PlantVariationError('%s must be > 0%s, got %r' % (what, unit, value))
    if minimum is not None and value < minimum:
        raise PlantVariationError('%s must be >= %g%s, got %r' % (what, minimum, unit, value))
    return value


def parse_start_offset(text):
    """``'DX,DY,DTHETA'`` -> (DX [m], DY [m], DTHETA [rad]), three finite numbers, or
    :class:`PlantVariationError`."""
    parts = str(text).split(',')
    if len(parts) != 3:
        raise PlantVariationError('start offset must be DX,DY,DTHETA (three numbers: m, m, rad), '
                                  'got %r' % (text,))
    return tuple(_number(part.strip(), 'start offset %s' % name)
                 for part, name in zip(parts, ('DX', 'DY', 'DTHETA')))


def offset_pose(pose, offset):
    """``pose`` (x, y, theta) displaced by ``offset`` = (dx forward, dy left) [m] in the pose's own
    frame and turned by dtheta [rad]: (x + dx cos th - dy sin th, y + dx sin th + dy cos th,
    th + dtheta)."""
    x, y, theta = (float(value) for value in pose)
    dx, dy, dtheta = offset
    cos, sin = math.cos(theta), math.sin(theta)
    return x + dx * cos - dy * sin, y + dx * sin + dy * cos, theta + dtheta


@dataclass(frozen=True)
class PlantVariation:
    """How the simulated plant differs from the robot file (defaults: not at all).

    - ``lag`` [s]: velocity-lag time constant of V and W (``None``: the robot file's
      ``velocity_time_constant``);
    - ``delay`` [s]: pure transport delay, a command issued at t acts from t + delay on
      (``None``: the robot file's ``command_delay``);
    - ``v_scale``, ``w_scale``: applied V, W = scale x command (the plant's speed and
      acceleration limits scale with them);
    - ``slip``: std of the multiplicative Gaussian slip on each command's applied V and W;
    - ``start_offset``: (dx forward [m], dy left [m], dtheta [rad]) of the start from the
      trajectory's initial pose, in that pose's frame.
    """

    lag: Optional[float] = None
    delay: Optional[float] = None
    v_scale: float = 1.0
    w_scale: float = 1.0
    slip: float = 0.0
    start_offset: Tuple[float, float, float] = ZERO_OFFSET

    def __post_init__(self):
        if self.lag is not None:
            object.__setattr__(self, 'lag', _number(self.lag, 'lag', minimum=0.0, unit='s'))
        if self.delay is not None:
            object.__setattr__(self, 'delay', _number(self.delay, 'delay', minimum=0.0, unit='s'))
        object.__setattr__(self, 'v_scale', _number(self.v_scale, 'v-scale', positive=True))
        object.__setattr__(self, 'w_scale', _number(self.w_scale, 'w-scale', positive=True))
        object.__setattr__(self, 'slip', _number(self.slip, 'slip', minimum=0.0))
        offset = self.start_offset
        if isinstance(offset, str):
            offset = parse_start_offset(offset)
        try:
            count = len(offset)
        except TypeError:
            count = -1
        if count != 3:
            raise PlantVariationError('start offset must be (dx, dy, dtheta), got %r' % (offset,))
        object.__setattr__(self, 'start_offset', tuple(
            _number(value, 'start offset %s' % name) for value, name in zip(offset, ('DX', 'DY', 'DTHETA'))))

    @property
    def noise_free(self):
        """True when the variation adds no randomness (no slip)."""
        return self.slip == 0.0

    def plant_limits(self, limits):
        """The robot limits of the varied plant: ``limits`` with this lag and delay."""
        changes = {}
        if self.lag is not None:
            changes['velocity_time_constant'] = self.lag
        if self.delay is not None:
            changes['command_delay'] = self.delay
        return dataclasses.replace(limits, **changes) if changes else limits

    def start_pose(self, pose):
        """Where the varied robot starts: ``pose`` displaced by :attr:`start_offset`
        (:func:`offset_pose`; ``pose`` itself when there is no offset)."""
        if self.start_offset == ZERO_OFFSET:
            return pose
        return offset_pose(pose, self.start_offset)

    def simulator_options(self):
        """Keyword arguments of :class:`robust_tracker.sim.simulator.PioneerSimulator`."""
        return dict(v_scale=self.v_scale, w_scale=self.w_scale, slip=self.slip)

    def as_dict(self, limits):
        """The variation with lag and delay resolved against ``limits`` (JSON-ready)."""
        plant = self.plant_limits(limits)
        return {'lag_s': float(plant.velocity_time_constant), 'delay_s': float(plant.command_delay),
                'v_scale': self.v_scale, 'w_scale': self.w_scale, 'slip': self.slip,
                'start_offset': list(self.start_offset)}


NOMINAL = PlantVariation()


# ---------------------------------------------------------------------------------------------
# The benchmark's family of plants (config/robustness.yaml)
# ---------------------------------------------------------------------------------------------
FAMILY_AXES = ('lag_s', 'delay_s', 'v_scale', 'w_scale', 'slip', 'start_offset_m',
               'start_turn_rad')
SWEEP_FACTORS = ('lag_s', 'delay_s', 'v_scale', 'w_scale', 'slip', 'odometry_noise',
                 'start_offset')


@dataclass(frozen=True)
class Draw:
    """One plant of the benchmark: its variation, whether the odometry is noisy, and its seed."""

    label: str
    variation: PlantVariation
    noise: bool
    seed: int

    @property
    def noise_free(self):
        """No slip and no odometry noise."""
        return self.variation.noise_free and not self.noise


@dataclass(frozen=True)
class RobustnessConfig:
    """``config/robustness.yaml`` (``quick``: its ``quick:`` draw count and sweeps)."""

    seed: int
    draws: int
    noise_free_every: int
    ranges: dict        # axis of FAMILY_AXES -> (low, high)
    sweeps: dict        # factor of SWEEP_FACTORS -> list of values
    goal_near_m: float  # m (the divergence thresholds: metrics.default_divergence)


def _sweeps(section, path, where):
    sweeps = {}
    for factor, values in section.items():
        if factor not in SWEEP_FACTORS:
            raise ConfigError('%s: %s.%s is not a sweep factor (choose from %s)'
                              % (path, where, factor, ', '.join(SWEEP_FACTORS)))
        if factor == 'odometry_noise':
            if not isinstance(values, list) or not all(isinstance(v, bool) for v in values):
                raise ConfigError('%s: %s.odometry_noise must be a list of true/false' % (path, where))
            sweeps[factor] = list(values)
        elif factor == 'start_offset':
            if not isinstance(values, list):
                raise ConfigError('%s: %s.start_offset must be a list of [dx, dy, dtheta]' % (path, where))
            try:
                sweeps[factor] = [PlantVariation(start_offset=v).start_offset for v in values]
            except PlantVariationError as error:
                raise ConfigError('%s: %s.start_offset: %s' % (path, where, error)) from None
        else:
            sweeps[factor] = require_list(section, factor, path)
            try:
                for value in sweeps[factor]:
                    _variation(factor, value)
            except PlantVariationError as error:
                raise ConfigError('%s: %s.%s: %s' % (path, where, factor, error)) from None
    return sweeps


def load_robustness_config(path=None, quick=False):
    """Read ``config/robustness.yaml`` (or ``path``) into a :class:`RobustnessConfig`."""
    path = path or config_path('robustness.yaml')
    data = load_yaml(path)
    family = require_section(data, 'family', path)
    ranges = {}
    for axis in FAMILY_AXES:
        low, high = require_list(family, axis, path, length=2)
        if low > high:
            raise ConfigError('%s: family.%s must be [low, high], got [%r, %r]' % (path, axis, low, high))
        ranges[axis] = (low, high)
    for axis in ('lag_s', 'delay_s', 'slip', 'start_offset_m'):
        if ranges[axis][0] < 0.0:
            raise ConfigError('%s: family.%s must be >= 0' % (path, axis))
    for axis in ('v_scale', 'w_scale'):
        if ranges[axis][0] <= 0.0:
            raise ConfigError('%s: family.%s must be > 0' % (path, axis))
    if quick:
        section = require_section(data, 'quick', path)
        draws = require(section, 'draws', path, kind=int, minimum=1)
        sweeps = _sweeps(require_section(section, 'sweeps', path), path, 'quick.sweeps')
    else:
        draws = require(family, 'draws', path, kind=int, minimum=1)
        sweeps = _sweeps(require_section(data, 'sweeps', path), path, 'sweeps')
    return RobustnessConfig(
        seed=require(data, 'seed', path, kind=int, minimum=0), draws=draws,
        noise_free_every=require(family, 'noise_free_every', path, kind=int, minimum=0),
        ranges=ranges, sweeps=sweeps, goal_near_m=require(data, 'goal.near_m', path, positive=True))


def latin_hypercube(count, dimensions, seed):
    """``count`` points of a Latin hypercube in [0, 1)^dimensions: along every axis each of the
    ``count`` equal strata holds exactly one point (uniform inside it), the strata paired at random
    across axes. Reproducible for a given ``seed``."""
    rng = np.random.default_rng(seed)
    points = np.empty((count, dimensions))
    for axis in range(dimensions):
        points[:, axis] = (rng.permutation(count) + rng.random(count)) / count
    return points


def family_draws(config, count=None):
    """The benchmark's joint draws: a :func:`latin_hypercube` of ``count`` (default
    ``config.draws``) points scaled to ``config.ranges``. The start offset is drawn as a distance
    and a direction (uniform on the circle); every ``noise_free_every``-th draw (odd index for
    2; none for 0) has neither slip nor odometry noise, the others the drawn slip and the
    odometry noise.
    Draw ``i`` is seeded ``config.seed + i + 1``."""
    count = config.draws if count is None else int(count)
    axes = FAMILY_AXES + ('start_direction',)
    unit = latin_hypercube(count, len(axes), config.seed)
    draws = []
    for i, row in enumerate(unit):
        value = {}
        for axis, u in zip(FAMILY_AXES, row):
            low, high = config.ranges[axis]
            value[axis] = low + (high - low) * float(u)
        direction = 2.0 * math.pi * float(row[-1]) - math.pi
        every = config.noise_free_every
        noisy = every == 0 or (i + 1) % every != 0
        radius = value['start_offset_m']
        variation = PlantVariation(
            lag=value['lag_s'], delay=value['delay_s'], v_scale=value['v_scale'],
            w_scale=value['w_scale'], slip=value['slip'] if noisy else 0.0,
            start_offset=(radius * math.cos(direction), radius * math.sin(direction),
                          value['start_turn_rad']))
        draws.append(Draw('draw %d' % i, variation, noisy, config.seed + i + 1))
    return draws


def _variation(factor, value):
    if factor == 'lag_s':
        return PlantVariation(lag=value)
    if factor == 'delay_s':
        return PlantVariation(delay=value)
    if factor in ('v_scale', 'w_scale', 'slip'):
        return PlantVariation(**{factor: value})
    if factor == 'start_offset':
        return PlantVariation(start_offset=value)
    return NOMINAL  # odometry_noise: the plant itself is nominal


def sweep_corners(config):
    """The one-factor sweeps: ``(factor, value, Draw)`` for every value of every factor of
    ``config.sweeps``, each alone with the rest nominal, preceded by the nominal plant itself
    (factor ``'nominal'``). Noisy corners (slip, odometry noise) are seeded ``config.seed``."""
    corners = [('nominal', None, Draw('nominal', NOMINAL, False, config.seed))]
    for factor in SWEEP_FACTORS:
        for value in config.sweeps.get(factor, ()):
            if factor == 'odometry_noise':
                label = 'odometry noise' if value else 'no odometry noise'
                draw = Draw(label, NOMINAL, bool(value), config.seed)
            else:
                label = '%s %s' % (factor, ','.join('%g' % v for v in value)
                                   if factor == 'start_offset' else '%g' % value)
                draw = Draw(label, _variation(factor, value), False, config.seed)
            corners.append((factor, value, draw))
    return corners
