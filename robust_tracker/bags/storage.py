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
  :meth:`BagWriter.flush` hands the pending chunk to the OS (``bag_record`` calls it every
  ``record.flush_period``); a failed write raises and keeps raising, so a bag that hit a full
  disk is never reported finished.
* :func:`recover_bag` reindexes, in place, the mcap of a recording that never closed (SIGKILL,
  a crash: no ``metadata.yaml``); :class:`BagReader` does it when it opens such a folder.
* Every failure to open, read or write a bag (missing path, unreadable or malformed
  ``metadata.yaml``, truncated or corrupted storage, unknown message type, a full disk) raises
  :class:`BagError` with a one-line message naming the bag.
"""
import fcntl
import os
import struct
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


def load_bag_settings(path=None):
    """``config/bags.yaml``: the bag tools' queue depths [messages] and waits [s], validated."""
    path = path or config_path('bags.yaml')
    section = require_section(load_yaml(path), 'bags', path)
    return {
        'record': {'queue_depth': require(section, 'record.queue_depth', path, kind=int,
                                          minimum=1),
                   'flush_period': require(section, 'record.flush_period', path, positive=True),
                   'drain_batch': require(section, 'record.drain_batch', path, kind=int,
                                          minimum=1),
                   'stop_take_time': require(section, 'record.stop_take_time', path,
                                             minimum=0.0)},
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
        self.recovered = None    # a Recovery when the bag was an unfinished recording, repaired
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
            if not metadata.is_file() and unfinished_recording(path) is not None:
                self.recovered = recover_bag(path)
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
    :meth:`write` serialized CDR messages with their receive time. :meth:`flush` closes the
    pending mcap chunk and hands it to the operating system: a writer killed afterwards (even by
    SIGKILL) leaves a storage file that :func:`recover_bag` makes readable with everything up to
    that flush. :meth:`close` writes the last chunk, the mcap summary and ``metadata.yaml``.

    A failed write (disk full, file-size limit, I/O error) raises :class:`BagError`, and so does
    every later call, :meth:`close` included: a failed bag is never reported as finished. While
    open, the mcap file holds an exclusive ``flock`` so that no reader repairs it under the
    writer's feet.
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
        self.error = None     # the one-line reason once a write failed
        handle = self._mcap_handle()
        if handle is not None:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)

    def _mcap_handle(self):
        """The open mcap file object of rosbags' mcap writer (None for sqlite3)."""
        return getattr(getattr(self._writer, 'storage', None), 'bio', None)

    def _failed(self, error):
        """Remember the first write failure and raise it as a one-line :class:`BagError`."""
        if self.error is None:
            reason = getattr(error, 'strerror', None) or _reason(error)
            self.error = '%s: cannot write the bag (%s)' % (self.path, reason)
        raise BagError(self.error) from None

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
        if self.error is not None:
            raise BagError(self.error)
        if name in self._connections:
            raise BagError('%s: topic %s added twice' % (self.path, name))
        store = jazzy_typestore()
        if msgtype not in store.fielddefs:
            raise BagError('%s: message type %s of %s is unknown to the ROS 2 Jazzy typestore'
                           % (self.path, msgtype, name))
        try:
            self._connections[name] = self._writer.add_connection(
                name, msgtype, typestore=store, offered_qos_profiles=list(qos))
        except OSError as error:
            self._failed(error)
        self._counts[name] = 0

    def write(self, topic, timestamp_ns, data):
        """Append one serialized CDR message of ``topic`` received at ``timestamp_ns``."""
        if self.error is not None:
            raise BagError(self.error)
        try:
            connection = self._connections[topic]
        except KeyError:
            raise BagError('%s: topic %s was not added' % (self.path, topic)) from None
        try:
            self._writer.write(connection, int(timestamp_ns), data)
        except OSError as error:
            self._failed(error)
        self._counts[topic] += 1

    def flush(self):
        """Close the pending mcap chunk (if it holds messages) and flush the file to the OS.

        After this returns, a writer killed at any instant leaves every message written so far
        recoverable (:func:`recover_bag`). No-op for sqlite3 (it commits as it goes).
        """
        if self.closed:
            return
        if self.error is not None:
            raise BagError(self.error)
        storage = getattr(self._writer, 'storage', None)
        chunk = getattr(storage, 'chunk', None)
        handle = self._mcap_handle()
        try:
            if chunk is not None and chunk.msgs:
                storage.close_chunk()
            if handle is not None:
                handle.flush()
        except OSError as error:
            self._failed(error)

    def close(self):
        """Flush and finalise the bag (storage summary and metadata.yaml). Idempotent.

        Raises :class:`BagError` if a write failed before or the bag cannot be finished.
        """
        if self.closed:
            if self.error is not None:
                raise BagError(self.error)
            return
        self.closed = True
        if self.error is None:
            try:
                self._writer.close()
                return
            except Exception as error:  # noqa: BLE001
                self.error = '%s: cannot finish bag (%s)' % (
                    self.path, getattr(error, 'strerror', None) or _reason(error))
        try:
            self._writer.abort()   # release the file; what was flushed stays recoverable
        except Exception:  # noqa: BLE001 - the disk that failed the write may fail this too
            pass
        raise BagError(self.error)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


# --------------------------------------------------------------------------------------------
# Recovering an unfinished recording (SIGKILL, power loss, a crash)
# --------------------------------------------------------------------------------------------

_MCAP_MAGIC = b'\x89MCAP0\r\n'
# Records that may appear in an mcap data section (header, schema, channel, message, chunk,
# message index, attachment, metadata). Data End (0x0F) or anything else ends the data section.
_DATA_OPCODES = frozenset((0x01, 0x03, 0x04, 0x05, 0x06, 0x07, 0x09, 0x0C))
# Data End (crc 0) + Footer (no summary: readers scan the data section) + the closing magic.
_DATA_END_AND_FOOTER = (bytes([0x0F]) + struct.pack('<QI', 4, 0)
                        + bytes([0x02]) + struct.pack('<QQQI', 20, 0, 0, 0) + _MCAP_MAGIC)


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_bag` did to an unfinished recording."""

    storage_file: Path    # the repaired mcap file
    messages: int         # messages readable after the repair
    tail_file: object     # Path of the set-aside incomplete last record, or None
    tail_bytes: int       # its size

    def describe(self):
        """One line for the tools' output."""
        kept = ('; the %d bytes of the incomplete last record are kept in %s' % (
            self.tail_bytes, self.tail_file.name) if self.tail_file is not None else '')
        return ('%s was an unfinished recording (recorder killed?): reindexed, %d messages '
                'recovered, metadata.yaml written%s' % (self.storage_file.parent,
                                                        self.messages, kept))


def unfinished_recording(path):
    """The mcap file of an unfinished recording in folder ``path``, or ``None``.

    Unfinished: no ``metadata.yaml`` and exactly one ``*.mcap`` that starts with the mcap magic
    (``bag_record`` writes ``metadata.yaml`` only when it closes the bag).
    """
    path = Path(os.fspath(path))
    if not path.is_dir() or (path / 'metadata.yaml').exists():
        return None
    files = sorted(path.glob('*.mcap'))
    if len(files) != 1:
        return None
    try:
        with open(files[0], 'rb') as handle:
            return files[0] if handle.read(8) == _MCAP_MAGIC else None
    except OSError:
        return None


def _complete_data_end(handle, size):
    """Offset just past the last complete data-section record of an mcap file."""
    offset = len(_MCAP_MAGIC)
    handle.seek(offset)
    while offset + 9 <= size:
        header = handle.read(9)
        (length,) = struct.unpack('<Q', header[1:])
        if header[0] not in _DATA_OPCODES or offset + 9 + length > size:
            break
        offset += 9 + length
        handle.seek(offset)
    return offset


def _has_footer(handle, size):
    if size < len(_MCAP_MAGIC) + len(_DATA_END_AND_FOOTER):
        return False
    handle.seek(size - 37)
    tail = handle.read(37)
    return tail[:9] == bytes([0x02]) + struct.pack('<Q', 20) and tail[-8:] == _MCAP_MAGIC


def _recovered_metadata(storage_file):
    """The ``metadata.yaml`` text (rosbag2 v9, as rosbags' writer makes it) of an mcap file."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    from rosbags.rosbag2.storage_mcap import McapReader
    from ruamel.yaml import YAML
    reader = McapReader(storage_file)
    reader.open()
    try:
        connections = list(reader.connections)
        count = int(reader.metadata.message_count)
        start = int(reader.metadata.start_time) if count else 0
        duration = int(reader.metadata.duration) - 1 if count else 0
    finally:
        reader.close()
    store = jazzy_typestore()
    topics = []
    for connection in connections:
        digest = store.hash_rihs01(connection.msgtype) if connection.msgtype in store.fielddefs \
            else ''
        topics.append({
            'topic_metadata': {
                'name': connection.topic,
                'type': connection.msgtype,
                'serialization_format': connection.ext.serialization_format,
                'offered_qos_profiles': dump_qos_v9(connection.ext.offered_qos_profiles),
                'type_description_hash': digest,
            },
            'message_count': int(connection.msgcount),
        })
    info = {
        'version': 9,
        'storage_identifier': 'mcap',
        'relative_file_paths': [storage_file.name],
        'duration': {'nanoseconds': max(duration, 0)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': topics,
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': storage_file.name,
                   'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': max(duration, 0)},
                   'message_count': count}],
        'custom_data': None,
        'ros_distro': 'rosbags',
    }
    stream = StringIO()
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    yaml.dump({'rosbag2_bagfile_information': info}, stream)
    return stream.getvalue(), count


def recover_bag(path):
    """Make the unfinished mcap recording in folder ``path`` a readable rosbag2 bag, in place.

    The mcap data section is scanned record by record; everything up to the last complete record
    (with a recorder that flushes every ``record.flush_period``, every chunk flushed before the
    kill) is kept byte for byte. The incomplete last record, if any, is moved to
    ``<file>.mcap.tail`` (nothing is deleted), a Data End record and a summary-less footer are
    appended (readers then scan the data section instead of an index), and ``metadata.yaml`` is
    written from what the file holds. Idempotent; a file still held by a live ``bag_record``
    (its ``flock``) is refused. Returns a :class:`Recovery`; raises :class:`BagError`.
    """
    path = Path(os.fspath(path))
    storage_file = unfinished_recording(path)
    if storage_file is None:
        raise BagError('%s: not an unfinished mcap recording' % path)
    tail_file = storage_file.with_name(storage_file.name + '.tail')
    tail_bytes = 0
    try:
        with open(storage_file, 'r+b') as handle:
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise BagError('%s: still being recorded (a bag_record holds it); stop the '
                               'recorder first' % path) from None
            size = os.fstat(handle.fileno()).st_size
            if not _has_footer(handle, size):
                end = _complete_data_end(handle, size)
                if end < size:
                    handle.seek(end)
                    tail = handle.read()
                    tail_bytes = len(tail)
                    with open(tail_file, 'wb') as out:
                        out.write(tail)
                        out.flush()
                        os.fsync(out.fileno())
                handle.seek(end)
                handle.truncate(end)
                handle.write(_DATA_END_AND_FOOTER)
                handle.flush()
                os.fsync(handle.fileno())
            text, count = _recovered_metadata(storage_file)
            temporary = path / '.metadata.yaml.recovering'
            temporary.write_text(text, encoding='utf-8')
            os.replace(temporary, path / 'metadata.yaml')
    except BagError:
        raise
    except PermissionError:
        raise BagError('%s: unfinished recording, and the folder is not writable to repair it '
                       '(copy it somewhere writable)' % path) from None
    except Exception as error:  # noqa: BLE001 - a storage file we cannot make sense of
        raise BagError('%s: unfinished recording that cannot be recovered (%s)' % (
            path, _reason(error))) from None
    return Recovery(storage_file, count, tail_file if tail_bytes else None, tail_bytes)
