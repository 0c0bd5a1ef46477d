"""The discrete controller K_rd as the design writes it (config/controller.yaml): loading and
validation. The design (:mod:`robust_tracker.design`) writes the file; the trackers read it."""
import math
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, ros_parameters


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

    @property
    def states(self):
        return self.a.shape[0]


def controller_from_parameters(params, source='<parameters>'):
    """Build a :class:`DiscreteController` from the ``ros__parameters`` of controller.yaml.

    Validates shapes, finiteness and stability (spectral radius of A below 1), raising
    :class:`ControllerFileError` with the reason.
    """
    try:
        section = params['controller']
    except (KeyError, TypeError):
        raise ControllerFileError('%s: no controller: section' % source) from None
    try:
        states = require(section, 'states', source, kind=int, minimum=1, maximum=100)
        inputs = require(section, 'inputs', source, kind=int, minimum=3, maximum=3)
        outputs = require(section, 'outputs', source, kind=int, minimum=2, maximum=2)
        sample_time = require(section, 'sample_time', source, positive=True)
    except ConfigError as error:
        raise ControllerFileError(str(error)) from None
    shapes = {'A': (states, states), 'B': (states, inputs), 'C': (outputs, states),
              'D': (outputs, inputs)}
    matrices = {}
    for key, shape in shapes.items():
        values = section.get(key)
        if not isinstance(values, list) or len(values) != shape[0] * shape[1]:
            raise ControllerFileError('%s: controller.%s must be a list of %d numbers' % (
                source, key, shape[0] * shape[1]))
        try:
            array = np.array(values, dtype=float).reshape(shape)
        except (TypeError, ValueError):
            raise ControllerFileError('%s: controller.%s holds a non-number' % (source, key)) \
                from None
        if not np.all(np.isfinite(array)):
            raise ControllerFileError('%s: controller.%s holds NaN or inf' % (source, key))
        matrices[key] = array
    radius = float(np.max(np.abs(np.linalg.eigvals(matrices['A']))))
    if not radius < 1.0:
        raise ControllerFileError('%s: controller.A is unstable (spectral radius %.4g >= 1)' % (
            source, radius))
    heading = params.get('design', {}).get('operating_point_heading', math.pi / 4)
    return DiscreteController(matrices['A'], matrices['B'], matrices['C'], matrices['D'],
                              sample_time, float(heading))


def load_controller(path=None):
    """Read the discrete controller from a ROS 2 parameter file (default config/controller.yaml)."""
    path = path or config_path('controller.yaml')
    try:
        params = ros_parameters(load_yaml(path), path)
    except ConfigError as error:
        raise ControllerFileError(str(error)) from None
    return controller_from_parameters(params, path)
