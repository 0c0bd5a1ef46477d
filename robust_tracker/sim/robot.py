"""Physical limits of the robot, read from ``config/pioneer2dx.yaml`` (or another robot YAML).

:class:`RobotLimits` holds the kinematic limits every module codes against; :class:`OdometryNoise`
holds the simulator's wheel-odometry error model (section ``odometry_noise:`` of the same file).
"""
from dataclasses import dataclass

from ..config import ConfigError, config_path, load_yaml, require, require_section


@dataclass(frozen=True)
class RobotLimits:
    """Kinematic limits of a differential-drive base (SI units: m, s, rad)."""

    name: str
    max_linear_velocity: float       # m/s
    max_angular_velocity: float      # rad/s
    max_linear_acceleration: float   # m/s^2
    max_angular_acceleration: float  # rad/s^2
    velocity_time_constant: float    # s
    command_timeout: float           # s
    wheel_base: float                # m
    footprint_radius: float          # m
    command_delay: float = 0.0       # s, pure transport delay before a command takes effect
    # applied V, W = gain x command (an identified base's steady gains; the speed and
    # acceleration limits above are on the command and scale with it, as PioneerSimulator's
    # v_scale/w_scale do)
    linear_gain: float = 1.0         # -
    angular_gain: float = 1.0        # -


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel-odometry error model of :class:`robust_tracker.sim.simulator.PioneerSimulator`.

    Per integration step with true increments ``ds`` [m] (distance) and ``dtheta`` [rad]
    (rotation) the odometry integrates

        ds_odom     = ds + distance_sigma * sqrt(|ds|) * n1
        dtheta_odom = dtheta + sqrt(rotation_sigma^2 |dtheta| + rotation_per_distance_sigma^2 |ds|) * n2
                      + heading_drift * ds

    with ``n1, n2`` independent standard normal draws. The random parts have variances
    proportional to the increments, so the accumulated error (a random walk in distance and
    rotation) does not depend on the step size; ``heading_drift`` is a systematic bias
    (unequal wheel diameters) that makes the odometry heading drift in proportion to the
    distance travelled.
    """

    distance_sigma: float = 0.0               # m / sqrt(m)
    rotation_sigma: float = 0.0               # rad / sqrt(rad)
    rotation_per_distance_sigma: float = 0.0  # rad / sqrt(m)
    heading_drift: float = 0.0                # rad / m

    def __post_init__(self):
        for key in ('distance_sigma', 'rotation_sigma', 'rotation_per_distance_sigma'):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0.0 \
                    or value == float('inf'):
                raise ConfigError('odometry noise %s must be a finite number >= 0, got %r' % (key, value))
        drift = self.heading_drift
        if isinstance(drift, bool) or not isinstance(drift, (int, float)) or not abs(drift) < float('inf'):
            raise ConfigError('odometry noise heading_drift must be a finite number, got %r' % (drift,))

    @property
    def is_zero(self):
        """True when the model adds no error at all."""
        return (self.distance_sigma == 0.0 and self.rotation_sigma == 0.0
                and self.rotation_per_distance_sigma == 0.0 and self.heading_drift == 0.0)


def load_robot_limits(path=None):
    """Read the ``robot:`` section of a robot YAML (default: the packaged Pioneer 2DX)."""
    path = path or config_path('pioneer2dx.yaml')
    section = require_section(load_yaml(path), 'robot', path)
    name = str(section.get('name', 'robot'))
    fields = {key: require(section, key, path, positive=True) for key in (
        'max_linear_velocity', 'max_angular_velocity', 'max_linear_acceleration',
        'max_angular_acceleration', 'velocity_time_constant', 'command_timeout',
        'wheel_base', 'footprint_radius')}
    if 'command_delay' in section:
        fields['command_delay'] = require(section, 'command_delay', path, minimum=0.0)
    for key in ('linear_gain', 'angular_gain'):
        if key in section:
            fields[key] = require(section, key, path, positive=True)
    return RobotLimits(name=name, **fields)


def load_odometry_noise(path=None):
    """Read the ``odometry_noise:`` section of a robot YAML into an :class:`OdometryNoise`."""
    path = path or config_path('pioneer2dx.yaml')
    section = require_section(load_yaml(path), 'odometry_noise', path)
    values = {key: require(section, key, path, minimum=0.0) for key in (
        'distance_sigma', 'rotation_sigma', 'rotation_per_distance_sigma')}
    values['heading_drift'] = require(section, 'heading_drift', path)
    return OdometryNoise(**values)
