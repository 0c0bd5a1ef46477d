"""The discrete controller K_rd as the design writes it (config/controller.yaml): loading and
validation. The design (:mod:`robust_tracker.design`) writes the file; the trackers read it.

Every way in (a file at start-up, a file named by a parameter while tracking) goes through
:func:`load_controller` / :func:`controller_from_parameters`, which either return a fully
validated :class:`DiscreteController` or raise :class:`ControllerFileError` with one line: a
caller that keeps its running controller on that error can never be handed a NaN, an unstable A
or an absurd sample time. The sample-time range is :func:`robust_tracker.config.check_sample_time`,
which the design CLI applies before synthesis.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..config import (ConfigError, check_sample_time, config_path, load_controller_limits,
                      load_yaml, require, ros_parameters)


class ControllerFileError(ConfigError):
    """The controller parameter file is unreadable or does not hold a usable controller."""


@dataclass(frozen=True)
class DiscreteController:
    """x[k+1] = A x[k] + B e[k], u[k] = C x[k] + D e[k] (the file's convention), e in R^3, u in R^2."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    sample_time: float
    operating_heading: float   # rad, theta0 of eq. (7) the design linearised at
    # [m/s] (low, high): the speeds over which the design checked the sampled loop against its
    # whole plant family (design.plant_family_velocity_range), None when it did not
    speed_range: tuple = None
    # [m/s] (low, high): the speeds of the design's own family V0 +/- dV, eq. (22)
    # (design.robust_stability_velocity_range), None when the file does not say
    design_speed_range: tuple = None

    @property
    def states(self):
        return self.a.shape[0]


@dataclass(frozen=True)
class ControllerSchedule:
    """Several K_rd, each for the speeds its design verified (``speed_range``), ordered by speed:
    the tracker runs the one whose range holds the base's speed (gain scheduling over V)."""

    controllers: tuple

    @property
    def sample_time(self):
        return self.controllers[0].sample_time

    @property
    def operating_heading(self):
        return self.controllers[0].operating_heading

    @property
    def states(self):
        return max(controller.states for controller in self.controllers)

    @property
    def speed_range(self):
        return (self.controllers[0].speed_range[0], self.controllers[-1].speed_range[1])


def _matrix(section, key, shape, source):
    """``section[key]``, a flat row-major list of ``shape[0] * shape[1]`` finite numbers, as an array."""
    values = section.get(key)
    size = shape[0] * shape[1]
    if not isinstance(values, list) or len(values) != size:
        raise ControllerFileError('%s: controller.%s must be a list of %d numbers' % (
            source, key, size))
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise ControllerFileError('%s: controller.%s holds a non-number' % (source, key))
    array = np.array(values, dtype=float).reshape(shape)
    if not np.all(np.isfinite(array)):
        raise ControllerFileError('%s: controller.%s holds NaN or inf' % (source, key))
    return array


def _operating_heading(params, source):
    """design.operating_point_heading [rad], theta0 of eq. (7): finite and in (-pi, pi].

    A file without a ``design:`` section (or without the key) was linearised at the paper's
    45 degrees; a ``design:`` that is present must be a mapping.
    """
    if 'design' not in params:
        return math.pi / 4
    design = params['design']
    if not isinstance(design, dict):
        raise ControllerFileError('%s: design: must be a mapping, got %r' % (source, design))
    if 'operating_point_heading' not in design:
        return math.pi / 4
    heading = design['operating_point_heading']
    if isinstance(heading, bool) or not isinstance(heading, (int, float)):
        raise ControllerFileError('%s: design.operating_point_heading must be a number of '
                                  'radians, got %r' % (source, heading))
    heading = float(heading)
    if not (math.isfinite(heading) and -math.pi < heading <= math.pi):
        raise ControllerFileError('%s: design.operating_point_heading must be finite and in '
                                  '(-pi, pi] rad, got %r' % (source, heading))
    return heading


def controller_from_parameters(params, source='<parameters>'):
    """Build a :class:`DiscreteController` from the ``ros__parameters`` of controller.yaml.

    Validates everything a tracker relies on, raising :class:`ControllerFileError` with one line:
    ``params`` and its ``controller:`` section are mappings; states, inputs (3) and outputs (2)
    are integers; A, B, C, D have those shapes and only finite numbers; A is stable (spectral
    radius below 1); sample_time is finite and within ``config/controller_limits.yaml``; the
    operating heading theta0 of eq. (7) is finite and in (-pi, pi].
    """
    if not isinstance(params, dict):
        raise ControllerFileError('%s: parameters must be a mapping, got %s' % (
            source, type(params).__name__))
    section = params.get('controller')
    if not isinstance(section, dict):
        raise ControllerFileError('%s: no controller: section' % source)
    limits = load_controller_limits()
    try:
        states = require(section, 'states', source, kind=int, minimum=1,
                         maximum=limits.max_states)
        inputs = require(section, 'inputs', source, kind=int, minimum=3, maximum=3)
        outputs = require(section, 'outputs', source, kind=int, minimum=2, maximum=2)
    except ConfigError as error:
        raise ControllerFileError(str(error)) from None
    if 'sample_time' not in section:
        raise ControllerFileError("%s: missing key 'sample_time'" % source)
    try:
        sample_time = check_sample_time(section['sample_time'], source, 'controller.sample_time',
                                        limits)
    except ConfigError as error:
        raise ControllerFileError(str(error)) from None
    shapes = {'A': (states, states), 'B': (states, inputs), 'C': (outputs, states),
              'D': (outputs, inputs)}
    matrices = {key: _matrix(section, key, shape, source) for key, shape in shapes.items()}
    radius = float(np.max(np.abs(np.linalg.eigvals(matrices['A']))))
    if not radius < 1.0:
        raise ControllerFileError('%s: controller.A is unstable (spectral radius %.4g >= 1)' % (
            source, radius))
    heading = _operating_heading(params, source)
    return DiscreteController(matrices['A'], matrices['B'], matrices['C'], matrices['D'],
                              sample_time, heading, _speed_range(params, source),
                              _speed_range(params, source, 'robust_stability_velocity_range'))


def _speed_range(params, source, key='plant_family_velocity_range'):
    """design.<key> (a speed range) as (low, high) [m/s], or None when absent."""
    design = params.get('design')
    if not isinstance(design, dict) or key not in design:
        return None
    values = design[key]
    try:
        low, high = (float(value) for value in values)
    except (TypeError, ValueError):
        raise ControllerFileError('%s: design.%s must be two numbers [m/s], got %r' % (
            source, key, values)) from None
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low < high):
        raise ControllerFileError('%s: design.%s must be finite with 0 <= low < high, got %r' % (
            source, key, values))
    return low, high


def schedule_from_files(paths, source='<schedule>'):
    """A :class:`ControllerSchedule` of the controller files ``paths``: each must carry its
    verified speed range, all must share the sample time and theta0, and the ranges, ordered by
    speed, must leave no gap between them."""
    controllers = sorted((load_controller(path) for path in paths),
                         key=lambda controller: (controller.speed_range or (math.inf,))[0])
    if not controllers:
        raise ControllerFileError('%s: a schedule needs at least one controller file' % source)
    for path, controller in zip(paths, controllers):
        if controller.speed_range is None:
            raise ControllerFileError('%s: %s has no design.plant_family_velocity_range, so it '
                                      'cannot be scheduled' % (source, path))
    first = controllers[0]
    for previous, controller in zip(controllers, controllers[1:]):
        if controller.sample_time != first.sample_time or \
                controller.operating_heading != first.operating_heading:
            raise ControllerFileError('%s: scheduled controllers must share the sample time and '
                                      'the operating heading' % source)
        if controller.speed_range[0] > previous.speed_range[1]:
            raise ControllerFileError('%s: gap in the speed schedule between %g and %g m/s' % (
                source, previous.speed_range[1], controller.speed_range[0]))
    return ControllerSchedule(tuple(controllers))


def load_controller(path=None):
    """Read and validate the discrete controller of a ROS 2 parameter file (default
    config/controller.yaml); any problem is one :class:`ControllerFileError` line. A list or
    tuple of files is a speed schedule (:func:`schedule_from_files`)."""
    if isinstance(path, (list, tuple)):
        return schedule_from_files(list(path))
    path = path or config_path('controller.yaml')
    try:
        params = ros_parameters(load_yaml(path), path)
    except ConfigError as error:
        raise ControllerFileError(str(error)) from None
    return controller_from_parameters(params, path)
