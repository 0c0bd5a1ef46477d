"""``design_controller`` (``python -m robust_tracker.design``): the offline design from a design
YAML to the controller parameter file."""
import argparse
import sys

from ..config import ConfigError, config_path
from .output import controller_yaml_text, summary_text, write_atomically, write_plots
from .synthesis import DesignError, load_design_config, run_design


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
        config = load_design_config(options.config)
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
    except DesignError as error:
        print('design_controller: design failed: %s' % error, file=sys.stderr)
        return 3
    return 0


if __name__ == '__main__':
    sys.exit(main())
