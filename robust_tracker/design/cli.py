"""``design_controller`` (``python -m robust_tracker.design``): the offline design from a design
YAML to the controller parameter file.

``--robot ROBOT.yaml`` designs for that base (:func:`.synthesis.robot_design_config`, settings in
``config/design_robot.yaml``): the lag-aware robust design of ``config/design_robust.yaml`` (or
``--config``) with G11 behind the robot's ``velocity_time_constant`` (and its ``command_delay``
as a Pade term), the plant family it must hold around that model (lag, delay and gain margins,
widened to the spread an ``identify_base`` file records; speeds up to the robot's
``max_linear_velocity``), as many reduced states as keep the reduction error bound at
``reduction_error_bound_max``, and, for an ``identify_base`` file with the delay folded into
tau, the sampled loop checked on the free fit (tau and delay) as well. The same checks and
report as a design YAML alone; the controller file names the robot. A robot file of the Pioneer
(``config/pioneer2dx.yaml``) gives ``config/controller_robust.yaml``'s K_rd.

Exit status 0 when the controller file is written (mode 0666 less the umask, 0644 normally); 2 with
one line on stderr for an unusable design YAML or robot file (missing, binary, malformed, an
invalid value, a sample time outside ``config/controller_limits.yaml``) or ``--output`` (a
directory, under a file, unwritable), checked before the design runs; 3 when the design itself
fails (including a robot design that is not stable on the free fit). A failure never touches an
existing output file."""
import argparse
import os
import sys

import numpy as np

from ..config import ConfigError, check_sample_time, config_path, load_controller_limits
from .output import controller_yaml_text, summary_text, write_atomically, write_plots
from .synthesis import (DesignError, free_fit_members, load_design_config,
                        load_robot_design_settings, load_robot_model, member_stability,
                        robot_design_config, run_design)


def _check_output(output, plot_dir):
    """Refuse, before the design runs, an --output that cannot become a file (ConfigError)."""
    if os.path.isdir(output):
        raise ConfigError('--output %s is a directory; name the controller file to write' % output)
    parent = os.path.dirname(os.path.abspath(output))
    existing = parent
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise ConfigError('--output %s: %s is not a directory' % (output, existing))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError('--output %s: folder %s is not writable' % (output, existing))
    if plot_dir is not None and os.path.exists(plot_dir) and not os.path.isdir(plot_dir):
        raise ConfigError('--plot-dir %s is not a directory' % plot_dir)


def reduction_order(hankel_singular_values, minimum, bound_max, maximum):
    """The fewest states r in [minimum, maximum] whose balanced-truncation error bound
    2 sum(sigma_i, i > r) is at most ``bound_max`` (``maximum`` if none is)."""
    hsv = np.asarray(hankel_singular_values, dtype=float)
    maximum = min(maximum, hsv.size)
    for order in range(minimum, maximum + 1):
        if 2.0 * float(np.sum(hsv[order:])) <= bound_max:
            return order
    return max(minimum, maximum)


def _format_range(values, unit=''):
    return '%.3g-%.3g%s' % (values[0], values[1], unit)


def design_for_robot(robot_path, base_path, log):
    """Run the design for a robot file: (result, robot) or :class:`DesignError`."""
    settings = load_robot_design_settings()
    robot = load_robot_model(robot_path)
    config = robot_design_config(robot, settings, base_path)
    check_sample_time(config.sample_time, config.source, 'discretization.sample_time')
    family = config.plant_family
    log('[0/7] robot %s (%s): velocity lag %.3g s, command delay %.3g s%s; design %s; plant '
        'family: lag %s s, delay %s s, V gain %s, W gain %s, V %s m/s' % (
            robot.name, robot_path, robot.velocity_time_constant, robot.command_delay,
            ' (identified%s)' % (', delay folded into the lag: free fit tau %.3g s + delay %.3g s'
                                 % (robot.free_fit['time_constant'], robot.free_fit['delay'])
                                 if robot.fold_delay else '') if robot.identified else '',
            config.source, _format_range(family['velocity_time_constant']),
            _format_range(family['command_delay']), _format_range(family['linear_gain']),
            _format_range(family['angular_gain']), _format_range(family['velocity'])))
    result = run_design(config, log=log)
    order = reduction_order(result.hankel_singular_values, config.order,
                            settings.reduction_error_bound_max,
                            load_controller_limits().max_states)
    if order != config.order:
        log('[5/7] reduction error bound %.3g with %d states exceeds %.3g '
            '(reduction_error_bound_max, %s): redesigning with %d states' % (
                2.0 * float(np.sum(result.hankel_singular_values[config.order:])), config.order,
                settings.reduction_error_bound_max, settings.source, order))
        config.order = order
        result = run_design(config, log=log)
    checks = {'order': order, 'members': [], 'radii': np.zeros(0)}
    if settings.check_free_fit and robot.identified and robot.fold_delay:
        members = free_fit_members(config, robot)
        radii = np.array([member_stability(config, result.family, result.controller_d, member,
                                           family['pade_order']) for member in members])
        worst = int(np.argmax(radii))
        log('[6/7] sampled loop on the free fit (tau %.3g s + delay %.3g s, Pade %d; %d members '
            'over the family speeds and gains): worst spectral radius %.4f at %s' % (
                robot.free_fit['time_constant'], robot.free_fit['delay'], family['pade_order'],
                len(members), radii[worst],
                ', '.join('%s %.3g' % kv for kv in members[worst].items())))
        if not np.all(radii < 1.0):
            raise DesignError('the discrete controller is not stable on the identified free fit '
                              '(tau %.3g s + delay %.3g s): spectral radius %.4f >= 1 at %s; no '
                              'controller written' % (
                                  robot.free_fit['time_constant'], robot.free_fit['delay'],
                                  radii[worst],
                                  ', '.join('%s %.3g' % kv for kv in members[worst].items())))
        checks.update(members=members, radii=radii)
    result.robot_checks = checks
    return result, robot


def main(args=None):
    """Command-line entry point of ``design_controller``."""
    parser = argparse.ArgumentParser(
        prog='design_controller',
        description='Offline H-infinity design (paper §2-5): writes the discrete controller as a '
                    'ROS 2 parameter file.')
    parser.add_argument('--config', default=None,
                        help='design YAML (default: the package config/design.yaml; with '
                             '--robot: the base design, default config/design_robust.yaml)')
    parser.add_argument('--robot', default=None, metavar='ROBOT.yaml',
                        help='design for this base: a robot file (config/pioneer2dx.yaml\'s '
                             'format, e.g. written by identify_base); settings in '
                             'config/design_robot.yaml')
    parser.add_argument('--output', default=None,
                        help='controller parameter file to write (default: config/controller.yaml)')
    parser.add_argument('--plot-dir', default=None,
                        help='also write the L_m bound (Fig. 4) and controller singular values '
                             '(Fig. 8) as PNG files here')
    parser.add_argument('--quiet', action='store_true', help='print only errors')
    options = parser.parse_args(args)
    output = options.output or config_path('controller.yaml')
    log = (lambda *_: None) if options.quiet else (lambda text: print(text, flush=True))
    try:
        _check_output(output, options.plot_dir)
        if options.robot:
            result, robot = design_for_robot(options.robot, options.config, log)
        else:
            config = load_design_config(options.config)
            check_sample_time(config.sample_time, config.source, 'discretization.sample_time')
            result = run_design(config, log=log)
        write_atomically(output, controller_yaml_text(result))
        log('[7/7] wrote %s' % output)
        log(summary_text(result))
        if options.robot:
            log('  designed for robot %s: %d reduced states%s; run it with\n'
                '    ros2 run robust_tracker tracker_node --ros-args -p controller_file:=%s '
                '-p robot_file:=%s' % (
                    robot.name, result.config.order,
                    ', free fit worst spectral radius %.4f' % np.max(result.robot_checks['radii'])
                    if result.robot_checks['radii'].size else '',
                    os.path.abspath(output), os.path.abspath(options.robot)))
        if options.plot_dir:
            for path in write_plots(result, options.plot_dir):
                log('plot: %s' % path)
    except ConfigError as error:
        print('design_controller: error: %s' % error, file=sys.stderr)
        return 2
    except OSError as error:
        print('design_controller: error: %s: cannot write (%s)' % (
            error.filename or output, error.strerror or error), file=sys.stderr)
        return 2
    except DesignError as error:
        print('design_controller: design failed: %s' % error, file=sys.stderr)
        return 3
    return 0


if __name__ == '__main__':
    sys.exit(main())
