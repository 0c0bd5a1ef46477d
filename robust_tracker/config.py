"""Locating and reading the package's YAML files.

Numbers with units live in ``config/``; code reads them through :func:`load_yaml` so that a
malformed file always gives one clear :class:`ConfigError` naming the file and the problem.
"""
import math
import os

import yaml

PACKAGE = 'robust_tracker'
_MODULE_DIR = os.path.dirname(os.path.abspath(__file__))
_SOURCE_CONFIG = os.path.join(os.path.dirname(_MODULE_DIR), 'config')
# colcon/pip install: <prefix>/lib/pythonX.Y/site-packages/robust_tracker -> <prefix>/share/...
_INSTALLED_CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
    _MODULE_DIR)))), 'share', PACKAGE, 'config')


class ConfigError(ValueError):
    """A configuration file is missing, unreadable or holds an invalid value."""


def config_dir():
    """The directory holding the package's YAML files.

    In a source checkout (or an editable install) this is ``<repo>/config``; in a colcon install
    it is ``share/robust_tracker/config`` found through the ament index.
    """
    if os.path.isdir(_SOURCE_CONFIG):
        return _SOURCE_CONFIG
    if os.path.isdir(_INSTALLED_CONFIG):
        return _INSTALLED_CONFIG
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory(PACKAGE), 'config')
    except Exception:  # noqa: BLE001 - no ament index: fall back to the source layout
        return _SOURCE_CONFIG


def config_path(name):
    """Absolute path of ``config/<name>``."""
    return os.path.join(config_dir(), name)


def load_yaml(path):
    """Parse a YAML file into a dict, raising :class:`ConfigError` with the reason on failure.

    Missing, unreadable, binary (not UTF-8), malformed, empty or non-mapping content (``null``,
    a list, a scalar) all give one line naming the file.
    """
    try:
        with open(path, 'r', encoding='utf-8') as handle:
            data = yaml.safe_load(handle)
    except FileNotFoundError:
        raise ConfigError('%s: file not found' % path) from None
    except IsADirectoryError:
        raise ConfigError('%s: is a directory, not a YAML file' % path) from None
    except OSError as error:
        raise ConfigError('%s: cannot read (%s)' % (path, error.strerror or error)) from None
    except UnicodeDecodeError as error:
        raise ConfigError('%s: not a text file (byte %d is not UTF-8)' % (path, error.start)) \
            from None
    except RecursionError:
        raise ConfigError('%s: YAML nested too deeply' % path) from None
    except (ValueError, TypeError, OverflowError) as error:   # a tagged value that does not convert
        raise ConfigError('%s: malformed YAML (%s)' % (path, ' '.join(str(error).split()))) \
            from None
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = ' at line %d' % (mark.line + 1) if mark is not None else ''
        raise ConfigError('%s: malformed YAML%s' % (path, where)) from None
    if data is None:
        raise ConfigError('%s: empty file (expected a YAML mapping)' % path)
    if not isinstance(data, dict):
        raise ConfigError('%s: expected a mapping at the top level, got %s' % (
            path, type(data).__name__))
    return data


def require_section(data, name, path="<yaml>"):
    """The mapping ``data[name]`` of a loaded YAML file, or :class:`ConfigError` naming it."""
    value = data.get(name)
    if not isinstance(value, dict):
        raise ConfigError('%s: missing section %s:' % (path, name))
    return value


def ros_parameters(data, path='<yaml>'):
    """The ``ros__parameters`` mapping of a ROS 2 parameter file (``/**:`` or a node name)."""
    for value in data.values():
        if isinstance(value, dict) and isinstance(value.get('ros__parameters'), dict):
            return value['ros__parameters']
    raise ConfigError('%s: not a ROS 2 parameter file (no <node>: ros__parameters: section)' % path)


def require(mapping, key, path='<yaml>', kind=float, positive=False, minimum=None, maximum=None):
    """Fetch ``mapping[key]`` (dotted keys descend) converted by ``kind``, validating its range."""
    value = mapping
    for part in key.split('.'):
        if not isinstance(value, dict) or part not in value:
            raise ConfigError('%s: missing key %r' % (path, key))
        value = value[part]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError('%s: %s must be a number, got %r' % (path, key, value))
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError('%s: %s must be finite, got %r' % (path, key, value))
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError('%s: %s must be an integer, got %r' % (path, key, value))
    elif kind is bool:
        if not isinstance(value, bool):
            raise ConfigError('%s: %s must be true or false, got %r' % (path, key, value))
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError('%s: %s must be a string, got %r' % (path, key, value))
    if positive and not value > 0:
        raise ConfigError('%s: %s must be > 0, got %r' % (path, key, value))
    if minimum is not None and value < minimum:
        raise ConfigError('%s: %s must be >= %r, got %r' % (path, key, minimum, value))
    if maximum is not None and value > maximum:
        raise ConfigError('%s: %s must be <= %r, got %r' % (path, key, maximum, value))
    return value


def require_list(mapping, key, path='<yaml>', length=None):
    """Fetch a list of finite numbers, optionally of a fixed length."""
    value = mapping
    for part in key.split('.'):
        if not isinstance(value, dict) or part not in value:
            raise ConfigError('%s: missing key %r' % (path, key))
        value = value[part]
    if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ConfigError('%s: %s must be a list of finite numbers, got %r' % (path, key, value))
    if length is not None and len(value) != length:
        raise ConfigError('%s: %s must have %d entries, got %d' % (path, key, length, len(value)))
    return [float(v) for v in value]


# ---------------------------------------------------------------------------------------------
# What a controller may be (shared by the design CLI and the controller-file loader)
# ---------------------------------------------------------------------------------------------

class ControllerLimits:
    """What a loadable controller must satisfy (``config/controller_limits.yaml``)."""

    def __init__(self, sample_time_min, sample_time_max, max_states, loop_gain_margin,
                 loop_speed_points, loop_pade_order):
        self.sample_time_min = sample_time_min   # s
        self.sample_time_max = sample_time_max   # s
        self.max_states = max_states             # -
        # the check of a controller file's loop with the robot (design.loop)
        self.loop_gain_margin = loop_gain_margin     # -, V and W gains within x1/g .. xg
        self.loop_speed_points = loop_speed_points   # -, speeds per declared range
        self.loop_pade_order = loop_pade_order       # -, of the robot's command delay


_CONTROLLER_LIMITS = None


def load_controller_limits(path=None):
    """``config/controller_limits.yaml``: the accepted sample-time range [s] and state count,
    and what the check of a controller's loop with the robot asks (gain margin, grid).

    The package's file is read once and cached; an explicit ``path`` is always read.
    """
    global _CONTROLLER_LIMITS
    if path is None and _CONTROLLER_LIMITS is not None:
        return _CONTROLLER_LIMITS
    source = path or config_path('controller_limits.yaml')
    section = require_section(load_yaml(source), 'controller_limits', source)
    limits = ControllerLimits(
        sample_time_min=require(section, 'sample_time_min', source, positive=True),
        sample_time_max=require(section, 'sample_time_max', source, positive=True),
        max_states=require(section, 'max_states', source, kind=int, minimum=1),
        loop_gain_margin=require(section, 'loop_gain_margin', source, minimum=1.0, maximum=10.0),
        loop_speed_points=require(section, 'loop_speed_points', source, kind=int, minimum=2,
                                  maximum=101),
        loop_pade_order=require(section, 'loop_pade_order', source, kind=int, minimum=1,
                                maximum=10))
    if not limits.sample_time_min <= limits.sample_time_max:
        raise ConfigError('%s: sample_time_min (%g s) must not exceed sample_time_max (%g s)' % (
            source, limits.sample_time_min, limits.sample_time_max))
    if path is None:
        _CONTROLLER_LIMITS = limits
    return limits


def check_sample_time(value, source='<controller>', key='sample_time', limits=None):
    """``value`` as a float if it is a finite number of seconds in the accepted range.

    The range is ``config/controller_limits.yaml`` (default 0.01 s to 1 s). Raises
    :class:`ConfigError` naming ``source``, ``key``, the value and the range. The design CLI calls
    it before synthesis, the controller-file loader for every controller it reads.
    """
    limits = limits or load_controller_limits()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError('%s: %s must be a number of seconds, got %r' % (source, key, value))
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError('%s: %s must be finite, got %r' % (source, key, value))
    if not value > 0:
        raise ConfigError('%s: %s must be > 0, got %r' % (source, key, value))
    if not limits.sample_time_min <= value <= limits.sample_time_max:
        raise ConfigError('%s: %s %g s is outside the accepted range %g s to %g s '
                          '(config/controller_limits.yaml)' % (
                              source, key, value, limits.sample_time_min, limits.sample_time_max))
    return value
