"""bag_play: replay a bag over ROS 2 with its original timing, publishing the recorded bytes.

    bag_play BAG [--rate R] [--loop] [--start-offset S] [--topics T ...] [--remap OLD:=NEW ...]
                 [--clock [HZ]] [--wait-for-subscribers S] [--no-verify] [--ros-args ...]

BAG is a rosbag2 folder (mcap or sqlite3, metadata versions 1-9, e.g. the real Neato bags), a
bare ``.mcap``/``.db3`` file or a ROS 1 ``.bag`` (converted to CDR when the Jazzy type has the
same wire format). Messages are published raw (serialized CDR as stored) at their recorded
receive times, scaled by ``--rate``. Each topic is offered the QoS its recorded publishers
offered (reliability and durability, e.g. transient-local for ``path``), otherwise reliable +
volatile (:func:`robust_tracker.bags.storage.playback_qos`). Topics whose message type is unknown to
the typestore or not installed for rclpy (e.g. ``neato2_interfaces/msg/Accel``) are skipped
with one warning line.

``--clock`` publishes ``/clock`` (rosgraph_msgs/Clock) with the bag time at HZ (default 40), so
nodes with ``use_sim_time`` follow the bag. Before the first message the player waits up to
``--wait-for-subscribers`` seconds until every subscriber in the graph is matched (and at least
one is), then starts. The whole bag is read once before anything is published, so a truncated or
corrupted bag fails up front (``--no-verify`` skips that pass). An unfinished recording (a
``bag_record`` killed before it wrote ``metadata.yaml``) is recovered first, in place, with one
warning line (:func:`robust_tracker.bags.storage.recover_bag`). Exit status 0 (also when stopped
by SIGINT/SIGTERM), or 2 with one line on stderr for an unusable bag or option.
"""
import sys
import threading
import time

from . import storage
from .record import (OneLineParser, finite_number, python_message_class, quiet_signal_handlers,
                     split_ros_args)

PROG = 'bag_play'
CLOCK_TOPIC = '/clock'


def _fail(message):
    print('%s: error: %s' % (PROG, message), file=sys.stderr, flush=True)
    return 2


def _warn(message):
    print('%s: warning: %s' % (PROG, message), file=sys.stderr, flush=True)


def _absolute(name):
    return name if name.startswith('/') else '/' + name


def parse_remaps(items):
    """``['old:=new', ...]`` as ``{'/old': '/new'}``; raises ValueError on a malformed item."""
    remaps = {}
    for item in items or ():
        old, sep, new = item.partition(':=')
        if not sep or not old.strip() or not new.strip():
            raise ValueError('--remap expects OLD:=NEW, got %r' % item)
        remaps[_absolute(old.strip())] = _absolute(new.strip())
    return remaps


def build_parser():
    parser = OneLineParser(
        prog=PROG, description='Replay a rosbag2 (or ROS 1) bag over ROS 2 with its original timing.')
    parser.add_argument('bag', help='rosbag2 folder, .mcap/.db3 file or ROS 1 .bag')
    parser.add_argument('--rate', type=finite_number, default=1.0, metavar='R',
                        help='playback speed factor (default 1.0)')
    parser.add_argument('--loop', action='store_true', help='replay until interrupted')
    parser.add_argument('--start-offset', type=finite_number, default=0.0, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', default=None,
                        help='replay only these topics (default: all)')
    parser.add_argument('--remap', nargs='+', action='extend', default=[], metavar='OLD:=NEW',
                        help='publish topic OLD as NEW')
    parser.add_argument('--clock', nargs='?', type=finite_number, const=40.0, default=None, metavar='HZ',
                        help='publish /clock with the bag time at HZ (default 40 when given)')
    parser.add_argument('--no-verify', action='store_true',
                        help='start without reading the whole bag first (a corrupted bag then '
                        'fails mid-play)')
    parser.add_argument('--wait-for-subscribers', type=finite_number, default=1.0, metavar='S',
                        help='wait up to S seconds for subscribers to match before starting '
                        '(default 1.0; 0: start at once)')
    return parser


class _Selection:
    """The topics to replay: name in the bag, name to publish on, rclpy class and QoS."""

    def __init__(self, reader, topics, remaps, clock):
        self.entries = []
        self.missing = []
        skipped = []
        available = reader.topics
        if topics is not None:
            wanted = [_absolute(t) for t in topics]
            self.missing = [t for t in wanted if t not in available]
            names = [t for t in wanted if t in available]
        else:
            names = sorted(available)
        for name in names:
            info = available[name]
            if clock is not None and name == CLOCK_TOPIC:
                continue   # our own /clock replaces the recorded one
            msg_class = python_message_class(info.msgtype) if info.decodable else None
            if msg_class is None:
                skipped.append('%s (%s)' % (name, info.msgtype))
                continue
            self.entries.append((name, remaps.get(name, name), msg_class,
                                 storage.playback_qos(info.qos)))
        self.skipped = skipped

    @property
    def bag_topics(self):
        return [entry[0] for entry in self.entries]


def _make_player_class():
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock

    def to_rclpy(qos):
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=qos.depth,
            reliability=(ReliabilityPolicy.BEST_EFFORT if qos.reliability == 'best_effort'
                         else ReliabilityPolicy.RELIABLE),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.durability == 'transient_local'
                        else DurabilityPolicy.VOLATILE))

    class Player(Node):
        """Publishes the selected topics from a playback thread; ``done`` completes at the end."""

        def __init__(self, reader, selection, options):
            super().__init__('bag_play')
            self._settings = storage.load_bag_settings()['play']
            self.reader = reader
            self.options = options
            self.publishers_by_topic = {}
            for bag_name, out_name, msg_class, qos in selection.entries:
                self.publishers_by_topic[bag_name] = self.create_publisher(
                    msg_class, out_name, to_rclpy(qos))
            self.clock_publisher = None
            if options.clock is not None:
                self.clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, 10)
            self.done = Future()
            self.error = None
            self.published = 0
            self._stop = threading.Event()
            self._thread = threading.Thread(target=self._run, name='bag_play', daemon=True)
            self._thread.start()

        # -- playback thread ---------------------------------------------------------------
        def _run(self):
            try:
                self._wait_for_subscribers()
                while not self._stop.is_set():
                    self._play_once()
                    if not self.options.loop:
                        break
            except storage.BagError as error:
                self.error = str(error)
            except Exception as error:  # noqa: BLE001
                if not self._stop.is_set() and self.context.ok():   # not just shutting down
                    self.error = '%s: %s' % (type(error).__name__, error)
            finally:
                if not self.done.done():
                    self.done.set_result(True)

        def _all_publishers(self):
            pubs = list(self.publishers_by_topic.values())
            if self.clock_publisher is not None:
                pubs.append(self.clock_publisher)
            return pubs

        def _wait_for_subscribers(self):
            timeout = self.options.wait_for_subscribers
            if not timeout or timeout <= 0:
                return
            deadline = time.monotonic() + timeout
            last, since = None, None
            while not self._stop.is_set() and time.monotonic() < deadline:
                pubs = self._all_publishers()
                matched = tuple(p.get_subscription_count() for p in pubs)
                in_graph = tuple(self.count_subscribers(p.topic_name) for p in pubs)
                if sum(matched) > 0 and all(m >= g for m, g in zip(matched, in_graph)):
                    now = time.monotonic()
                    if matched != last:
                        last, since = matched, now
                    elif now - since >= self._settings['settle_time']:
                        return
                else:
                    last, since = None, None
                self._stop.wait(0.05)

        def _publish_clock(self, bag_ns):
            message = Clock()
            message.clock.sec, message.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
            self.clock_publisher.publish(message)

        def _play_once(self):
            rate = self.options.rate
            start_ns = self.reader.start_ns + int(self.options.start_offset * 1e9)
            clock_period = (1.0 / self.options.clock) if self.clock_publisher is not None else None
            wall_start = time.monotonic()
            next_clock = wall_start
            for topic, stamp, data in self.reader.messages(
                    self.publishers_by_topic, start_ns=start_ns):
                target = wall_start + (stamp - start_ns) * 1e-9 / rate
                while True:
                    now = time.monotonic()
                    if clock_period is not None and now >= next_clock:
                        self._publish_clock(start_ns + (now - wall_start) * rate * 1e9)
                        next_clock = now + clock_period
                    if now >= target or self._stop.is_set():
                        break
                    wait = target - now
                    if clock_period is not None:
                        wait = min(wait, max(next_clock - now, 0.0))
                    self._stop.wait(min(wait, threading.TIMEOUT_MAX))   # a tiny --rate
                if self._stop.is_set():
                    return
                self.publishers_by_topic[topic].publish(data)
                self.published += 1

        # -- main thread ---------------------------------------------------------------------
        def stop(self):
            self._stop.set()
            self._thread.join(timeout=self._settings['stop_timeout'])

        def wait_for_acks(self):
            deadline = time.monotonic() + self._settings['ack_timeout']
            for publisher in self._all_publishers():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))

    return Player


def main(args=None):
    """Entry point; ``args`` is a full argv (program name first) as for ``rclpy.init``."""
    own_args, ros_args = split_ros_args(sys.argv if args is None else args)
    options = build_parser().parse_args(own_args)
    if not options.rate > 0:
        return _fail('--rate must be > 0')
    if options.start_offset < 0:
        return _fail('--start-offset must be >= 0 s')
    if options.clock is not None and not options.clock > 0:
        return _fail('--clock rate must be > 0 Hz')
    if options.wait_for_subscribers < 0:
        return _fail('--wait-for-subscribers must be >= 0 s (0: start at once)')
    try:
        remaps = parse_remaps(options.remap)
    except ValueError as error:
        return _fail(str(error))

    try:
        reader = storage.open_bag(options.bag)
    except storage.BagError as error:
        return _fail(str(error))
    if reader.recovered is not None:
        _warn(reader.recovered.describe())
    try:
        if options.start_offset > reader.duration_s:
            return _fail('--start-offset %g s lies beyond the end of %s (%.3f s long)' % (
                options.start_offset, options.bag, reader.duration_s))
        selection = _Selection(reader, options.topics, remaps, options.clock)
        if not selection.entries:
            reasons = []
            if selection.missing:
                reasons.append('not in the bag: ' + ', '.join(selection.missing))
            if selection.skipped:
                reasons.append('message type unknown or not installed: '
                               + ', '.join(selection.skipped))
            return _fail('%s: nothing to play (%s)' % (
                options.bag, '; '.join(reasons) or 'the bag has no topics'))
        if selection.missing:
            _warn('not in the bag, ignored: %s' % ', '.join(selection.missing))
        if selection.skipped:
            _warn('skipping %d topic(s) whose message type is unknown or not installed: %s'
                  % (len(selection.skipped), ', '.join(selection.skipped)))
        if not options.no_verify:
            reader.verify(selection.bag_topics)   # a corrupted bag fails here, before any ROS
        print('%s: playing %s (%.1f s, %s) at rate %g%s' % (
            PROG, options.bag, reader.duration_s, ' '.join(selection.bag_topics), options.rate,
            ', looping' if options.loop else ''), flush=True)

        stop_requests, restore_signals = quiet_signal_handlers()
        import rclpy
        from rclpy.executors import ExternalShutdownException
        rclpy.init(args=ros_args)
        node = _make_player_class()(reader, selection, options)
        interrupted = False
        try:
            if stop_requests:
                interrupted = True
            else:
                rclpy.spin_until_future_complete(node, node.done)
        except (KeyboardInterrupt, ExternalShutdownException):
            interrupted = True
        except Exception:  # noqa: BLE001 - something hit the context being shut down
            if rclpy.ok():
                raise
            interrupted = True
        finally:
            node.stop()
            if not interrupted and rclpy.ok():
                node.wait_for_acks()
            published = node.published
            error = node.error
            node.destroy_node()
            rclpy.try_shutdown()
            restore_signals()
        if error:
            return _fail(error)
        print('%s: published %d messages' % (PROG, published), flush=True)
        return 0
    except storage.BagError as error:
        return _fail(str(error))
    finally:
        reader.close()


if __name__ == '__main__':
    sys.exit(main())
