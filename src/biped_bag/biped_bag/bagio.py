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

import mmap
import os
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any

import yaml
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import (
    CompressionFormat, CompressionMode, Reader, ReaderError, StoragePlugin, Writer, WriterError,
)
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

#: rosbag2 metadata version written by Jazzy.
METADATA_VERSION = 9
#: rosbags' own chunk threshold (hard-coded in ``McapWriter.write``): chunks never get bigger.
ROSBAGS_MAX_CHUNK_BYTES = 2**20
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


#: offset of the uncompressed-data CRC in an MCAP chunk record (opcode, length, start, end, size)
_CHUNK_CRC_OFFSET = 1 + 8 + 3 * 8


class _FlushingMcapWriter(McapWriter):
    """rosbags' MCAP storage with a smaller chunk threshold and a flush after every chunk.

    rosbags writes a chunk to the file when it exceeds 1 MiB but leaves it in Python's file
    buffer; flushing hands it to the kernel, so a SIGKILL of the recorder keeps every closed
    chunk (the page cache survives the process). ``chunk_bytes`` can only lower the threshold.
    Each chunk also gets the CRC of its uncompressed records, which rosbags leaves out.
    """

    chunk_bytes = ROSBAGS_MAX_CHUNK_BYTES

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() > self.chunk_bytes:
            self.close_chunk()

    def close_chunk(self) -> None:
        # rosbags writes CRC 0 ("none") into the chunk header; without a CRC a damaged zstd
        # chunk can decompress to garbage unnoticed, so patch in the CRC of its records.
        # rosbags, the mcap reader and biped-bag-recover all check it.
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        start = self.bio.tell()
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + _CHUNK_CRC_OFFSET)
        self.bio.write(struct.pack('<I', crc))
        self.bio.seek(end)
        self.bio.flush()
        # flush() hands the chunk to the kernel, which survives SIGKILL; fsync puts it on the
        # disk, so that a power cut also loses at most the open chunk (~0.6 ms a chunk here)
        os.fsync(self.bio.fileno())

    def has_pending_messages(self) -> bool:
        return bool(self.chunk.msgs)


class BagWriter:
    """Write one rosbag2 MCAP bag (metadata v9, cdr, ros2msg schemas, offered QoS).

    Parameters
    ----------
    path
        Bag directory to create; it must not exist (never overwrites).
    chunk_bytes
        Close an MCAP chunk once it holds this many bytes (<= 1 MiB, rosbags' own limit).
    typestore
        Source of message definitions and type hashes; the Jazzy store by default.
    compress
        zstd-compress each MCAP chunk (MCAP's own chunk compression, read transparently by
        rosbags, the mcap reader, Foxglove and ``ros2 bag``); the lockstep topics shrink ~10x.
    """

    def __init__(self, path: Path | str, *, chunk_bytes: int = ROSBAGS_MAX_CHUNK_BYTES,
                 typestore: Typestore | None = None, compress: bool = False) -> None:
        if not 1024 <= chunk_bytes <= ROSBAGS_MAX_CHUNK_BYTES:
            raise ValueError(
                f'chunk_bytes = {chunk_bytes}: must be in [1024, {ROSBAGS_MAX_CHUNK_BYTES}]')
        self.path = Path(path)
        self.typestore = typestore or jazzy_typestore()
        storage = type('_McapStorage', (_FlushingMcapWriter,), {'chunk_bytes': chunk_bytes})
        try:
            self._writer = Writer(self.path, version=METADATA_VERSION,
                                  storage_plugin=StoragePlugin.MCAP)
        except WriterError as err:
            raise BagError(str(err)) from None
        # Writer looks its storage class up on the instance, so this one bag gets ours.
        self._writer.STORAGE_PLUGINS = {StoragePlugin.MCAP: storage}
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._connections: dict[str, Connection] = {}
        self.counts: dict[str, int] = {}
        try:
            self._writer.open()
        except WriterError as err:
            raise BagError(f'{self.path}: {err}') from None

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type of every connection added."""
        return {t: c.msgtype for t, c in self._connections.items()}

    def knows_type(self, msgtype: str) -> bool:
        """Whether the type store can supply the definition of ``msgtype``."""
        return msgtype in self.typestore.fielddefs

    def add_topic(self, topic: str, msgtype: str, offered_qos: Iterable[Qos] = (), *,
                  msgdef: str | None = None, rihs01: str | None = None) -> None:
        """Add a connection; its definition comes from ``msgdef``/``rihs01`` or the type store."""
        if topic in self._connections:
            raise BagError(f'{self.path}: topic {topic} added twice')
        try:
            conn = self._writer.add_connection(
                topic, msgtype, typestore=self.typestore, msgdef=msgdef, rihs01=rihs01,
                offered_qos_profiles=list(offered_qos))
        except (WriterError, KeyError) as err:
            raise BagError(f'{self.path}: cannot add {topic} ({msgtype}): {err}') from None
        self._connections[topic] = conn
        self.counts[topic] = 0

    def write(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized message, logged (and published) at ``t_ns``."""
        self._writer.write(self._connections[topic], t_ns, data)
        self.counts[topic] += 1

    def close_chunk(self) -> bool:
        """Write the pending chunk now if it holds messages (bounds what a SIGKILL loses)."""
        storage = self._writer.storage
        if isinstance(storage, _FlushingMcapWriter) and storage.has_pending_messages():
            storage.close_chunk()
            return True
        return False

    def close(self) -> dict[str, int]:
        """Write the last chunk, the MCAP summary and ``metadata.yaml``; return the counts."""
        if self._writer.storage is not None:
            self._writer.close()
        return dict(self.counts)

    def abort(self) -> None:
        """Close the file without summary or metadata (as a crash would leave it)."""
        self._writer.abort()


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
        doc = yaml.safe_load((bag / 'metadata.yaml').read_text(encoding='utf-8'))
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


def _iterate(bag: Path, topics: Iterable[str] | None,
             convert: Callable[[AnyReader, Connection, int, bytes], Any]) -> Iterator[Any]:
    # Validation runs now, not at the first next(): a bad bag fails where it is named.
    info = open_bag(bag, require_messages=False)
    wanted = None if topics is None else set(topics)
    return _generate(info.path, wanted, convert)


def _generate(bag: Path, wanted: set[str] | None,
              convert: Callable[[AnyReader, Connection, int, bytes], Any]) -> Iterator[Any]:
    try:
        with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            if not conns:
                return  # rosbags reads every connection when given none
            for conn, t_ns, raw in reader.messages(connections=conns):
                yield convert(reader, conn, t_ns, raw)
    except (AnyReaderError, ReaderError) as err:
        raise BagError(f'{bag}: unreadable bag: {_one_line(err)}') from None
    except Exception as err:  # noqa: BLE001 - corrupt chunks fail anywhere inside rosbags
        raise BagError(f'{bag}: corrupt bag: {_one_line(err)}') from None


def read_raw(bag_dir: Path | str, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, int, bytes, str]]:
    """Yield ``(topic, t_ns, cdr_bytes, msgtype)`` in log-time order, undecoded."""
    return _iterate(Path(bag_dir), topics,
                    lambda _r, c, t, raw: (c.topic, t, bytes(raw), c.msgtype))


def read_messages(bag_dir: Path | str, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, t_ns, msg)`` in log-time order, ``msg`` deserialized by rosbags.

    The messages carry the same field names as rclpy messages (``msg.header.stamp.sec``,
    ``msg.position``; arrays are numpy arrays). Types are taken from the definitions stored in
    the bag, so a bag stays readable when its message packages are not installed. Topics of
    ``topics`` that the bag lacks yield nothing (check ``open_bag(bag).topics`` to insist).

    Raises
    ------
    BagError
        Missing directory, no metadata, truncated or corrupt bag (raised by this call for
        what can be checked up front, by the iteration for a corrupt chunk).
    """
    return _iterate(Path(bag_dir), topics,
                    lambda r, c, t, raw: (c.topic, t, r.deserialize(raw, c.msgtype)))
