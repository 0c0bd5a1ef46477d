"""bag_record: record ROS 2 topics into a rosbag2 bag (mcap storage, metadata version 9).

    bag_record [-o DIR] [--topics T ...] [--all] [--duration S] [--progress-period S]
               [--ros-args ...]

Relative topic names (the defaults ``odom cmd_vel path scan tracking_error``) are resolved in the
recorder's namespace (``--ros-args -r __ns:=/robot1``). The ROS graph is polled, so topics that
appear later are picked up; a topic is subscribed once it has a publisher, with the QoS rosbag2
requests (reliable/transient-local only if every publisher offers it) and the publishers' offered
QoS profiles are stored in the bag. Messages are taken raw (serialized CDR) and written as they
are, stamped with the recorder's clock at reception (``use_sim_time`` follows ``/clock``).
Each subscription keeps ``record.queue_depth`` messages in DDS while the recorder is busy, and
after the executor hands over one message the recorder drains that topic's queue itself (up to
``record.drain_batch`` at a time), so a burst costs one executor turn per batch, not per message.

Every ``record.flush_period`` (config/bags.yaml) the pending mcap chunk is written and flushed to
the operating system, so a recorder killed even with SIGKILL leaves every message up to the last
flush; ``bag_play`` and ``bag_report`` recover such a bag (:func:`storage.recover_bag`).

SIGINT (Ctrl-C) or SIGTERM, or the end of ``--duration``, stops the recording: the messages
already delivered to the recorder's DDS queues are taken, then the last chunk, the mcap summary
and ``metadata.yaml`` are written, so the bag is complete. Exit status 0 with a final
"wrote N messages" line; 2 with one line on stderr when the output cannot be created; 1 with one
line on stderr and no "wrote" line when writing failed (disk full, file-size limit, I/O error).
"""
import argparse
import datetime
import importlib
import math
import signal
import sys
import time

from . import storage

PROG = 'bag_record'
# Topics --all leaves out (every node has them; name them in --topics to record them).
_ALL_EXCLUDED = ('/rosout', '/parameter_events')
# The longest timer period the options take [s] (31.7 years). rcl adds a timer's period to the
# clock's int64 nanoseconds since 1970 (1.8e18 now), so a period beyond ~7e9 s overflows: at
# --duration 9e9 the recorder's executor no longer woke, and SIGINT went unheard.
MAX_TIMER_PERIOD = 1e9


class OneLineParser(argparse.ArgumentParser):
    """argparse with its errors on one line (``PROG: error: ...``, no usage) and exit code 2."""

    def error(self, message):
        self.exit(2, '%s: error: %s\n' % (self.prog, message))


def finite_number(text):
    """An argparse type: a finite float (NaN and inf are refused here, with the option's name,
    before any range check could let them through or a timer or a clock choke on them)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError('must be a number, got %r' % text) from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError('must be a finite number, got %r' % text)
    return value


def python_message_class(msgtype):
    """The rclpy message class of ``pkg/msg/Name``, or ``None`` if it is not installed."""
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        return None
    try:
        module = importlib.import_module('%s.msg' % parts[0])
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        return None


def split_ros_args(argv):
    """Split a full argv into (the tool's own arguments, argv for ``rclpy.init``).

    ROS arguments are those between ``--ros-args`` and ``--`` (or the end). Unlike
    ``rclpy.utilities.remove_ros_args``, a bare ``OLD:=NEW`` outside ``--ros-args`` stays the
    tool's (rcl would take it for a deprecated remap rule and apply it to every node).
    """
    argv = list(argv)
    ours, ros = [], argv[:1]
    inside = False
    for item in argv[1:]:
        if item == '--ros-args':
            inside = True
            ros.append(item)
        elif inside and item == '--':
            inside = False
        elif inside:
            ros.append(item)
        else:
            ours.append(item)
    return ours, ros


def quiet_signal_handlers():
    """Replace SIGINT/SIGTERM's Python handlers by ones that only note the signal.

    rclpy's own handlers (installed by ``rclpy.init`` on top) shut the context down, which ends
    the spin, and then chain to these; so no KeyboardInterrupt can land half-way through a bag
    write or the final close. Returns ``(received_signals, restore)``.
    """
    received = []
    previous = {sig: signal.signal(sig, lambda signum, frame: received.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}

    def restore():
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return received, restore


def _fail(message):
    print('%s: error: %s' % (PROG, message), file=sys.stderr, flush=True)
    return 2


def _warn(message):
    print('%s: warning: %s' % (PROG, message), file=sys.stderr, flush=True)


def build_parser():
    parser = OneLineParser(
        prog=PROG, description='Record ROS 2 topics into a rosbag2 bag (mcap, version 9).')
    parser.add_argument('-o', '--output', metavar='DIR',
                        help='bag folder to create (default: rosbag2_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', default=None,
                        help='topics to record (default: %s)' % ' '.join(storage.DEFAULT_TOPICS))
    parser.add_argument('--all', action='store_true',
                        help='record every topic with a publisher (except %s)'
                        % ', '.join(_ALL_EXCLUDED))
    parser.add_argument('--duration', type=finite_number, metavar='S', default=None,
                        help='stop after S seconds (default: until Ctrl-C / SIGTERM)')
    parser.add_argument('--progress-period', type=finite_number, metavar='S', default=5.0,
                        help='print message counts every S seconds (0: never; default 5)')
    parser.add_argument('--poll-period', type=finite_number, metavar='S', default=0.25,
                        help=argparse.SUPPRESS)
    return parser


def _rmw_qos(profile):
    """A rclpy QoSProfile as the bag_io (rosbags) Qos that rosbag2 stores."""
    return storage.make_qos(
        int(profile.history), profile.depth, int(profile.reliability), int(profile.durability),
        profile.deadline.nanoseconds, profile.lifespan.nanoseconds, int(profile.liveliness),
        profile.liveliness_lease_duration.nanoseconds, profile.avoid_ros_namespace_conventions)


def _make_recorder_class():
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.task import Future

    class Recorder(Node):
        """Subscribes raw to the chosen topics as they appear and writes them to a BagWriter."""

        def __init__(self, writer, topics, record_all, duration, progress_period, poll_period):
            super().__init__('bag_record')
            settings = storage.load_bag_settings()['record']
            self._queue_depth = settings['queue_depth']
            self._drain_batch = settings['drain_batch']
            self.writer = writer
            self.failure = None   # one-line reason once writing failed
            self.record_all = record_all
            self.wanted = [self.resolve_topic_name(t) for t in (topics or [])]
            self.subscriptions_by_topic = {}
            self.skipped = set()
            self.done = Future()
            self.started = time.monotonic()
            self.poll_timer = self.create_timer(poll_period, self.poll_graph)
            self.flush_timer = self.create_timer(settings['flush_period'], self.flush)
            if progress_period and progress_period > 0:
                self.progress_timer = self.create_timer(progress_period, self.print_progress)
            if duration is not None:
                self.duration_timer = self.create_timer(duration, self.finish)
            what = 'all topics' if record_all else ' '.join(self.wanted)
            print('%s: recording %s into %s' % (PROG, what, writer.path), flush=True)
            self.poll_graph()

        def finish(self):
            if not self.done.done():
                self.done.set_result(True)

        def _request_qos(self, endpoints):
            # rosbag2's adapt_request_to_offers: reliable/transient-local only if all offer it.
            reliable = all(e.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for e in endpoints)
            latched = all(e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for e in endpoints)
            return QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=self._queue_depth,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                            else DurabilityPolicy.VOLATILE))

        def _candidates(self, names_and_types):
            if not self.record_all:
                return self.wanted
            return [name for name in sorted(names_and_types)
                    if name not in _ALL_EXCLUDED and '/_' not in name]

        def poll_graph(self):
            if not self.context.ok():
                return   # shutting down (a signal arrived)
            try:
                self._poll_graph()
            except Exception:  # noqa: BLE001 - the context died under us: not an error
                if self.context.ok():
                    raise

        def _poll_graph(self):
            names_and_types = dict(self.get_topic_names_and_types())
            for name in self._candidates(names_and_types):
                if name in self.subscriptions_by_topic or name in self.skipped:
                    continue
                if name not in names_and_types:
                    continue
                endpoints = self.get_publishers_info_by_topic(name)
                if not endpoints:
                    continue   # wait for a publisher: its offered QoS decides what we request
                types = sorted({e.topic_type for e in endpoints})
                msgtype = types[0]
                if len(types) > 1:
                    _warn('%s has publishers of several types (%s); recording %s'
                          % (name, ', '.join(types), msgtype))
                endpoints = [e for e in endpoints if e.topic_type == msgtype]
                self._subscribe(name, msgtype, endpoints)

        def _subscribe(self, name, msgtype, endpoints):
            msg_class = python_message_class(msgtype)
            if msg_class is None or msgtype not in storage.jazzy_typestore().fielddefs:
                self.skipped.add(name)
                _warn('skipping %s: message type %s is not available' % (name, msgtype))
                return
            self.writer.add_topic(name, msgtype, [_rmw_qos(e.qos_profile) for e in endpoints])
            self.subscriptions_by_topic[name] = self.create_subscription(
                msg_class, name, lambda data, topic=name: self.on_message(topic, data),
                self._request_qos(endpoints), raw=True)
            print('%s: subscribed to %s [%s]' % (PROG, name, msgtype), flush=True)

        def _fail(self, error):
            if self.failure is None:
                self.failure = str(error)
            self.finish()

        def _take_pending(self, topic, limit):
            """Write up to ``limit`` messages waiting in ``topic``'s DDS queue; how many were."""
            subscription = self.subscriptions_by_topic.get(topic)
            if subscription is None:
                return 0
            taken = 0
            with subscription.handle:
                while taken < limit:
                    message = subscription.handle.take_message(subscription.msg_type, True)
                    if message is None:
                        break
                    self.writer.write(topic, self.get_clock().now().nanoseconds, message[0])
                    taken += 1
            return taken

        def on_message(self, topic, data):
            if self.failure is not None:
                return
            try:
                self.writer.write(topic, self.get_clock().now().nanoseconds, data)
                self._take_pending(topic, self._drain_batch)
            except storage.BagError as error:
                self._fail(error)

        def drain(self, time_limit):
            """Take what DDS already delivered on every topic (at a clean stop), for at most
            ``time_limit`` seconds."""
            deadline = time.monotonic() + time_limit
            busy = True
            while busy and self.failure is None and time.monotonic() < deadline:
                busy = False
                for topic in list(self.subscriptions_by_topic):
                    try:
                        busy = self._take_pending(topic, self._drain_batch) > 0 or busy
                    except storage.BagError as error:
                        self._fail(error)
                    except ExternalShutdownException:
                        return

        def flush(self):
            if self.failure is not None:
                return
            try:
                self.writer.flush()
            except storage.BagError as error:
                self._fail(error)

        def print_progress(self):
            counts = self.writer.counts
            detail = ', '.join('%s %d' % (t, counts[t]) for t in sorted(counts)) or 'no topics yet'
            print('%s: %.1f s, %d messages (%s)' % (
                PROG, time.monotonic() - self.started, self.writer.message_count, detail),
                flush=True)

    return Recorder


def main(args=None):
    """Entry point; ``args`` is a full argv (program name first) as for ``rclpy.init``."""
    own_args, ros_args = split_ros_args(sys.argv if args is None else args)
    options = build_parser().parse_args(own_args)
    for name, value, low in (('duration', options.duration, 0.0),
                             ('progress-period', options.progress_period, None),
                             ('poll-period', options.poll_period, 0.0)):
        if value is None:
            continue
        if low is None and value < 0:
            return _fail('--%s must be >= 0 s (0: never), got %g' % (name, value))
        if low is not None and not value > low:
            return _fail('--%s must be > 0 s, got %g' % (name, value))
        if value > MAX_TIMER_PERIOD:
            return _fail('--%s must be at most %g s, got %g' % (
                name, MAX_TIMER_PERIOD, value))
    if options.all and options.topics:
        return _fail('give either --all or --topics, not both')
    topics = None if options.all else (options.topics or list(storage.DEFAULT_TOPICS))
    output = options.output or datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    try:
        writer = storage.BagWriter(output)
    except storage.BagError as error:
        return _fail(str(error))

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    node = None
    stops = []

    def on_signal(signum, frame):
        # Our own handler (rclpy's would shut the context down, and with it the final take of
        # what DDS already delivered): note the stop, end the spin.
        stops.append(signum)
        if node is not None:
            node.finish()
    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    failure = None
    completed = False
    try:
        rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
        node = _make_recorder_class()(writer, topics, options.all, options.duration,
                                      options.progress_period, options.poll_period)
        try:
            if not stops:
                rclpy.spin_until_future_complete(node, node.done)
            node.drain(storage.load_bag_settings()['record']['stop_take_time'])
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:  # noqa: BLE001 - a callback hit the context being shut down
            if rclpy.ok():
                raise
        failure = node.failure
        completed = True
    finally:
        try:
            writer.close()
        except storage.BagError as error:
            failure = failure or str(error)
        if completed and failure is None:
            counts = writer.counts
            print('%s: wrote %d messages to %s (%s)' % (
                PROG, writer.message_count, writer.path,
                ', '.join('%s %d' % (t, counts[t]) for t in sorted(counts)) or 'no topics'),
                flush=True)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if failure is not None:
        print('%s: error: recording failed, the bag is incomplete: %s' % (PROG, failure),
              file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
