"""Reading and writing rosbag2 MCAP bags with ``rosbags`` (pure: no rclpy).

A bag here is what ``ros2 bag record -s mcap`` (Jazzy) writes: a directory with ``metadata.yaml``
version 9 and one ``.mcap`` file (profile ``ros2``, message encoding ``cdr``, schema encoding
``ros2msg``), the offered QoS of every topic in the metadata. Timestamps are simulation time in
nanoseconds.

The recorder writes through :class:`BagWriter`; the player, the analysis and the recovery tool
read through :func:`open_bag`, :func:`read_raw` and :func:`read_messages`. Every failure to read
a bag surfaces as :class:`BagError` with a one-line message naming the bag and the remedy.
"""

from __future__ import annotations

import errno
import functools
import mmap
import os
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path, PurePath
from typing import Any, NoReturn

import yaml
from mcap.writer import CompressionType, LIBRARY_IDENTIFIER as MCAP_LIBRARY
from mcap.writer import Writer as McapFileWriter
from rosbags.interfaces import (
    Connection,
    MessageDefinitionFormat,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.serde import SerdeError
from rosbags.typesys import (
    Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore,
)
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from biped_common import yaml_load

#: rosbag2 metadata version written by Jazzy.
METADATA_VERSION = 9
MCAP_MAGIC = b'\x89MCAP0\r\n'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
HEADER_TYPE = 'std_msgs/msg/Header'
_STAMP = struct.Struct('<iI')
_STAMP_BE = struct.Struct('>iI')

_TYPESTORE: Typestore | None = None


class BagError(Exception):
    """A bag cannot be opened, read or written; ``str(err)`` is one line for the user."""


def jazzy_typestore() -> Typestore:
    """The rosbags type store of ROS 2 Jazzy (``Stores.LATEST`` is a newer distro), shared."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


@functools.lru_cache(maxsize=64)
def definition_typestore(msgtype: str, fmt: MessageDefinitionFormat, text: str,
                         digest: str) -> Typestore:
    """A type store of ``msgtype`` from the definition a bag stores for it (``text`` in
    ``fmt``: ``ros2msg``, its dependencies appended, or ``ros2idl``), checked against the
    bag's type hash ``digest`` (RIHS01; ``''``: none stored); the Jazzy store if the bag stores
    no definition. What ``rosbags.highlevel.AnyReader`` builds at each open, kept per process:
    parsing the definitions and generating the deserializers cost ~60 ms a bag. The stores are
    shared: do not register types in them.

    Raises
    ------
    TypesysError
        A definition that does not parse, or one whose hash is not ``digest``.
    """
    if fmt == MessageDefinitionFormat.NONE:
        return jazzy_typestore()
    sep = '=' * 80 + '\n'
    if fmt == MessageDefinitionFormat.MSG:
        types = get_types_from_msg(text, msgtype)
    elif text.startswith(f'{sep}IDL: '):   # several IDL files, each under its 'IDL: name'
        types = {}
        for part in text.split(sep)[1:]:
            types.update(get_types_from_idl(part.split('\n', 1)[1]))
    else:
        types = get_types_from_idl(text)
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    if digest and (have := store.hash_rihs01(msgtype)) != digest:
        raise TypesysError(f'Message type {msgtype!r} hash mismatch {have} != {digest}')
    return store


def connection_typestore(conn: Connection) -> Typestore:
    """:func:`definition_typestore` for the messages of ``conn``."""
    return definition_typestore(conn.msgtype, conn.msgdef.format, conn.msgdef.data,
                                conn.digest or '')


# ---------------------------------------------------------------- timestamps


def stamp_source(msgtype: str, typestore: Typestore | None = None) -> str:
    """Where a message of ``msgtype`` carries its simulation time.

    Returns
    -------
    str
        ``'header'`` if the first field is a ``std_msgs/Header`` (stamp at the start of the CDR
        payload), ``'clock'`` for ``rosgraph_msgs/Clock`` (its ``clock`` field, same place),
        ``'latest'`` otherwise: the type has no sim-time stamp and is logged at the latest
        ``/clock`` value received.
    """
    if msgtype == CLOCK_TYPE:
        return 'clock'
    store = typestore or jazzy_typestore()
    try:
        fields = store.fielddefs[msgtype][1]
    except KeyError:
        return 'latest'
    if fields and fields[0][1][1] == HEADER_TYPE:
        return 'header'
    return 'latest'


def cdr_stamp_ns(data: bytes | memoryview) -> int:
    """Decode the leading ``builtin_interfaces/Time`` of a CDR message, in ns.

    The payload is a 4-byte encapsulation header (byte 1: 0 big, 1 little endian) followed by
    ``int32 sec, uint32 nanosec``: the first field of a Header-first message and of a Clock.

    Raises
    ------
    ValueError
        If ``data`` is shorter than the 12 bytes needed.
    """
    if len(data) < 12:
        raise ValueError(f'CDR payload of {len(data)} bytes has no stamp')
    sec, nsec = (_STAMP if data[1] else _STAMP_BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


#: a zero Header stamp is simulation time 0 while the clock is below this [ns], afterwards it
#: means "not filled in"
ZERO_STAMP_WINDOW_NS = 100_000_000


@dataclass
class SimTimeStamper:
    """Log time of each recorded message: its own sim-time stamp, else the latest ``/clock``.

    A Header stamp of zero is the start of the run (state 0 and the command answering it) while
    the latest clock is within :data:`ZERO_STAMP_WINDOW_NS`: those messages may reach the
    recorder after ``/clock`` has moved on, and must still be logged at 0. Later a zero stamp
    means "not filled in" and falls back to the latest clock, as does a payload too short to
    hold a stamp. Before the first clock message the latest clock is 0.
    """

    latest_clock_ns: int = 0

    def __call__(self, source: str, data: bytes | memoryview) -> int:
        """Timestamp [ns] for one message whose type has stamp source ``source``."""
        if source == 'latest' or len(data) < 12:
            return self.latest_clock_ns
        t_ns = cdr_stamp_ns(data)
        if source == 'clock':
            self.latest_clock_ns = t_ns
            return t_ns
        if t_ns > 0 or self.latest_clock_ns < ZERO_STAMP_WINDOW_NS:
            return t_ns
        return self.latest_clock_ns


# ---------------------------------------------------------------- QoS


def make_qos(
    *,
    reliability: int,
    durability: int,
    history: int = QosHistory.UNKNOWN.value,
    depth: int = 0,
    deadline_ns: int = 0,
    lifespan_ns: int = 0,
    liveliness: int = QosLiveliness.AUTOMATIC.value,
    liveliness_lease_ns: int = 0,
    avoid_ros_namespace_conventions: bool = False,
) -> Qos:
    """A rosbags QoS profile from rmw enum values (the integers rclpy's enums carry) and ns."""
    def qtime(ns: int) -> QosTime:
        sec, nsec = divmod(max(int(ns), 0), 1_000_000_000)
        return QosTime(sec, nsec)

    return Qos(
        QosHistory(history), int(depth), QosReliability(reliability), QosDurability(durability),
        qtime(deadline_ns), qtime(lifespan_ns), QosLiveliness(liveliness),
        qtime(liveliness_lease_ns), bool(avoid_ros_namespace_conventions))


def playback_qos(offered: Iterable[Qos]) -> tuple[str, str]:
    """Reliability and durability to replay a topic with, from the QoS offered when recording.

    Returns ``('reliable' | 'best_effort', 'volatile' | 'transient_local')``: best effort if any
    recorded publisher was best effort (a best-effort publisher never feeds a reliable reader,
    so replaying reliable would change who receives), transient local only if all were.
    """
    profiles = list(offered)
    rel = 'best_effort' if any(
        q.reliability == QosReliability.BEST_EFFORT for q in profiles) else 'reliable'
    dur = 'transient_local' if profiles and all(
        q.durability == QosDurability.TRANSIENT_LOCAL for q in profiles) else 'volatile'
    return rel, dur


# ---------------------------------------------------------------- writing


#: largest ``chunk_bytes`` (uncompressed records a chunk holds before it is written)
MAX_CHUNK_BYTES = 2**20
#: the former name of :data:`MAX_CHUNK_BYTES` (rosbags' own chunk threshold)
ROSBAGS_MAX_CHUNK_BYTES = MAX_CHUNK_BYTES
#: bytes of an MCAP message record besides its payload: opcode, length, channel id, sequence,
#: log time, publish time
_MESSAGE_RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8
#: errno values that mean "the storage is full" (a quota is full storage for its user)
_NO_SPACE = frozenset({errno.ENOSPC, errno.EDQUOT})


class BagWriteError(BagError):
    """Writing the bag failed (a full disk, a file size limit, an I/O error).

    The bag holds every chunk completed before the failure, the storage file is cut back to
    the end of the last one, and there is no summary and no ``metadata.yaml``:
    ``biped-bag-recover`` rebuilds it (``--output`` on another disk when this one is full).
    ``str(err)`` is the one line for the user; ``start_ns``/``end_ns`` are the log times of
    the first and last message the bag holds (None: it holds none), ``errno`` the cause.
    """

    def __init__(self, path: Path, err: OSError, start_ns: int | None,
                 end_ns: int | None) -> None:
        self.path, self.errno = path, err.errno
        self.start_ns, self.end_ns = start_ns, end_ns
        self.disk_full = err.errno in _NO_SPACE
        cause = ('disk full' if self.disk_full
                 else f'write failed ({err.strerror or type(err).__name__})')
        if end_ns is None:
            line = f'{cause} before the first chunk was written; the bag holds no message'
        else:
            line = (f'{cause} after t = {end_ns * 1e-9:.3f} s; the bag holds '
                    f'{_seconds(start_ns or 0)}..{end_ns * 1e-9:.3f} s')
        super().__init__(line)


def _seconds(t_ns: int) -> str:
    return '0' if t_ns == 0 else f'{t_ns * 1e-9:.3f}'


class _WholeWriteFile:
    """A new file written with plain ``os.write`` calls, each completed or raising.

    Unbuffered, so that after a failed write no buffer holds bytes that a later close would
    still try to write (after the cut-back to the last chunk, at the old offset). ``os.write``
    may write part of the data (a disk filling up): the rest is written again, which then
    raises the ``OSError`` (ENOSPC, EFBIG...). Not an ``io.RawIOBase``: the mcap writer would
    wrap one in a buffer.
    """

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_CLOEXEC', 0),
                          0o644)
        self.pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self.fd, view)
            self.pos += n
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:
        """Nothing buffered here (see the class docstring)."""

    def cut_back(self, size: int) -> None:
        """Truncate the file to ``size`` bytes (best effort: this runs after a failure)."""
        try:
            os.ftruncate(self.fd, size)
            self.pos = size
        except OSError:
            pass

    def close(self) -> None:
        if self.fd >= 0:
            fd, self.fd = self.fd, -1
            os.close(fd)


@dataclass
class _Topic:
    """A connection of :class:`BagWriter`: its MCAP channel and what metadata.yaml says."""

    msgtype: str
    channel_id: int
    offered_qos: list[Qos]
    rihs01: str


class BagWriter:
    """Write one rosbag2 MCAP bag (metadata v9, cdr, ros2msg schemas, offered QoS).

    The MCAP file is written by the ``mcap`` library's writer (chunks, zstd, chunk CRCs,
    message indexes, summary); ``metadata.yaml`` has the keys and the offered-QoS strings of
    ``ros2 bag record`` (Jazzy) and rosbags' writer, so rosbags, ``mcap_ros2``, Foxglove and
    ``ros2 bag`` read the bag.

    A chunk is written once it holds ``chunk_bytes`` of records (or at :meth:`close_chunk`),
    then fsync'ed: a SIGKILL or a power cut loses at most the open chunk (fsync ~0.6 ms a
    chunk here). A write that fails (a full disk: ENOSPC; a file size limit: EFBIG) raises
    :class:`BagWriteError` once: the file is cut back to the end of the last complete chunk,
    and later writes are refused with the same error.

    Parameters
    ----------
    path
        Bag directory to create, or an empty directory reserved for it (never overwrites).
    chunk_bytes
        Write an MCAP chunk once it holds this many bytes (1 KiB .. 1 MiB).
    typestore
        Source of message definitions and type hashes; the Jazzy store by default.
    compress
        zstd-compress each MCAP chunk (MCAP's own chunk compression, read transparently by
        rosbags, the mcap reader, Foxglove and ``ros2 bag``); the lockstep topics shrink ~10x.
    """

    def __init__(self, path: Path | str, *, chunk_bytes: int = MAX_CHUNK_BYTES,
                 typestore: Typestore | None = None, compress: bool = False) -> None:
        if not 1024 <= chunk_bytes <= MAX_CHUNK_BYTES:
            raise ValueError(
                f'chunk_bytes = {chunk_bytes}: must be in [1024, {MAX_CHUNK_BYTES}]')
        self.path = Path(path)
        self.typestore = typestore or jazzy_typestore()
        self.chunk_bytes = chunk_bytes
        self.compress = compress
        self.storage_file = self.path / f'{self.path.name}.mcap'
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._pending = 0                    #: record bytes in the open chunk
        self._pending_end: int | None = None  #: latest log time in the open chunk [ns]
        self._start_ns: int | None = None     #: first log time written [ns]
        self._committed_end: int | None = None  #: latest log time of the written chunks [ns]
        self._committed_counts: dict[str, int] = {}
        self._committed_size = 0
        self.error: BagWriteError | None = None
        self._closed = False
        self._file = self._create()
        self._mcap = McapFileWriter(
            self._file, chunk_size=2**62,   # chunks are closed here (see write)
            compression=CompressionType.ZSTD if compress else CompressionType.NONE,
            enable_crcs=True)
        try:
            self._mcap.start(profile='ros2', library=f'biped_bag ({MCAP_LIBRARY})')
        except OSError as err:
            self._file.close()
            raise BagWriteError(self.path, err, None, None) from None
        self._committed_size = self._file.tell()

    def _create(self) -> _WholeWriteFile:
        """Create the bag directory (or take the empty one reserved) and the storage file."""
        if self.path.exists():
            if not self.path.is_dir() or any(self.path.iterdir()):
                raise BagError(f'{self.path} exists already, not overwriting')
        else:
            try:
                self.path.mkdir(mode=0o755, parents=True)
            except FileExistsError:
                raise BagError(f'{self.path} exists already, not overwriting') from None
        try:
            return _WholeWriteFile(self.storage_file)
        except FileExistsError:   # another writer took the reserved directory first
            raise BagError(f'{self.storage_file} exists already, not overwriting') from None

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type of every connection added."""
        return {t: c.msgtype for t, c in self._topics.items()}

    @property
    def end_ns(self) -> int | None:
        """Log time of the last message in a written chunk [ns] (None: no chunk yet)."""
        return self._committed_end

    def knows_type(self, msgtype: str) -> bool:
        """Whether the type store can supply the definition of ``msgtype``."""
        return msgtype in self.typestore.fielddefs

    def add_topic(self, topic: str, msgtype: str, offered_qos: Iterable[Qos] = (), *,
                  msgdef: str | None = None, rihs01: str | None = None) -> None:
        """Add a connection; its definition comes from ``msgdef``/``rihs01`` or the type store."""
        if topic in self._topics:
            raise BagError(f'{self.path}: topic {topic} added twice')
        try:
            if msgdef is None or rihs01 is None:
                msgdef = self.typestore.generate_msgdef(msgtype, ros_version=2)[0]
                rihs01 = self.typestore.hash_rihs01(msgtype)
        except KeyError as err:
            raise BagError(f'{self.path}: cannot add {topic} ({msgtype}): {err}') from None
        qos = list(offered_qos)
        if msgtype not in self._schemas:
            encoding = 'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            self._schemas[msgtype] = self._mcap.register_schema(
                msgtype, encoding, msgdef.encode('utf-8'))
        channel = self._mcap.register_channel(
            topic, 'cdr', self._schemas[msgtype],
            {'offered_qos_profiles': offered_qos_text(qos)})
        self._topics[topic] = _Topic(msgtype, channel, qos, rihs01)
        self.counts[topic] = 0

    def write(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized message, logged (and published) at ``t_ns``.

        Raises
        ------
        BagWriteError
            The chunk this message completed could not be written (or an earlier one).
        """
        if self.error is not None:
            raise self.error
        self._mcap.add_message(self._topics[topic].channel_id, t_ns, data, t_ns)
        self.counts[topic] += 1
        if self._start_ns is None or t_ns < self._start_ns:
            self._start_ns = t_ns
        if self._pending_end is None or t_ns > self._pending_end:
            self._pending_end = t_ns
        self._pending += _MESSAGE_RECORD_OVERHEAD + len(data)
        if self._pending > self.chunk_bytes:
            self._commit()

    def _commit(self) -> None:
        """Write the open chunk (and its message index), fsync; BagWriteError on failure."""
        try:
            self._mcap.flush()
            # flush hands the chunk to the kernel, which survives SIGKILL; fsync puts it on
            # the disk, so that a power cut also loses at most the open chunk
            os.fsync(self._file.fd)
        except OSError as err:
            self._fail(err)
        self._committed_size = self._file.tell()
        self._committed_counts = dict(self.counts)
        if self._pending_end is not None and (self._committed_end is None
                                              or self._pending_end > self._committed_end):
            self._committed_end = self._pending_end
        self._pending, self._pending_end = 0, None

    def _fail(self, err: OSError) -> NoReturn:
        start = self._start_ns if self._committed_end is not None else None
        self.error = BagWriteError(self.path, err, start, self._committed_end)
        self._file.cut_back(self._committed_size)   # no half-written chunk at the end
        self._file.close()
        self.counts = dict(self._committed_counts)
        raise self.error from None

    def close_chunk(self) -> bool:
        """Write the pending chunk now if it holds messages (bounds what a SIGKILL loses).

        Raises :class:`BagWriteError` as :meth:`write`.
        """
        if self.error is not None:
            raise self.error
        if self._pending_end is None:
            return False
        self._commit()
        return True

    def close(self) -> dict[str, int]:
        """Write the last chunk, the MCAP summary and ``metadata.yaml``; return the counts.

        Raises :class:`BagWriteError` if that fails; after one (this call's or an earlier
        one) the counts are those of the complete chunks, and the bag is left for
        ``biped-bag-recover``.
        """
        if self._closed or self.error is not None:
            return dict(self.counts)
        self._closed = True
        if self._pending_end is not None:
            self._commit()
        meta = self._metadata()
        try:
            self._mcap.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
                meta['rosbag2_bagfile_information'], sort_keys=False).strip()})
            self._mcap.finish()
            os.fsync(self._file.fd)
        except OSError as err:
            self._fail(err)   # cut back to the last chunk: no half-written summary
        self._file.close()
        tmp = self.path / 'metadata.yaml.tmp'
        try:
            tmp.write_text(yaml.safe_dump(meta, sort_keys=False), encoding='utf-8')
            tmp.replace(self.path / 'metadata.yaml')
        except OSError as err:
            tmp.unlink(missing_ok=True)
            self.error = BagWriteError(self.path, err, self._start_ns, self._committed_end)
            raise self.error from None
        return dict(self.counts)

    def _metadata(self) -> dict[str, Any]:
        """``metadata.yaml`` (rosbag2 v9) of what was written, as ``ros2 bag record``'s."""
        count = sum(self.counts.values())
        start = self._start_ns if count else 0
        end = max(self._pending_end or 0, self._committed_end or 0)
        duration = max(0, end - start) if count else 0
        name = self.storage_file.name
        return {'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'relative_file_paths': [name],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': topic, 'type': t.msgtype, 'serialization_format': 'cdr',
                    'offered_qos_profiles': dump_qos_v9(t.offered_qos),
                    'type_description_hash': t.rihs01},
                 'message_count': self.counts[topic]}
                for topic, t in self._topics.items()],
            'compression_format': '',
            'compression_mode': '',
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': None,
            'ros_distro': 'jazzy',
        }}

    def abort(self) -> None:
        """Close the file without summary or metadata (as a crash would leave it)."""
        if self._closed:
            return
        self._closed = True
        self._file.close()   # the open chunk is lost, as in a crash


def offered_qos_text(qos: list[Qos]) -> str:
    """The ``offered_qos_profiles`` string of an MCAP channel, as ``ros2 bag`` and rosbags
    write it (YAML block style of the v9 metadata entries)."""
    stream = StringIO()
    dumper = YAML(typ='safe')
    dumper.default_flow_style = False
    dumper.dump(dump_qos_v9(qos), stream)
    return stream.getvalue().strip()


# ---------------------------------------------------------------- reading


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    msgtype: str
    count: int
    offered_qos: tuple[Qos, ...] = ()


@dataclass(frozen=True)
class BagInfo:
    """What :func:`open_bag` learned about a valid bag.

    ``start_ns``/``end_ns`` are the log times [ns, simulation time] of the first and the last
    message.
    """

    path: Path
    storage_files: tuple[Path, ...]
    version: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: dict[str, TopicInfo] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Time between first and last message [s]."""
        return (self.end_ns - self.start_ns) * 1e-9 if self.message_count else 0.0


def _hint(path: Path) -> str:
    return f'recover it with: biped-bag-recover {path}'


def _salvage_hint(path: Path) -> str:
    return f'biped-bag-recover salvages the rest: biped-bag-recover {path}'


#: schema encodings of ROS 2 message definitions in MCAP
ROS2_SCHEMA_ENCODINGS = ('ros2msg', 'ros2idl')


def not_ros2_reason(file: Path) -> str | None:
    """Why the MCAP ``file`` is not a ROS 2 recording (profile, an encoding), else None.

    Read from its header and its channels and schemas: the summary of a complete file, the
    records of the data section up to the first message otherwise (a cut-off recording).
    None too when nothing can be read: that is damage, for the recovery tool to judge.
    """
    from mcap.records import Channel, Header, Message, Schema
    from mcap.stream_reader import StreamReader
    schemas: dict[int, Schema] = {}
    try:
        with file.open('rb') as f:
            for record in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(record, Header) and record.profile not in ('ros2', ''):
                    return f'has MCAP profile {record.profile!r} (a ROS 2 bag: ros2)'
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    schema = schemas.get(record.schema_id)
                    if (record.message_encoding != 'cdr' or schema is None
                            or schema.encoding not in ROS2_SCHEMA_ENCODINGS):
                        return (f'has channel {record.topic!r} with message encoding '
                                f'{record.message_encoding!r}, schema encoding '
                                f'{schema.encoding if schema else "none"!r} (a ROS 2 bag: '
                                'cdr, ros2msg)')
                elif isinstance(record, Message):
                    return None   # the first message: its channel was checked
    except Exception:  # noqa: BLE001 - cut off or damaged: not this function's verdict
        return None
    return None


def resolve_bag_dir(path: Path | str) -> Path:
    """The bag directory for ``path`` (a bag directory, or the ``.mcap`` file inside one)."""
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag directory')
    if path.is_file():
        # exists(), not is_file(): a metadata.yaml that is a directory is reported by open_bag
        if path.suffix == '.mcap' and (path.parent / 'metadata.yaml').exists():
            return path.parent
        raise BagError(f'{path}: not a bag directory (expected a directory with metadata.yaml '
                       'and an .mcap file)')
    return path


def open_bag(path: Path | str, *, require_messages: bool = True) -> BagInfo:
    """Validate a bag directory and summarise it, without reading the messages.

    Checks, each failure a :class:`BagError`: the directory exists and holds ``metadata.yaml``
    as a file (else, if an ``.mcap`` is there, the recording was interrupted: use the recovery
    tool), the metadata parses and its fields have the right types, storage is mcap, every
    storage file is a plain file name in the bag directory, exists and ends with the MCAP
    magic (a truncated file does not, nor one with bytes appended after its footer), and
    (``require_messages``) there is a message. Chunks are not decoded here: a corrupt one
    fails the reading, and ``biped-bag-recover`` checks them all.
    """
    bag = resolve_bag_dir(path)
    mcaps = sorted(bag.glob('*.mcap'))
    meta_path = bag / 'metadata.yaml'
    if meta_path.exists() and not meta_path.is_file():
        # not "no metadata.yaml": recovering in place would fail to replace it
        kind = 'a directory' if meta_path.is_dir() else 'not a regular file'
        raise BagError(f'{meta_path}: is {kind}, not a metadata file')
    if not meta_path.is_file():
        if mcaps:
            not_ros = not_ros2_reason(mcaps[0])
            if not_ros:
                raise BagError(f'{bag}: not a ROS 2 bag: {mcaps[0].name} {not_ros}')
            raise BagError(f'{bag}: no metadata.yaml, the recording was interrupted; '
                           + _hint(bag))
        raise BagError(f'{bag}: empty or not a bag (no metadata.yaml, no .mcap file)')
    meta = _load_metadata(bag)
    files = tuple(bag / name for name in meta['relative_file_paths'])
    for file in files:
        _check_mcap_file(bag, file)
    reader = Reader(bag)
    try:
        reader.open()
    except ReaderError as err:
        raise BagError(f'{bag}: unreadable bag: {_one_line(err)}') from None
    except Exception as err:  # noqa: BLE001 - corrupt storage fails deep inside rosbags
        raise BagError(f'{bag}: corrupt bag: {_one_line(err)}') from None
    try:
        topics: dict[str, TopicInfo] = {}
        for conn in reader.connections:
            old = topics.get(conn.topic)
            qos = tuple(getattr(conn.ext, 'offered_qos_profiles', ()))
            topics[conn.topic] = TopicInfo(
                conn.msgtype, conn.msgcount + (old.count if old else 0),
                (old.offered_qos if old else ()) + qos)
        count = reader.message_count
        info = BagInfo(bag, files, int(meta['version']),
                       reader.start_time if count else 0,
                       reader.end_time - 1 if count else 0,  # rosbags: end = last + 1
                       count, topics)
    finally:
        reader.close()
    if require_messages and info.message_count == 0:
        raise BagError(f'{bag}: the bag holds no messages')
    return info


def _load_metadata(bag: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of ``bag``, its fields type-checked.

    YAML gives any type for any field (``version: .inf``, ``relative_file_paths: [null]``);
    each field used here is checked so that a bad one is a :class:`BagError` naming it, not a
    ``TypeError`` deep inside rosbags.
    """
    try:
        doc = yaml_load.safe_load((bag / 'metadata.yaml').read_text(encoding='utf-8'))
    except OSError as err:
        raise BagError(f'{bag}: cannot read metadata.yaml ({_one_line(err)})') from None
    except (UnicodeDecodeError, yaml.YAMLError, ValueError) as err:
        raise BagError(f'{bag}: corrupt metadata.yaml ({_one_line(err)})') from None

    def bad(what: str) -> BagError:
        return BagError(f'{bag}: corrupt metadata.yaml ({what})')

    meta = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(meta, dict):
        raise bad('no rosbag2_bagfile_information mapping')
    for key in ('version', 'storage_identifier', 'relative_file_paths'):
        if key not in meta:
            raise bad(f'no {key} field')
    version, storage, names = (
        meta['version'], meta['storage_identifier'], meta['relative_file_paths'])
    # bool is an int subclass: `version: true` must not pass as version 1
    if isinstance(version, bool) or not isinstance(version, int):
        raise bad(f'version = {_short_repr(version)}, expected an integer')
    if not isinstance(storage, str):
        raise bad(f'storage_identifier = {_short_repr(storage)}, expected a string')
    if not isinstance(names, list):
        raise bad(f'relative_file_paths = {_short_repr(names)}, expected a list')
    for name in names:
        _check_storage_name(bag, name)
    if version < 4:
        raise BagError(f'{bag}: metadata version {version} is too old (need >= 4)')
    if storage != 'mcap':
        raise BagError(f'{bag}: storage {storage!r}, expected mcap')
    if not names:
        raise BagError(f'{bag}: metadata.yaml lists no storage file')
    return meta


def _check_storage_name(bag: Path, name: object) -> None:
    """Reject a ``relative_file_paths`` entry that is not a plain file name inside ``bag``.

    rosbags opens ``bag / PurePath(name).name`` whatever directories ``name`` holds, so a
    path into another directory (``../other/x.mcap``) would be checked here but another file
    read there; a bag's storage files always lie directly in its directory.
    """
    where = f'{bag}: corrupt metadata.yaml (relative_file_paths entry {_short_repr(name)}'
    if not isinstance(name, str):
        raise BagError(f'{where} is not a string)')
    if not name.strip():
        raise BagError(f'{where} is empty)')
    parts = PurePath(name).parts
    if PurePath(name).is_absolute() or '..' in parts:
        raise BagError(f'{where} points outside the bag directory)')
    if len(parts) != 1:
        raise BagError(f'{where} is not a file directly in the bag directory)')


def _short_repr(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + '...'


def _check_mcap_file(bag: Path, file: Path) -> None:
    if not file.is_file():
        raise BagError(f'{bag}: storage file {file.name} listed in metadata.yaml is missing')
    size = file.stat().st_size
    with file.open('rb') as f:
        head = f.read(len(MCAP_MAGIC))
        if size >= 2 * len(MCAP_MAGIC):
            f.seek(size - len(MCAP_MAGIC))
        tail = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise BagError(f'{bag}: {file.name} is not an MCAP file (bad magic)')
    if tail != MCAP_MAGIC or size < 2 * len(MCAP_MAGIC):
        end = mcap_footer_end(file)
        if end is not None:
            # a complete file with bytes appended (a copy gone wrong), not a cut-off one
            raise BagError(f'{bag}: {file.name} has {size - end} bytes of trailing data after '
                           'the end of the MCAP file (footer); ' + _hint(bag))
        raise BagError(f'{bag}: {file.name} is truncated (no MCAP footer); ' + _hint(bag))


#: an MCAP footer record: opcode 0x02, body length 20 (summary start, offset start, crc)
MCAP_FOOTER_HEAD = b'\x02' + struct.pack('<Q', 20)
MCAP_FOOTER_SIZE = len(MCAP_FOOTER_HEAD) + 20


def mcap_footer_end(file: Path, start: int = 0) -> int | None:
    """Offset just past the last footer record + closing magic at or after ``start``, or None.

    For a file that does not end with the MCAP magic: tells a complete file followed by
    appended bytes (returns where the MCAP file ends) from a cut-off one (None).
    """
    with file.open('rb') as f:
        if f.seek(0, 2) < start + MCAP_FOOTER_SIZE + len(MCAP_MAGIC):
            return None
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
            pos = len(data)
            while True:
                pos = data.rfind(MCAP_MAGIC, start + MCAP_FOOTER_SIZE, pos)
                if pos < 0:
                    return None
                head = pos - MCAP_FOOTER_SIZE
                if data[head:head + len(MCAP_FOOTER_HEAD)] == MCAP_FOOTER_HEAD:
                    return pos + len(MCAP_MAGIC)


def _one_line(err: BaseException) -> str:
    text = ' '.join(str(err).split()) or type(err).__name__
    return text if len(text) <= 200 else text[:197] + '...'


def _iterate(bag: Path | str | BagInfo, topics: Iterable[str] | None,
             convert: Callable[[Connection, int, bytes], Any]) -> Iterator[Any]:
    # Validation runs now, not at the first next(): a bad bag fails where it is named. A
    # BagInfo is open_bag's answer already (each open costs rosbags ~20 ms of YAML and index).
    info = bag if isinstance(bag, BagInfo) else open_bag(bag, require_messages=False)
    wanted = None if topics is None else set(topics)
    return _generate(info.path, wanted, convert)


def _generate(bag: Path, wanted: set[str] | None,
              convert: Callable[[Connection, int, bytes], Any]) -> Iterator[Any]:
    try:
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            if not conns:
                return  # rosbags reads every connection when given none
            for conn, t_ns, raw in reader.messages(connections=conns):
                yield convert(conn, t_ns, raw)
    except (ReaderError, TypesysError, SerdeError) as err:
        raise BagError(f'{bag}: unreadable bag: {_one_line(err).rstrip(".")}; '
                       + _salvage_hint(bag)) from None
    except Exception as err:  # noqa: BLE001 - corrupt chunks fail anywhere inside rosbags
        raise BagError(f'{bag}: corrupt bag: {_one_line(err).rstrip(".")}; '
                       + _salvage_hint(bag)) from None


def read_raw(bag_dir: Path | str | BagInfo, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, int, bytes, str]]:
    """Yield ``(topic, t_ns, cdr_bytes, msgtype)`` in log-time order, undecoded."""
    return _iterate(bag_dir, topics,
                    lambda c, t, raw: (c.topic, t, bytes(raw), c.msgtype))


def read_messages(bag_dir: Path | str | BagInfo, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, t_ns, msg)`` in log-time order, ``msg`` deserialized by rosbags.

    The messages carry the same field names as rclpy messages (``msg.header.stamp.sec``,
    ``msg.position``; arrays are numpy arrays). Types are taken from the definitions stored in
    the bag, so a bag stays readable when its message packages are not installed. Topics of
    ``topics`` that the bag lacks yield nothing (check ``open_bag(bag).topics`` to insist).
    ``bag_dir`` may be what :func:`open_bag` returned for it, which spares validating it again.

    Raises
    ------
    BagError
        Missing directory, no metadata, truncated or corrupt bag (raised by this call for
        what can be checked up front, by the iteration for a corrupt chunk).
    """
    return _iterate(bag_dir, topics, lambda c, t, raw: (
        c.topic, t, connection_typestore(c).deserialize_cdr(raw, c.msgtype)))
