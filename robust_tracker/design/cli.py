"""``design_controller`` (``python -m robust_tracker.design``): the offline design from a design
YAML to the controller parameter file.

Exit status 0 when the controller file is written (mode 0666 less the umask, 0644 normally); 2 with
one line on stderr for an unusable design YAML (missing, binary, malformed, an invalid value, a
sample time outside ``config/controller_limits.yaml``) or ``--output`` (a directory, under a file,
unwritable), checked before the design runs; 3 when the design itself fails. A failure never
touches an existing output file."""
import argparse
import os
import sys

from ..config import ConfigError, check_sample_time, config_path
from .output import controller_yaml_text, summary_text, write_atomically, write_plots
from .synthesis import DesignError, load_design_config, run_design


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


def main(args=None):
    """Command-line entry point of ``design_controller``."""
    parser = argparse.ArgumentParser(
        prog='design_controller',
        description='Offline H-infinity design (paper §2-5): writes the discrete controller as a '
                    'ROS 2 parameter file.')
    parser.add_argument('--config', default=None,
                        help='design YAML (default: the package config/design.yaml)')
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
        config = load_design_config(options.config)
        check_sample_time(config.sample_time, config.source, 'discretization.sample_time')
        result = run_design(config, log=log)
        write_atomically(output, controller_yaml_text(result))
        log('[7/7] wrote %s' % output)
        log(summary_text(result))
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
