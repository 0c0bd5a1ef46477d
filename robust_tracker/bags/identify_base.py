"""identify_base: a robot file for your base from a recording of cmd_vel and odometry.

    identify_base BAG [--cmd-topic T] [--odom-topic T] [--output ROBOT.yaml] [--plot PNG]
                  [--name NAME] [--template ROBOT.yaml] [--config YAML]
                  [--fold-delay | --keep-delay] [--quiet]

(``ros2 run robust_tracker identify_base`` or ``python -m robust_tracker.bags.identify_base``.)
Reads BAG (rosbag2 mcap or sqlite3, ROS 1; through ``rosbags``, no ROS needed): the commands
(geometry_msgs/Twist or TwistStamped, default the topic named ``cmd_vel``) and the odometry
(nav_msgs/Odometry, default ``odom``), both on the recorder's receive clock, so the delay found
is the whole loop's as a controller on that machine sees it (driver, transport and odometry
latency together). :func:`robust_tracker.sim.identification.identify` finds the excited
segments (steps, ramps, turns), fits per channel (V, W) the steady gain, the velocity-lag time
constant and a transport delay, with the residual RMS and the spread across segments, and the
largest speeds and accelerations seen. Writes:

- ``--output`` (default ``output/identify_<bag>/robot.yaml``): a robot file in the format of
  ``config/pioneer2dx.yaml`` (``robust_tracker.sim.robot.load_robot_limits`` reads it; the
  simulator, the evaluator's ``--robot``, ``tracker_node``'s ``robot_file`` and
  ``design_controller --robot`` take it), with the figures in an ``identification:`` section;
- ``--plot`` (default beside it, ``<output>_fit.png``): measured vs fitted velocity.

**Lag and delay in the robot file.** The fit reports both models: tau with a free delay, and
tau with the delay held at 0 (the lag-only model ``config/pioneer2dx.yaml`` uses; on the Neato
``drive_square`` bag 0.465 s against 0.071 s + 0.368 s of dead time). By default
(``robot_file.fold_delay`` in ``config/identify_base.yaml``, ``--fold-delay``) the robot file
gets the lag-only tau as ``velocity_time_constant`` and ``command_delay: 0``: the tracker
previews the reference one ``velocity_time_constant`` ahead and bounds its commands by the
velocity that lag predicts, and it takes no ``command_delay``, so a file with tau = 0.07 s
would make it preview 0.07 s on a base that answers 0.44 s late. Measured on the simulator with
the Neato's free fit as the plant (abrupt path): the shipped K_rd with the tracker's lag at
0.465 s 87 mm RMS, at 0.071 s 125 mm; a K_rd designed with the 0.071 s lag and a Pade
0.368 s delay in G11 worse still (153 mm, first order; 737 mm, second order). So the folded
lag is what ``design_controller --robot`` designs for too, and it checks the sampled loop on
the free fit besides. ``--keep-delay`` writes the free fit (tau and ``command_delay``), the
better model for the simulator.

Refuses, with exit status 2 and one line, a bag that cannot identify the base (no cmd_vel or
odometry topic, a topic of the wrong type, odometry too sparse, no excitation on V or W, a base
that did not follow its commands) instead of writing a guess; a missing or corrupted bag, an
unusable ``--config`` or ``--template``, an unwritable output likewise. Progress goes to stderr
(``--quiet``: only errors).
"""
import os
import sys

import numpy as np

from ..config import ConfigError, config_path
from ..nodes.conversions import yaw_from_quaternion
from ..sim.identification import (IdentificationError, fitted_series, identify,
                                  load_identification_settings, robot_yaml_text, summary_lines,
                                  velocities_from_poses)
from ..sim.robot import load_odometry_noise, load_robot_limits
from . import storage
from .record import OneLineParser
from .report import ODOMETRY, TWISTS, ReportError, _pick_topic

PROG = 'identify_base'
_PROGRESS_MESSAGES = 20000   # a progress line every this many messages read


def read_commands_and_odometry(reader, cmd_topic=None, odom_topic=None, progress=None):
    """(topics, cmd rows (t, V, W), odom rows (t, V, W, x, y, theta)) of an open bag, times in
    seconds of the receive clock. Raises :class:`IdentificationError` without a usable topic."""
    topics = reader.topics
    try:
        cmd = _pick_topic(topics, TWISTS, 'cmd_vel', cmd_topic, 'command')
        odom = _pick_topic(topics, (ODOMETRY,), 'odom', odom_topic, 'odometry')
    except ReportError as error:
        raise IdentificationError(str(error)) from None
    if cmd is None:
        raise IdentificationError('no cmd_vel: the bag has no geometry_msgs/Twist or TwistStamped '
                                  'topic (choose one with --cmd-topic)')
    if odom is None:
        raise IdentificationError('no odometry: the bag has no nav_msgs/Odometry topic (choose '
                                  'one with --odom-topic)')
    stamped = topics[cmd].msgtype.endswith('TwistStamped')
    total = topics[cmd].count + topics[odom].count
    commands, odometry = [], []
    for count, (topic, received_ns, message) in enumerate(reader.decoded([cmd, odom]), 1):
        time = received_ns * 1e-9
        if topic == cmd:
            twist = message.twist if stamped else message
            commands.append((time, twist.linear.x, twist.angular.z))
        else:
            pose, twist = message.pose.pose, message.twist.twist
            odometry.append((time, twist.linear.x, twist.angular.z, pose.position.x,
                             pose.position.y, yaw_from_quaternion(pose.orientation)))
        if progress is not None and count % _PROGRESS_MESSAGES == 0:
            progress('read %d of %d messages' % (count, total))
    commands = np.array(commands, dtype=float).reshape(-1, 3)
    odometry = np.array(odometry, dtype=float).reshape(-1, 6)
    if commands.shape[0] == 0:
        raise IdentificationError('%s has no messages: nothing to identify the base from' % cmd)
    if odometry.shape[0] == 0:
        raise IdentificationError('%s has no messages' % odom)
    return (cmd, odom), commands, odometry


def measured_velocity(odometry, source, pose_motion):
    """(times, V, W, source used) from the odometry rows: the twist, or pose differences
    (``source`` 'pose', or 'auto' when the twist is zero throughout while the pose moves more
    than ``pose_motion`` metres)."""
    finite = np.isfinite(odometry).all(axis=1)
    rows = odometry[finite]
    rows = rows[np.argsort(rows[:, 0], kind='stable')]
    if source == 'auto':
        still = not np.any(rows[:, 1:3])
        moved = rows.shape[0] > 1 and float(np.sum(np.hypot(np.diff(rows[:, 3]),
                                                            np.diff(rows[:, 4])))) > pose_motion
        source = 'pose' if still and moved else 'twist'
    if source == 'pose':
        times, v, w = velocities_from_poses(rows[:, 0], rows[:, 3], rows[:, 4], rows[:, 5])
        return times, v, w, 'pose'
    return rows[:, 0], rows[:, 1], rows[:, 2], 'twist'


def draw_fit(result, path, title):
    """Measured vs fitted V and W over time (PNG, matplotlib Agg), segments shaded."""
    from ..evaluate.plotting import _pyplot
    plt = _pyplot()
    series = result.series
    origin = min(series['cmd_t'][0], series['odom_t'][0])
    figure, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for axis, channel, command, measured, unit in (
            (axes[0], 'linear', series['cmd_v'], series['odom_v'], 'm/s'),
            (axes[1], 'angular', series['cmd_w'], series['odom_w'], 'rad/s')):
        fit = result.channel(channel)
        for number, segment in enumerate(fit.segments):
            axis.axvspan(segment.start - origin, segment.end - origin, color='0.92', zorder=0,
                         label='excited segments' if number == 0 else None)
        axis.step(series['cmd_t'] - origin, command, 'k', where='post', lw=0.8,
                  label='cmd_vel')
        axis.plot(series['odom_t'] - origin, measured, 'b.', ms=3, label='odometry')
        axis.plot(series['odom_t'] - origin, fitted_series(result, channel), 'r',
                  label='fit: gain %.3f, tau %.3f s, delay %.3f s (rms %.3g)' % (
                      fit.gain, fit.time_constant, fit.delay, fit.rms))
        axis.plot(series['odom_t'] - origin, fitted_series(result, channel, lag_only=True),
                  'g--', label='delay held at 0: gain %.3f, tau %.3f s (rms %.3g)' % (
                      fit.lag_only_gain, fit.lag_only_time_constant, fit.lag_only_rms))
        axis.set_ylabel('%s [%s]' % ('V' if channel == 'linear' else 'W', unit))
        axis.grid(True, alpha=0.3)
        axis.legend(loc='best', fontsize='small')
    axes[0].set_title(title)
    axes[1].set_xlabel('t [s] (from the first message)')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def write_recording_bag(path, cmd_t, cmd_v, cmd_w, odometry, cmd_topic='/cmd_vel',
                        odom_topic='/odom', stamped=False, frame_id='odom', storage_id='mcap'):
    """Write a recording as a bag (:class:`.storage.BagWriter`): the commands as Twist (or
    TwistStamped) on ``cmd_topic`` and ``odometry`` (a dict of arrays ``t, v, w, x, y, theta``
    as :func:`robust_tracker.sim.identification.simulate_recording` returns) as
    nav_msgs/Odometry on ``odom_topic``, every message received at its own time [s]."""
    import math
    types = storage.jazzy_typestore().types
    store = storage.jazzy_typestore()
    cmd_type = 'geometry_msgs/msg/TwistStamped' if stamped else 'geometry_msgs/msg/Twist'

    def vector(x=0.0, y=0.0, z=0.0):
        return types['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))

    def header(seconds, frame):
        sec = int(math.floor(seconds))
        return types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=int((seconds - sec) * 1e9)),
            frame_id=frame)

    rows = [(float(t), 0, i) for i, t in enumerate(cmd_t)] + [
        (float(t), 1, i) for i, t in enumerate(odometry['t'])]
    with storage.BagWriter(path, storage=storage_id) as writer:
        writer.add_topic(cmd_topic, cmd_type)
        writer.add_topic(odom_topic, 'nav_msgs/msg/Odometry')
        for time, kind, i in sorted(rows):
            if kind == 0:
                twist = types['geometry_msgs/msg/Twist'](linear=vector(cmd_v[i]),
                                                          angular=vector(z=cmd_w[i]))
                message = (types[cmd_type](header=header(time, 'base_link'), twist=twist)
                           if stamped else twist)
                writer.write(cmd_topic, int(round(time * 1e9)),
                             bytes(store.serialize_cdr(message, cmd_type)))
                continue
            yaw = float(odometry['theta'][i])
            pose = types['geometry_msgs/msg/Pose'](
                position=types['geometry_msgs/msg/Point'](x=float(odometry['x'][i]),
                                                          y=float(odometry['y'][i]), z=0.0),
                orientation=types['geometry_msgs/msg/Quaternion'](
                    x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw)))
            message = types['nav_msgs/msg/Odometry'](
                header=header(time, frame_id), child_frame_id='base_link',
                pose=types['geometry_msgs/msg/PoseWithCovariance'](pose=pose,
                                                                   covariance=np.zeros(36)),
                twist=types['geometry_msgs/msg/TwistWithCovariance'](
                    twist=types['geometry_msgs/msg/Twist'](linear=vector(odometry['v'][i]),
                                                           angular=vector(z=odometry['w'][i])),
                    covariance=np.zeros(36)))
            writer.write(odom_topic, int(round(time * 1e9)),
                         bytes(store.serialize_cdr(message, 'nav_msgs/msg/Odometry')))
    return path


def _write_text(path, text):
    """Write ``text`` via a temporary file and a rename: a failure leaves an old file as it was."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    temporary = os.path.join(directory, '.%s.%d.tmp' % (os.path.basename(path), os.getpid()))
    try:
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write(text)
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def build_parser():
    parser = OneLineParser(
        prog=PROG, description='Identify a differential-drive base (velocity lag, delay, gain, '
        'observed limits) from a bag with cmd_vel and odometry; write a robot file.')
    parser.add_argument('bag', help='rosbag2 folder, .mcap/.db3 file or ROS 1 .bag')
    parser.add_argument('--cmd-topic', metavar='T',
                        help='geometry_msgs/Twist or TwistStamped commands (default: cmd_vel)')
    parser.add_argument('--odom-topic', metavar='T', help='nav_msgs/Odometry (default: odom)')
    parser.add_argument('--output', metavar='YAML',
                        help='robot file to write (default: output/identify_<bag>/robot.yaml)')
    parser.add_argument('--plot', metavar='PNG',
                        help='figure of measured vs fitted velocity (default: <output>_fit.png)')
    parser.add_argument('--name', help='robot name in the file (default: the bag\'s name)')
    parser.add_argument('--template', metavar='YAML',
                        help='robot file the non-identifiable fields (command_timeout, '
                             'wheel_base, footprint_radius, odometry_noise) are copied from '
                             '(default: config/pioneer2dx.yaml)')
    parser.add_argument('--config', metavar='YAML',
                        help='thresholds (default: config/identify_base.yaml)')
    fold = parser.add_mutually_exclusive_group()
    fold.add_argument('--fold-delay', dest='fold_delay', action='store_true', default=None,
                      help='velocity_time_constant = the lag-only fit, command_delay 0')
    fold.add_argument('--keep-delay', dest='fold_delay', action='store_false',
                      help='velocity_time_constant and command_delay of the free fit')
    parser.add_argument('--quiet', action='store_true', help='print only errors')
    return parser


def _fail(message):
    text = ' '.join(str(message).split())
    print('%s: error: %s' % (PROG, text), file=sys.stderr, flush=True)
    return 2


def main(args=None):
    """Entry point; ``args`` is the argument list without the program name."""
    options = build_parser().parse_args(sys.argv[1:] if args is None else args)
    log = (lambda *_: None) if options.quiet else (
        lambda text: print('%s: %s' % (PROG, text), file=sys.stderr, flush=True))
    bag_name = os.path.splitext(os.path.basename(os.path.normpath(options.bag)))[0] or 'bag'
    output = options.output or os.path.join('output', 'identify_%s' % bag_name, 'robot.yaml')
    plot = options.plot or os.path.splitext(output)[0] + '_fit.png'
    name = options.name or bag_name
    try:
        if os.path.isdir(output):
            raise ConfigError('--output %s is a directory; name the robot file to write' % output)
        settings = load_identification_settings(options.config)
        if options.fold_delay is not None:
            from dataclasses import replace
            settings = replace(settings, fold_delay=options.fold_delay)
        template_path = options.template or config_path('pioneer2dx.yaml')
        template = load_robot_limits(template_path)
        noise = load_odometry_noise(template_path)
        with storage.open_bag(options.bag) as reader:
            if reader.recovered is not None:
                log('warning: %s' % reader.recovered.describe())
            log('reading %s (%.1f s, %d messages)' % (options.bag, reader.duration_s,
                                                     reader.message_count))
            topics, commands, odometry = read_commands_and_odometry(
                reader, options.cmd_topic, options.odom_topic, log)
        log('%d commands on %s, %d odometry messages on %s' % (
            commands.shape[0], topics[0], odometry.shape[0], topics[1]))
        odom_t, odom_v, odom_w, source = measured_velocity(odometry, settings.velocity_source,
                                                           settings.pose_motion)
        if source == 'pose':
            log('the odometry twist is zero throughout: velocities from pose differences')
        result = identify(commands[:, 0], commands[:, 1], commands[:, 2], odom_t, odom_v,
                          odom_w, settings, progress=log, velocity_source=source)
        text = robot_yaml_text(result, template, noise, name, options.bag, topics,
                               template_path)
        _write_text(output, text)
        load_robot_limits(output)   # what was written is what the loaders read
        figure = draw_fit(result, plot, '%s: measured vs fitted velocity' % bag_name)
    except (IdentificationError, storage.BagError, ConfigError) as error:
        return _fail(error)
    except OSError as error:
        return _fail('cannot write %s (%s)' % (error.filename or output, error.strerror or error))
    tau, delay = result.robot_time_constant()
    if not options.quiet:
        for line in summary_lines(result):
            print(line)
        print('robot file: %s (velocity_time_constant %.3f s, command_delay %.3f s%s)' % (
            output, tau, delay, ', delay folded into the lag' if settings.fold_delay else ''))
        print('figure: %s' % figure)
    return 0


if __name__ == '__main__':
    sys.exit(main())
