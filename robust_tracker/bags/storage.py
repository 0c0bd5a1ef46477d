"""Reading and writing rosbag2 bags without ROS (pure Python, through ``rosbags``).

This is the core behind ``bag_record``, ``bag_play`` and ``bag_report``; it imports no rclpy.

* :class:`BagReader` opens a bag and validates it up front: a rosbag2 directory (``metadata.yaml``
  version 1-9, storage ``mcap`` or ``sqlite3``), a bare ``.mcap``/``.db3`` file, or a ROS 1
  ``.bag`` file. It lists topics with their types, counts and recorded offered QoS, yields messages
  as serialized CDR bytes (ROS 1 messages are converted to CDR on the fly when the ROS 2 Jazzy
  type has the same wire format) and deserializes them with the bag's own definitions, falling
  back to the Jazzy typestore.
* :class:`BagWriter` writes an mcap bag with metadata version 9, Jazzy message definitions and the
  publishers' offered QoS profiles serialized as rosbag2 Jazzy does (a YAML list with lower-case
  policy names, durations as ``sec``/``nsec``; infinity is ``9223372036 s 854775807 ns``).
* Every failure to open, read or write a bag (missing path, unreadable or malformed
  ``metadata.yaml``, truncated or corrupted storage, unknown message type) raises
  :class:`BagError` with a one-line message naming the bag.
"""
import os
from dataclasses import dataclass
from io import StringIO
from pathlib import Path

from rosbags.interfaces import (
    ConnectionExtRosbag1,
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from ..config import config_path, load_yaml, require, require_section

#: Topics ``bag_record`` records by default (relative: resolved in the recorder's namespace).
DEFAULT_TOPICS = ('odom', 'cmd_vel', 'path', 'scan', 'tracking_error')

#: rmw's RMW_DURATION_INFINITE as (sec, nsec), what rosbag2 writes for an infinite duration.
INFINITE_TIME = (9223372036, 854775807)
_INFINITE_NS = 2 ** 63 - 1
# Values that older RMW implementations returned for "infinite" (rosbag2 treats them as infinite).
_LEGACY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF), (9223372036, 854775807)}

#: Depth given to playback publishers whose recorded QoS has no usable depth.


def load_bag_settings(path=None):
    """``config/bags.yaml``: the bag tools' queue depths [messages] and waits [s], validated."""
    path = path or config_path('bags.yaml')
    section = require_section(load_yaml(path), 'bags', path)
    return {
        'record': {'queue_depth': require(section, 'record.queue_depth', path, kind=int,
                                          minimum=1)},
        'play': {'settle_time': require(section, 'play.settle_time', path, minimum=0.0),
                 'ack_timeout': require(section, 'play.ack_timeout', path, minimum=0.0),
                 'stop_timeout': require(section, 'play.stop_timeout', path, positive=True),
                 'volatile_depth': require(section, 'play.volatile_depth', path, kind=int,
                                           minimum=1)}}


class BagError(ValueError):
    """A bag cannot be opened, read or written; the message names the bag and the reason."""


_TYPESTORE = None


def jazzy_typestore():
    """The ROS 2 Jazzy typestore of ``rosbags`` (created once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _reason(error):
    text = ' '.join(str(error).split()) or type(error).__name__
    return text.rstrip('.')


# --------------------------------------------------------------------------------------------
# QoS
# --------------------------------------------------------------------------------------------

def _enum(cls, value, unknown):
    try:
        return cls(int(value))
    except (TypeError, ValueError):
        pass
    try:
        return cls.__members__[str(value).upper()]
    except KeyError:
        return unknown


def _qos_time(value):
    """A QoS duration given as nanoseconds, a (sec, nsec) pair or a QosTime, as a QosTime."""
    if isinstance(value, QosTime):
        return value
    if isinstance(value, (tuple, list)):
        sec, nsec = (int(v) for v in value)
        return QosTime(sec, nsec)
    nanoseconds = int(value)
    if nanoseconds >= _INFINITE_NS:
        return QosTime(*INFINITE_TIME)
    return QosTime(nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)


def make_qos(history, depth, reliability, durability, deadline=0, lifespan=0,
             liveliness=0, liveliness_lease_duration=0, avoid_ros_namespace_conventions=False):
    """A rosbags :class:`Qos` from rmw policy values (ints or names) and durations.

    Policies may be given as their rmw enum values (``rclpy.qos`` uses the same numbers) or as
    names (``'keep_last'``, ``'reliable'``, ``'transient_local'``...). Durations are nanoseconds,
    ``(sec, nsec)`` pairs or :class:`QosTime`; ``2**63 - 1`` ns is written as rmw's infinity.
    """
    return Qos(
        _enum(QosHistory, history, QosHistory.UNKNOWN),
        max(0, int(depth)),
        _enum(QosReliability, reliability, QosReliability.UNKNOWN),
        _enum(QosDurability, durability, QosDurability.UNKNOWN),
        _qos_time(deadline),
        _qos_time(lifespan),
        _enum(QosLiveliness, liveliness, QosLiveliness.UNKNOWN),
        _qos_time(liveliness_lease_duration),
        bool(avoid_ros_namespace_conventions),
    )


def dump_qos_profiles(profiles, version=9):
    """The ``offered_qos_profiles`` string rosbag2 stores for ``profiles`` (mcap channel metadata).

    Version 9 (Jazzy) writes policy names (``keep_last``, ``reliable``...), older versions their
    integer values; an empty list is the empty string.
    """
    from rosbags.rosbag2.metadata import dump_qos_v8, dump_qos_v9
    from ruamel.yaml import YAML
    profiles = list(profiles)
    if version < 9:
        return dump_qos_v8(profiles)
    if not profiles:
        return ''
    stream = StringIO()
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    yaml.dump(dump_qos_v9(profiles), stream)
    return stream.getvalue().strip()


def parse_qos_profiles(text):
    """Inverse of :func:`dump_qos_profiles` (accepts the v4-v8 integer and the v9 name form)."""
    from rosbags.rosbag2.errors import ReaderError
    from rosbags.rosbag2.metadata import parse_qos
    try:
        return parse_qos(text)
    except (ReaderError, KeyError, TypeError, AttributeError) as error:
        raise BagError('offered_qos_profiles: cannot parse (%s)' % _reason(error)) from None


@dataclass(frozen=True)
class PlaybackQos:
    """The QoS a player offers for one topic (policy names as in ``rclpy.qos``)."""

    reliability: str   # 'reliable' or 'best_effort'
    durability: str    # 'volatile' or 'transient_local'
    depth: int         # keep-last depth


def playback_qos(profiles, default_depth=None):
    """The QoS to replay a topic with, from its recorded offered profiles.

    Follows rosbag2's ``adapt_offer_to_recorded_offers``: when every recorded publisher offered
    the same reliability and durability, offer that; with no profile, mixed profiles or
    unknown/system-default values fall back to reliable + volatile. Transient-local topics keep
    their recorded depth (what a late subscriber gets); others use ``default_depth`` so a fast
    replay is not thinned by a shallow history. Deadline, lifespan and liveliness are not replayed.
    """
    reliability, durability, depth = 'reliable', 'volatile', 0
    profiles = list(profiles)
    if profiles:
        reliabilities = {p.reliability for p in profiles}
        durabilities = {p.durability for p in profiles}
        if len(reliabilities) == 1 and len(durabilities) == 1:
            if profiles[0].reliability == QosReliability.BEST_EFFORT:
                reliability = 'best_effort'
            if profiles[0].durability == QosDurability.TRANSIENT_LOCAL:
                durability = 'transient_local'
                if profiles[0].history == QosHistory.KEEP_LAST:
                    depth = max(p.depth for p in profiles)
    if depth <= 0:
        if default_depth is None:
            default_depth = load_bag_settings()['play']['volatile_depth']
        depth = int(default_depth) if durability == 'volatile' else 1
    return PlaybackQos(reliability, durability, depth)


def _is_latched(profiles):
    return any(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: name, type, message count and the publishers' offered QoS."""

    name: str
    msgtype: str
    count: int
    qos: tuple
    decodable: bool   # the type's definition is known (from the bag or the Jazzy typestore)

    @property
    def latched(self):
        """True when a recorded publisher offered transient-local durability."""
        return _is_latched(self.qos)


class BagReader:
    """An open bag (use as a context manager, or call :meth:`close`).

    ``path`` is a rosbag2 directory, a ``.mcap`` or ``.db3`` file, or a ROS 1 ``.bag`` file. The
    constructor validates the bag (metadata, storage headers and indexes) and raises
    :class:`BagError` if it cannot be read; :meth:`verify` additionally reads every message.
    """

    def __init__(self, path):
        self.path = Path(os.fspath(path))
        self.is_ros1 = False
        self.version = None
        self.storage = None
        self._reader = None
        self._check_path()
        self._open()

    # -- opening -----------------------------------------------------------------------------
    def _fail(self, reason):
        return BagError('%s: %s' % (self.path, reason))

    def _check_path(self):
        path = self.path
        if not path.exists():
            raise self._fail('no such bag (file or directory not found)')
        if path.is_dir():
            metadata = path / 'metadata.yaml'
            if not metadata.is_file():
                raise self._fail('not a rosbag2 bag: no metadata.yaml (a recording that was '
                                 'not closed cleanly, or the wrong folder)')
            if not os.access(metadata, os.R_OK):
                raise self._fail('metadata.yaml is not readable (permission denied)')
            self._read_metadata(metadata)
        elif path.suffix == '.bag':
            self.is_ros1 = True
            self.storage = 'ros1'
        elif path.suffix == '.mcap':
            self.storage = 'mcap'
        elif path.suffix == '.db3':
            self.storage = 'sqlite3'
        else:
            raise self._fail('unrecognised bag format (expected a rosbag2 folder, .mcap, .db3 '
                             'or a ROS 1 .bag)')

    def _read_metadata(self, metadata):
        from ruamel.yaml import YAML
        from ruamel.yaml.error import YAMLError
        try:
            data = YAML(typ='safe').load(metadata.read_bytes().decode('utf-8'))
        except (OSError, UnicodeDecodeError) as error:
            raise self._fail('metadata.yaml is unreadable (%s)' % _reason(error)) from None
        except YAMLError as error:
            mark = getattr(error, 'problem_mark', None)
            where = ' at line %d' % (mark.line + 1) if mark is not None else ''
            raise self._fail('metadata.yaml is malformed YAML%s' % where) from None
        info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
        if not isinstance(info, dict):
            raise self._fail('metadata.yaml has no rosbag2_bagfile_information section')
        version = info.get('version')
        if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= 9:
            raise self._fail('metadata.yaml: unsupported rosbag2 version %r (expected 1-9)'
                             % (version,))
        self.version = version
        storage = info.get('storage_identifier')
        if storage not in ('mcap', 'sqlite3'):
            raise self._fail('metadata.yaml: unsupported storage %r (expected mcap or sqlite3)'
                             % (storage,))
        self.storage = storage
        files = info.get('relative_file_paths')
        if not isinstance(files, list) or not files:
            raise self._fail('metadata.yaml: no relative_file_paths')
        for name in files:
            target = self.path / Path(str(name)).name
            if not target.is_file():
                raise self._fail('storage file %s listed in metadata.yaml is missing' % target.name)
            if target.stat().st_size == 0:
                raise self._fail('storage file %s is empty (truncated recording)' % target.name)

    def _open(self):
        from rosbags.highlevel import AnyReader
        try:
            reader = AnyReader([self.path], default_typestore=jazzy_typestore())
            reader.open()
        except PermissionError:
            raise self._fail('permission denied') from None
        except FileNotFoundError as error:
            raise self._fail('missing file (%s)' % _reason(error)) from None
        except Exception as error:  # noqa: BLE001 - any reader failure is a bad bag
            raise self._fail('cannot open bag: %s' % _reason(error)) from None
        self._reader = reader
        self.is_ros1 = not reader.is2
        self._topics = self._collect_topics()
        self._converters = {}

    def _collect_topics(self):
        topics = {}
        for name, info in self._reader.topics.items():
            connections = info.connections
            msgtype = info.msgtype or connections[0].msgtype
            qos = []
            for connection in connections:
                ext = connection.ext
                if isinstance(ext, ConnectionExtRosbag2):
                    qos.extend(ext.offered_qos_profiles)
                elif isinstance(ext, ConnectionExtRosbag1) and ext.latching:
                    from rosbags.convert.converter import LATCH
                    qos.extend(LATCH)
            topics[name] = TopicInfo(name, msgtype, int(info.msgcount), tuple(qos),
                                     self._decodable(msgtype))
        return topics

    def _decodable(self, msgtype):
        if self.is_ros1:
            return self._ros1_convertible(msgtype)
        return msgtype in self._reader.typestore.fielddefs or msgtype in jazzy_typestore().fielddefs

    def _ros1_convertible(self, msgtype):
        from rosbags.convert.converter import is_same_wireformat
        jazzy = jazzy_typestore()
        if msgtype not in jazzy.fielddefs or msgtype not in self._reader.typestore.fielddefs:
            return False
        try:
            return is_same_wireformat(self._reader.typestore, jazzy, msgtype, msgtype)
        except KeyError:
            return False

    # -- properties --------------------------------------------------------------------------
    def _check_open(self):
        if self._reader is None:
            raise self._fail('bag is closed')

    @property
    def topics(self):
        """``{topic name: TopicInfo}`` of every topic in the bag."""
        self._check_open()
        return dict(self._topics)

    @property
    def start_ns(self):
        """Time stamp [ns] of the earliest message (0 for an empty bag)."""
        self._check_open()
        return self._reader.start_time if self.message_count else 0

    @property
    def end_ns(self):
        """Time stamp [ns] of the latest message (0 for an empty bag)."""
        self._check_open()
        return max(self._reader.end_time - 1, 0) if self.message_count else 0

    @property
    def duration_s(self):
        """Span between the first and the last message [s]."""
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def message_count(self):
        """Total number of messages according to the bag's index."""
        self._check_open()
        return int(self._reader.message_count)

    def describe(self):
        """A short human-readable summary (storage, version, duration, topics)."""
        lines = ['%s: %s%s, %.2f s, %d messages' % (
            self.path, self.storage, '' if self.version is None else ' v%d' % self.version,
            self.duration_s, self.message_count)]
        for info in sorted(self._topics.values(), key=lambda t: t.name):
            lines.append('  %-28s %-36s %6d%s%s' % (
                info.name, info.msgtype, info.count, '  latched' if info.latched else '',
                '' if info.decodable else '  (unknown type)'))
        return '\n'.join(lines)

    # -- messages ----------------------------------------------------------------------------
    def _connections(self, topics):
        if topics is None:
            return [c for c in self._reader.connections]
        wanted = set(topics)
        unknown = wanted - set(self._topics)
        if unknown:
            raise self._fail('no topic %s in bag' % ', '.join(sorted(unknown)))
        return [c for c in self._reader.connections if c.topic in wanted]

    def _converter(self, msgtype):
        if msgtype not in self._converters:
            if not self._ros1_convertible(msgtype):
                self._converters[msgtype] = None
            else:
                jazzy = jazzy_typestore()
                self._converters[msgtype] = (
                    lambda raw, _t=msgtype: bytes(jazzy.ros1_to_cdr(raw, _t)))
        return self._converters[msgtype]

    def messages(self, topics=None, start_ns=None, stop_ns=None):
        """Yield ``(topic, timestamp_ns, cdr_bytes)`` in time order.

        ``topics`` limits the output to those topic names; ``start_ns``/``stop_ns`` bound the
        receive time stamps (``start <= t < stop``). ROS 1 messages are converted to CDR; topics
        whose ROS 1 type cannot be converted are left out (check ``TopicInfo.decodable``).
        Raises :class:`BagError` if the storage turns out to be corrupted while reading.
        """
        self._check_open()
        connections = self._connections(topics)
        if self.is_ros1:
            connections = [c for c in connections if self._converter(c.msgtype) is not None]
        if not connections:
            return
        try:
            for connection, timestamp, raw in self._reader.messages(
                    connections=connections, start=start_ns, stop=stop_ns):
                if self.is_ros1:
                    data = self._converter(connection.msgtype)(raw)
                else:
                    data = raw if isinstance(raw, bytes) else bytes(raw)
                yield connection.topic, int(timestamp), data
        except BagError:
            raise
        except Exception as error:  # noqa: BLE001 - storage-level failure: corrupted bag
            raise self._fail('corrupted or truncated bag (%s)' % _reason(error)) from None

    def deserialize(self, msgtype, data):
        """Decode CDR ``data`` of ``msgtype`` (bag definitions first, then Jazzy's)."""
        store = self._reader.typestore
        if self.is_ros1 or msgtype not in store.fielddefs:
            store = jazzy_typestore()
        if msgtype not in store.fielddefs:
            raise BagError('%s: message type %s is unknown (no definition in the bag or the '
                           'ROS 2 Jazzy typestore)' % (self.path, msgtype))
        try:
            return store.deserialize_cdr(data, msgtype)
        except Exception as error:  # noqa: BLE001 - undecodable bytes: corrupted message
            raise self._fail('cannot decode a %s message (%s)' % (msgtype, _reason(error))) from None

    def decoded(self, topics=None, start_ns=None, stop_ns=None):
        """Yield ``(topic, timestamp_ns, message)`` like :meth:`messages`, deserialized."""
        types = {name: info.msgtype for name, info in self._topics.items()}
        for topic, timestamp, data in self.messages(topics, start_ns, stop_ns):
            yield topic, timestamp, self.deserialize(types[topic], data)

    def verify(self, topics=None):
        """Read every message once (raising :class:`BagError` on corruption); return the counts."""
        counts = {}
        for topic, _, _ in self.messages(topics):
            counts[topic] = counts.get(topic, 0) + 1
        return counts

    def close(self):
        """Close the storage files (idempotent)."""
        reader, self._reader = self._reader, None
        if reader is not None:
            try:
                reader.close()
            except Exception:  # noqa: BLE001 - closing a broken bag must not mask the real error
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def open_bag(path):
    """Open and validate the bag at ``path`` (see :class:`BagReader`)."""
    return BagReader(path)


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------

class BagWriter:
    """Write a rosbag2 bag: mcap storage, metadata version 9, Jazzy message definitions.

    Add each topic once with :meth:`add_topic` (type and offered QoS profiles), then
    :meth:`write` serialized CDR messages with their receive time. :meth:`close` flushes the
    pending chunk and writes the mcap summary and ``metadata.yaml``; until then the bag is not
    readable, so always close (the class is a context manager).
    """

    def __init__(self, path, storage='mcap', version=9):
        from rosbags.rosbag2 import StoragePlugin, Writer
        self.path = Path(os.fspath(path))
        if self.path.exists():
            raise BagError('%s: already exists, not overwriting' % self.path)
        parent = self.path.parent
        if not parent.is_dir():
            raise BagError('%s: parent folder %s does not exist' % (self.path, parent))
        plugins = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
        if storage not in plugins:
            raise BagError('%s: unsupported storage %r (mcap or sqlite3)' % (self.path, storage))
        if version not in (8, 9):
            raise BagError('%s: can only write rosbag2 version 8 or 9, not %r' % (self.path, version))
        self._writer = Writer(self.path, version=version, storage_plugin=plugins[storage])
        try:
            self._writer.open()
        except Exception as error:  # noqa: BLE001
            raise BagError('%s: cannot create bag (%s)' % (self.path, _reason(error))) from None
        self._connections = {}
        self._counts = {}
        self.closed = False

    @property
    def topics(self):
        """Topic names added so far."""
        return list(self._connections)

    @property
    def counts(self):
        """``{topic: messages written}``."""
        return dict(self._counts)

    @property
    def message_count(self):
        return sum(self._counts.values())

    def add_topic(self, name, msgtype, qos=()):
        """Register ``name`` with ``msgtype`` and the publishers' offered QoS profiles."""
        if self.closed:
            raise BagError('%s: bag already closed' % self.path)
        if name in self._connections:
            raise BagError('%s: topic %s added twice' % (self.path, name))
        store = jazzy_typestore()
        if msgtype not in store.fielddefs:
            raise BagError('%s: message type %s of %s is unknown to the ROS 2 Jazzy typestore'
                           % (self.path, msgtype, name))
        self._connections[name] = self._writer.add_connection(
            name, msgtype, typestore=store, offered_qos_profiles=list(qos))
        self._counts[name] = 0

    def write(self, topic, timestamp_ns, data):
        """Append one serialized CDR message of ``topic`` received at ``timestamp_ns``."""
        try:
            connection = self._connections[topic]
        except KeyError:
            raise BagError('%s: topic %s was not added' % (self.path, topic)) from None
        self._writer.write(connection, int(timestamp_ns), data)
        self._counts[topic] += 1

    def close(self):
        """Flush and finalise the bag (storage summary and metadata.yaml). Idempotent."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.close()
        except Exception as error:  # noqa: BLE001
            raise BagError('%s: cannot finish bag (%s)' % (self.path, _reason(error))) from None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
