"""``biped-bag-recover DIR``: rebuild a valid bag from the readable part of a damaged MCAP.

A recorder killed with SIGKILL (or a machine losing power) leaves its bag directory with an
``.mcap`` file that ends in the middle of a chunk, without summary, footer and ``metadata.yaml``.
Every chunk written before the kill is complete. Other damage seen in practice: a chunk
overwritten in the middle of a complete file, bytes appended after the footer, a lost or
corrupt ``metadata.yaml``. This tool reads the file record by record and keeps every record
that checks out: schemas, channels, and the messages of every chunk that decompresses, parses
exactly (records inside the chunk fill it, log times inside its time range, CRC when one was
written) and whose messages all deserialize with their schema. A corrupt chunk is skipped and
reading resumes at the next chunk that checks out; the report says what was skipped, how many
messages were lost where that is known (summary statistics, message index) and what was cut off
at the end. It then writes a fresh bag (metadata v9 + rewritten mcap).

In place (default) the damaged file is kept beside the new one as ``<name>.mcap.truncated``
(cut off), ``<name>.mcap.damaged`` (other damage) or ``<name>.mcap.orig`` (intact: only the
metadata was bad), a replaced ``metadata.yaml`` as ``metadata.yaml.orig``; with
``--output NEW`` a new bag directory is written (with a copy of biped-walk's ``run.yaml``) and
the damaged one is left untouched; when the disk in place is full, the one-line error says to
use ``--output`` on another disk. Nothing is left behind when recovery fails. Same idea as
``mcap recover`` (foxglove mcap CLI) plus ``ros2 bag reindex``, without either.
"""

from __future__ import annotations

import argparse
import os
import shutil
import struct
import sys
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import TypeVar

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment, Channel, Chunk, Header, Message, MessageIndex, Metadata, Schema, Statistics,
)
from rosbags.interfaces import MessageDefinitionFormat, Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys.store import Typestore

from .bagio import (
    MCAP_MAGIC, BagError, BagInfo, BagWriteError, BagWriter, definition_typestore,
    jazzy_typestore, mcap_footer_end, open_bag, read_raw,
)

#: the framing of every MCAP record (opcode, body length): read here, not by mcap's
#: StreamReader, because the scan needs each record's offset and must resume after damage,
#: which a stream reader cannot; every record body is parsed by ``mcap.records``
_RECORD_HEAD = struct.Struct('<BQ')
_DATA_END_HEAD = bytes([Opcode.DATA_END]) + (4).to_bytes(8, 'little')
_COMPRESSIONS = ('', 'zstd', 'lz4')
#: offset of the compression name's length in a chunk body (start, end, size, crc before it)
_CHUNK_NAME_AT = 8 + 8 + 8 + 4
_MESSAGE_HEAD = 22  # channel id, sequence, log time, publish time

_R = TypeVar('_R')


class _Corrupt(Exception):
    """A record (or the chunk holding it) does not parse: internal to the scan."""


@dataclass
class _Chunk:
    """The messages of one chunk (or those outside any chunk) while scanning."""

    offset: int
    size: int = 0  # bytes in the file: the chunk record, or the loose message records
    messages: list[Message] = field(default_factory=list)


@dataclass(frozen=True)
class _Topic:
    """What the writer needs to recreate one channel."""

    topic: str
    msgtype: str
    msgdef: str
    rihs01: str
    qos: tuple[Qos, ...]


@dataclass
class McapScan:
    """What the readable part of one MCAP file holds, and what of it is damaged.

    ``data_end`` is where reading stopped: the data-end record of a complete data section, else
    the first byte of the unreadable tail. ``skipped_bytes`` is the damage before it that
    reading resumed after: ``bad_chunks`` chunks that did not check out, ``bad_regions`` spans
    where the record framing was lost. ``lost_messages`` counts the messages known to be lost
    there (``lost_exact``: the count is complete, from the summary statistics or from the
    message index of every skipped chunk); ``tail_lost`` those of a corrupt chunk that starts
    the unreadable tail, when its index says.
    """

    path: Path
    bytes_total: int
    data_end: int = 0
    complete: bool = False
    footer_end: int | None = None
    bad_chunks: int = 0
    bad_regions: int = 0
    skipped_bytes: int = 0
    tail_lost: int | None = None
    lost_messages: int = 0
    lost_exact: bool = True
    orphaned: int = 0
    stats_count: int | None = None
    compressed: bool = False
    topics: dict[int, _Topic] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)

    @property
    def trailing_bytes(self) -> int:
        """Unreadable bytes at the end of a file that was cut off (0 for a complete one)."""
        return 0 if self.complete else self.bytes_total - self.data_end

    @property
    def appended_bytes(self) -> int:
        """Bytes after the footer of an otherwise complete file."""
        if not self.complete or self.footer_end is None:
            return 0
        return self.bytes_total - self.footer_end

    @property
    def clean(self) -> bool:
        """Nothing is damaged: every record read, nothing skipped, appended or dropped."""
        return (self.complete and self.footer_end == self.bytes_total and not self.bad_chunks
                and not self.skipped_bytes and not self.orphaned
                and self.stats_count in (None, len(self.messages)))

    def describe(self) -> str:
        """One line (no newline) on what was lost, for the report."""
        parts = []
        if self.skipped_bytes:
            what = [_count(n, name) for n, name in ((self.bad_chunks, 'corrupt chunk'),
                                                    (self.bad_regions, 'unreadable region')) if n]
            what.append(_count(self.lost_messages, 'message') + ' lost' if self.lost_exact
                        else f'at least {_count(self.lost_messages, "message")} lost'
                        if self.lost_messages else 'an unknown number of messages lost')
            parts.append(f'{self.skipped_bytes} unreadable bytes skipped in the middle '
                         f'({", ".join(what)}; reading resumed at the next good chunk)')
        elif self.stats_count not in (None, len(self.messages) + self.orphaned):
            parts.append(f'the summary counts {self.stats_count} messages, '
                         f'{len(self.messages) + self.orphaned} found')
        if self.orphaned:
            parts.append(f'{self.orphaned} messages dropped (their channel or schema record '
                         'was lost or conflicts)')
        if not self.complete and not self.trailing_bytes:
            parts.append('no summary or footer (recording interrupted), no record cut off')
        elif not self.complete:
            lost = f', {self.tail_lost} messages lost there' if self.tail_lost else ''
            cause = ('file cut off' if self.footer_end is None
                     else 'no good chunk after a corrupt one; summary and footer ignored')
            parts.append(f'{self.trailing_bytes} trailing bytes unreadable ({cause}{lost})')
        elif self.footer_end is None:
            parts.append('data section complete, summary or footer unreadable')
        elif self.appended_bytes:
            parts.append(f'{self.appended_bytes} bytes of trailing data after the MCAP footer '
                         'ignored')
        return '; '.join(parts) or ('MCAP file intact, no message lost' if self.clean
                                    else 'no message lost')


def _count(n: int, noun: str) -> str:
    return f'{n} {noun}' + ('' if n == 1 else 's')


@dataclass
class RecoveryReport:
    """What :func:`recover` salvaged."""

    output: Path
    counts: dict[str, int] = field(default_factory=dict)
    bytes_total: int = 0
    bytes_used: int = 0
    start_ns: int = 0
    end_ns: int = 0
    kept_original: Path | None = None
    kept_metadata: Path | None = None
    damage: str = ''

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


# ---------------------------------------------------------------- parsing records


def _strict(read: Callable[[ReadDataStream], _R], body: bytes) -> _R:
    """Parse one record body with ``read``; it must consume the body exactly."""
    stream = ReadDataStream(BytesIO(body))
    try:
        rec = read(stream)
    except Exception as exc:  # noqa: BLE001 - EndOfFile, struct.error, UnicodeDecodeError...
        raise _Corrupt(str(exc)) from None
    # ReadDataStream returns short reads silently: the count tells a record cut inside
    if stream.count != len(body):
        raise _Corrupt('record length does not match its content')
    return rec


def _message(body: bytes) -> Message:
    if len(body) < _MESSAGE_HEAD:
        raise _Corrupt('message record too short')
    return _strict(lambda s: Message.read(s, len(body)), body)


def _chunk_header(data: bytes, pos: int) -> Chunk | None:
    """The chunk record at ``pos`` (parsed by ``mcap.records.Chunk``), or None.

    None unless the bytes at ``pos`` are a chunk record whose fields agree with each other and
    with the file size: its body must parse exactly (the record length equal to header +
    compressed size, a 64-bit equality that garbage, or a chunk whose length field was hit,
    practically never meets) and name a known compression. The opcode, the length and the
    compression name's length are looked at first: the resync tries every 0x06 byte.
    """
    body = pos + _RECORD_HEAD.size
    if body + _CHUNK_NAME_AT + 4 > len(data):
        return None
    opcode, length = _RECORD_HEAD.unpack_from(data, pos)
    if opcode != Opcode.CHUNK or body + length > len(data):
        return None
    if int.from_bytes(data[body + _CHUNK_NAME_AT:body + _CHUNK_NAME_AT + 4], 'little') > 4:
        return None
    try:
        chunk = _strict(Chunk.read, data[body:body + length])
    except _Corrupt:
        return None
    return chunk if chunk.compression in _COMPRESSIONS else None


def _decompress(payload: bytes, compression: str, usize: int) -> bytes:
    """Chunk payload, decompressed to at most ``usize + 1`` bytes.

    Bounded: a few garbage bytes can declare gigabytes of output (zstd RLE blocks), and a
    damaged header any ``usize``; one byte over the promise is enough to see the mismatch.
    """
    limit = usize + 1
    try:
        if compression == 'zstd':
            out = bytearray()
            with zstandard.ZstdDecompressor().stream_reader(payload) as reader:
                while len(out) < limit and (block := reader.read(limit - len(out))):
                    out += block
            return bytes(out)
        if compression == 'lz4':
            return lz4.frame.LZ4FrameDecompressor().decompress(payload, max_length=limit)
    except Exception as exc:  # noqa: BLE001 - each codec has its own error types
        raise _Corrupt(f'cannot decompress: {exc}') from None
    return payload


def _decode_chunk(chunk: Chunk) -> list[Schema | Channel | Message]:
    """The records of a chunk, checked: size, CRC if written, exact framing, time range."""
    start, end = chunk.message_start_time, chunk.message_end_time
    raw = _decompress(chunk.data, chunk.compression, chunk.uncompressed_size)
    if len(raw) != chunk.uncompressed_size:
        raise _Corrupt('uncompressed size does not match the chunk header')
    if chunk.uncompressed_crc and zlib.crc32(raw) != chunk.uncompressed_crc:
        raise _Corrupt('CRC mismatch')
    records: list[Schema | Channel | Message] = []
    pos = 0
    while pos < len(raw):
        if pos + _RECORD_HEAD.size > len(raw):
            raise _Corrupt('record cut off inside the chunk')
        opcode, length = _RECORD_HEAD.unpack_from(raw, pos)
        body_end = pos + _RECORD_HEAD.size + length
        if body_end > len(raw):
            raise _Corrupt('record cut off inside the chunk')
        body = raw[pos + _RECORD_HEAD.size:body_end]
        if opcode == Opcode.SCHEMA:
            records.append(_strict(Schema.read, body))
        elif opcode == Opcode.CHANNEL:
            records.append(_strict(Channel.read, body))
        elif opcode == Opcode.MESSAGE:
            msg = _message(body)
            # garbage that happens to frame still carries times outside the chunk's range
            if not start <= msg.log_time <= end:
                raise _Corrupt('message log time outside the chunk time range')
            records.append(msg)
        else:  # a chunk holds schemas, channels and messages only (MCAP spec)
            raise _Corrupt(f'opcode {opcode:#x} inside a chunk')
        pos = body_end
    return records


def _index_count(data: bytes, pos: int) -> tuple[int, int] | None:
    """Entries and end of the message index record at ``pos``, None if there is none."""
    if pos + _RECORD_HEAD.size > len(data):
        return None
    opcode, length = _RECORD_HEAD.unpack_from(data, pos)
    end = pos + _RECORD_HEAD.size + length
    if opcode != Opcode.MESSAGE_INDEX or end > len(data):
        return None
    try:
        index = _strict(MessageIndex.read, data[pos + _RECORD_HEAD.size:end])
    except _Corrupt:
        return None
    return len(index.records), end


def _lost_in_chunk(data: bytes, end: int) -> int | None:
    """Messages of a corrupt chunk ending at ``end``, from its message index (None: unknown).

    rosbags writes one message index record per channel right after each chunk.
    """
    total, found = 0, False
    while (entry := _index_count(data, end)) is not None:
        total, end, found = total + entry[0], entry[1], True
    return total if found else None


def _lost_in_region(data: bytes, start: int, stop: int) -> int | None:
    """Messages of a skipped span ``data[start:stop]`` whose framing was lost, or None.

    The span is a corrupt chunk and the message index after it: the earliest chain of index
    records that ends exactly at ``stop`` counts its messages (a lower bound if the span held
    more than one chunk).
    """
    pos = start
    while (pos := data.find(bytes([Opcode.MESSAGE_INDEX]), pos, stop)) >= 0:
        total, end = 0, pos
        while end < stop and (entry := _index_count(data, end)) is not None:
            total, end = total + entry[0], entry[1]
        if end == stop and end > pos:
            return total
        pos += 1
    return None


def _resync(data: bytes, start: int) -> int | None:
    """Offset of the next chunk at or after ``start`` that decodes, else of the data end.

    A data-end record is only taken when no good chunk follows: its 13 bytes could occur in
    an uncompressed message payload, a chunk that checks out practically cannot.
    """
    pos = start
    while (pos := data.find(bytes([Opcode.CHUNK]), pos)) >= 0:
        header = _chunk_header(data, pos)
        if header is not None:
            try:
                _decode_chunk(header)
            except _Corrupt:
                pass
            else:
                return pos
        pos += 1
    end = data.find(_DATA_END_HEAD, start)
    return end if end >= 0 and end + len(_DATA_END_HEAD) + 4 <= len(data) else None


def _read_summary(data: bytes, start: int
                  ) -> tuple[int | None, list[Schema], list[Channel], int | None]:
    """Message count, schemas, channels and footer end of the summary section from ``start``.

    The summary repeats every schema and channel: they stand in for definitions that were in a
    corrupt chunk. Anything unreadable just ends the summary (it is only a second source), and
    the footer end is then None.
    """
    count: int | None = None
    schemas: list[Schema] = []
    channels: list[Channel] = []
    pos = start
    while pos + _RECORD_HEAD.size <= len(data):
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        end = pos + _RECORD_HEAD.size + length
        if end > len(data):
            break
        if opcode == Opcode.FOOTER:
            closed = length == 20 and data[end:end + len(MCAP_MAGIC)] == MCAP_MAGIC
            return count, schemas, channels, end + len(MCAP_MAGIC) if closed else None
        body = data[pos + _RECORD_HEAD.size:end]
        try:
            if opcode == Opcode.STATISTICS:
                count = _strict(Statistics.read, body).message_count
            elif opcode == Opcode.SCHEMA:
                schemas.append(_strict(Schema.read, body))
            elif opcode == Opcode.CHANNEL:
                channels.append(_strict(Channel.read, body))
        except _Corrupt:
            break
        pos = end
    return count, schemas, channels, None


# ---------------------------------------------------------------- scanning a file


def _parse_top_record(data: bytes, pos: int, opcode: int, end: int) -> list[object]:
    """Parse one top-level record of the data section other than a chunk or the data end."""
    body = data[pos + _RECORD_HEAD.size:end]
    if opcode == Opcode.SCHEMA:
        return [_strict(Schema.read, body)]
    if opcode == Opcode.CHANNEL:
        return [_strict(Channel.read, body)]
    if opcode == Opcode.MESSAGE:
        return [_message(body)]
    if opcode == Opcode.MESSAGE_INDEX:
        return [_strict(MessageIndex.read, body)]
    if opcode in (Opcode.HEADER, Opcode.ATTACHMENT, Opcode.METADATA):
        reader = {Opcode.HEADER: Header.read, Opcode.ATTACHMENT: Attachment.read,
                  Opcode.METADATA: Metadata.read}[Opcode(opcode)]
        _strict(reader, body)
        return []
    # summary records, a footer or an unknown opcode: not data, the framing is lost here
    raise _Corrupt(f'opcode {opcode:#x} in the data section')


def scan_mcap(path: Path) -> McapScan:
    """Read every record of ``path`` that checks out, skipping corrupt chunks.

    Raises
    ------
    BagError
        Not an MCAP file, or a schema of a channel that is used cannot be read (its messages
        could not be written back with a definition).
    """
    data = path.read_bytes()
    if not data.startswith(MCAP_MAGIC):
        raise BagError(f'{path}: not an MCAP file (bad magic)')
    scan = McapScan(path, len(data))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunks: list[_Chunk] = []
    loose = _Chunk(-1)  # messages outside chunks (rosbags writes none)
    pos = len(MCAP_MAGIC)
    while True:
        if pos + _RECORD_HEAD.size > len(data):
            break  # nothing left, or a cut-off record header
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        end = pos + _RECORD_HEAD.size + length
        if opcode == Opcode.DATA_END and length == 4 and end <= len(data):
            scan.complete = True
            break
        bad_chunk, lost = False, None
        try:
            if opcode == Opcode.CHUNK:
                header = _chunk_header(data, pos)
                if header is None:
                    raise _Corrupt('inconsistent chunk header')
                scan.compressed = scan.compressed or header.compression != ''
                try:
                    records = _decode_chunk(header)
                except _Corrupt:
                    # framing intact, content not: the index after it says what is lost
                    bad_chunk, lost = True, _lost_in_chunk(data, end)
                    raise
                chunk = _Chunk(pos, end - pos)
                chunks.append(chunk)
            elif end > len(data):
                raise _Corrupt('record runs past the end of the file')
            else:
                records = _parse_top_record(data, pos, opcode, end)
                chunk = loose
                if opcode == Opcode.MESSAGE:
                    loose.size += end - pos
        except _Corrupt:
            nxt = _resync(data, pos + 1)
            if nxt is None:
                scan.tail_lost = lost
                break  # no good chunk after this: the rest is the unreadable tail
            if bad_chunk:
                scan.bad_chunks += 1
                scan.lost_messages += lost or 0
                scan.lost_exact = scan.lost_exact and lost is not None
            else:  # the framing was lost: the index after the span says at least how much
                scan.bad_regions += 1
                scan.lost_messages += _lost_in_region(data, pos, nxt) or 0
                scan.lost_exact = False
            scan.skipped_bytes += nxt - pos
            pos = nxt
            continue
        for rec in records:
            if isinstance(rec, Schema):
                schemas.setdefault(rec.id, rec)
            elif isinstance(rec, Channel):
                channels.setdefault(rec.id, rec)
            elif isinstance(rec, Message):
                chunk.messages.append(rec)
        pos = end
    scan.data_end = pos
    if scan.complete:
        # walked, not searched from the end: bytes appended after the footer could hold
        # another footer (a file copied twice onto itself)
        scan.stats_count, more_schemas, more_channels, scan.footer_end = _read_summary(
            data, pos + _RECORD_HEAD.size + 4)
        for schema in more_schemas:
            schemas.setdefault(schema.id, schema)
        for channel in more_channels:
            channels.setdefault(channel.id, channel)
    else:
        # only for the wording: a footer after the unreadable part means damage, not a cut
        scan.footer_end = mcap_footer_end(path, pos)
    if loose.messages:
        chunks.append(loose)
    _check_messages(scan, schemas, channels, chunks)
    return scan


def _topic(path: Path, channel: Channel, schema: Schema) -> tuple[_Topic, Typestore]:
    """Writer topic and a type store for the messages of ``channel`` (BagError if corrupt)."""
    where = f'{path}: channel {channel.topic!r} (schema {schema.name!r})'
    if schema.encoding != 'ros2msg' or channel.message_encoding != 'cdr':
        raise BagError(f'{path}: not a ROS 2 bag: channel {channel.topic!r} has schema '
                       f'encoding {schema.encoding!r} and message encoding '
                       f'{channel.message_encoding!r} (a ROS 2 bag: ros2msg and cdr); '
                       'nothing to recover')
    try:
        msgdef = schema.data.decode('utf-8')
        store = definition_typestore(schema.name, MessageDefinitionFormat.MSG, msgdef, '')
        rihs01 = store.hash_rihs01(schema.name)
    except Exception as exc:  # noqa: BLE001 - UnicodeDecodeError, TypesysError (multi-line)
        raise BagError(f'{where}: corrupt message definition '
                       f'({_first_line(exc)})') from None
    try:
        qos = tuple(parse_qos(channel.metadata.get('offered_qos_profiles', '')))
    except Exception as exc:  # noqa: BLE001 - YAML or enum errors of a damaged record
        raise BagError(f'{where}: corrupt offered_qos_profiles ({_first_line(exc)})') from None
    return _Topic(channel.topic, schema.name, msgdef, rihs01, qos), store


def _check_messages(scan: McapScan, schemas: dict[int, Schema], channels: dict[int, Channel],
                    chunks: list[_Chunk]) -> None:
    """Keep the messages of chunks whose every message deserializes; count what is dropped.

    A chunk whose bytes decompress and frame but hold garbage (zstd frames carry no checksum,
    rosbags writes no CRC) shows here: its whole content is suspect, so all of it goes.
    """
    stores: dict[int, tuple[str, Typestore]] = {}
    by_topic: dict[str, int] = {}
    for cid, channel in channels.items():
        schema = schemas.get(channel.schema_id)
        if channel.message_encoding != 'cdr' and channel.schema_id == 0:
            raise BagError(f'{scan.path}: not a ROS 2 bag: channel {channel.topic!r} has '
                           f'message encoding {channel.message_encoding!r} and no schema (a '
                           'ROS 2 bag: cdr, ros2msg); nothing to recover')
        if schema is None:
            continue
        topic, store = _topic(scan.path, channel, schema)
        first = by_topic.setdefault(topic.topic, cid)
        if first != cid and scan.topics[first].msgtype != topic.msgtype:
            continue  # one topic, two types: a bag cannot hold that, keep the first
        scan.topics[cid] = scan.topics.get(first, topic)
        stores[cid] = (topic.msgtype, store)
    for chunk in chunks:
        keep = [m for m in chunk.messages if m.channel_id in stores]
        scan.orphaned += len(chunk.messages) - len(keep)
        try:
            for msg in keep:
                msgtype, store = stores[msg.channel_id]
                store.deserialize_cdr(msg.data, msgtype)
        except Exception:  # noqa: BLE001 - garbage fails anywhere in the deserializer
            scan.bad_chunks += 1
            scan.lost_messages += len(keep)
            scan.skipped_bytes += chunk.size
            continue
        scan.messages.extend(keep)
    if scan.stats_count is not None and (scan.bad_chunks or scan.skipped_bytes):
        # the summary counts every message written: the exact loss, whatever was skipped
        scan.lost_messages = max(scan.stats_count - len(scan.messages) - scan.orphaned, 0)
        scan.lost_exact = True


def _first_line(exc: BaseException) -> str:
    """``exc`` as one short line: a TypesysError spans several, quoting the whole text."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + '...'


# ---------------------------------------------------------------- recovery


def _find_mcap(bag: Path) -> Path:
    if bag.is_file():
        if bag.suffix == '.mcap':
            return bag
        raise BagError(f'{bag}: not a bag directory or .mcap file')
    if not bag.is_dir():
        raise BagError(f'{bag}: no such bag directory')
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{bag}: expected one .mcap file, found {len(files)}')
    return files[0]


def check_bag(bag: Path | str) -> BagInfo | None:
    """The summary of ``bag`` if it is intact, None if it needs recovery.

    Intact is more than :func:`~biped_bag.bagio.open_bag` checks (metadata, magic, footer,
    summary): every chunk of every storage file must check out as in :func:`scan_mcap`, with
    nothing skipped or appended and as many messages as the metadata counts, and reading the
    bag the way the tools do (rosbags, through the summary's chunk index) must give them all.
    A chunk without CRC (rosbags writes none; :class:`~biped_bag.bagio.BagWriter` does)
    whose damaged bytes still decompress and deserialize cannot be told from an intact one.

    Raises
    ------
    BagError
        As :func:`scan_mcap` (recovery would fail the same way).
    """
    return _check_bag(Path(bag), {})


def _check_bag(bag: Path, scans: dict[Path, McapScan]) -> BagInfo | None:
    """:func:`check_bag`; the scans it made go into ``scans`` (by file) for recovery."""
    given = bag if bag.is_file() else None
    bag_dir = bag.parent if given else bag
    if not (bag_dir / 'metadata.yaml').is_file():
        return None
    try:
        info = open_bag(bag_dir, require_messages=False)
    except BagError:
        return None
    if given and given.resolve() not in {f.resolve() for f in info.storage_files}:
        return None
    scanned = 0
    for file in info.storage_files:
        scan = scans[Path(file).resolve()] = scan_mcap(file)
        if not scan.clean:
            return None
        scanned += len(scan.messages)
    if scanned != info.message_count:
        return None
    try:
        read = sum(1 for _ in read_raw(bag_dir))
    except BagError:  # e.g. a damaged chunk index in the summary
        return None
    return info if read == info.message_count else None


def recover(bag: Path | str, output: Path | str | None = None, *,
            _scans: dict[Path, McapScan] | None = None) -> RecoveryReport:
    """Rebuild a valid bag from what checks out in the MCAP file of ``bag``.

    Parameters
    ----------
    bag
        The damaged bag directory (or its ``.mcap`` file).
    output
        New bag directory to write; ``None`` repairs ``bag`` in place and keeps the old file
        as ``<name>.mcap.truncated`` (cut off), ``.damaged`` or ``.orig`` (intact), a
        replaced ``metadata.yaml`` as ``metadata.yaml.orig``.

    Raises
    ------
    BagError
        No MCAP file, bad magic, a corrupt schema, nothing readable, ``output`` exists, or in
        place: a kept-file name is taken or ``metadata.yaml`` is not a file. Nothing written
        is left behind.
    """
    bag = Path(bag)
    src = _find_mcap(bag)
    bag_dir = src.parent
    # main's check has just scanned the file: the same bytes give the same scan
    scan = (_scans or {}).get(src.resolve()) or scan_mcap(src)
    if not scan.messages:
        damage = '' if scan.clean else f' ({scan.describe()})'
        raise BagError(f'{src}: no readable message, nothing to recover{damage}')
    in_place = output is None
    if in_place:
        kept, kept_meta = _in_place_names(bag_dir, src, scan)
        work: Path | None = bag_dir.parent / f'.{bag_dir.name}.recovering'
        target = work / bag_dir.name
        if work.exists():
            shutil.rmtree(work)  # left by a run that was killed
    else:
        work, target = None, Path(output)
        if target.exists():
            raise BagError(f'{target}: exists already, not overwriting')

    jazzy = jazzy_typestore()
    created = work  # what to remove on failure: only what this call made
    try:
        writer = BagWriter(target, typestore=jazzy, compress=scan.compressed)
        created = created or target
        try:
            topic_of: dict[int, str] = {}
            for cid, topic in scan.topics.items():
                if topic.topic not in writer.topics:
                    writer.add_topic(topic.topic, topic.msgtype, topic.qos,
                                     msgdef=topic.msgdef, rihs01=topic.rihs01)
                topic_of[cid] = topic.topic
            for msg in scan.messages:
                writer.write(topic_of[msg.channel_id], msg.log_time, msg.data)
            counts = writer.close()
        except BaseException:
            writer.abort()
            raise
        open_bag(target)  # the rebuilt bag must pass the checks before it replaces anything
        if not in_place and (bag_dir / 'run.yaml').is_file():
            # biped-walk's description of the run: the rebuilt bag analyses as the run it is
            shutil.copy2(bag_dir / 'run.yaml', target / 'run.yaml')
        report = RecoveryReport(target, counts, scan.bytes_total, scan.data_end,
                                min(m.log_time for m in scan.messages),
                                max(m.log_time for m in scan.messages), damage=scan.describe())
        if in_place:
            _swap_in(bag_dir, target, [(src, kept), (bag_dir / 'metadata.yaml', kept_meta)])
            report.output, report.kept_original = bag_dir, kept
            report.kept_metadata = kept_meta
    except (BagWriteError, OSError) as err:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise _write_failed(bag, bag_dir, target, in_place, err) from None
    except BaseException:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise
    if work is not None:
        shutil.rmtree(work, ignore_errors=True)
    return report


def _write_failed(bag: Path, bag_dir: Path, target: Path, in_place: bool,
                  err: OSError | BagWriteError) -> BagError:
    """One line on a rebuilt bag that could not be written (nothing of it is left)."""
    code = err.errno
    cause = os.strerror(code) if code else str(err)
    if in_place:
        return BagError(f'{bag_dir}: cannot rebuild the bag in place ({cause}); write it to '
                        f'another disk with: biped-bag-recover {bag} --output NEW_DIR')
    return BagError(f'{target}: cannot write the rebuilt bag ({cause}); nothing was written')


def _in_place_names(bag_dir: Path, src: Path, scan: McapScan) -> tuple[Path, Path | None]:
    """Names to keep the damaged file and the old metadata under; BagError if unusable."""
    others = [f for f in bag_dir.glob('*.mcap') if f != src]
    if others:
        raise BagError(f'{bag_dir}: holds {len(others) + 1} .mcap files; recover {src.name} '
                       'with --output NEW_DIR')
    meta = bag_dir / 'metadata.yaml'
    if meta.exists() and not meta.is_file():
        raise BagError(f'{meta}: is a directory, not a metadata file; move it away or '
                       'recover with --output NEW_DIR')
    cut_only = not scan.complete and not scan.skipped_bytes and not scan.orphaned
    suffix = '.orig' if scan.clean else '.truncated' if cut_only else '.damaged'
    kept = src.with_name(src.name + suffix)
    kept_meta = meta.with_name('metadata.yaml.orig') if meta.is_file() else None
    for path in (kept, kept_meta):
        if path is not None and (path.exists() or path.is_symlink()):
            raise BagError(f'{path}: exists already, not overwriting; move it away first')
    return kept, kept_meta


def _swap_in(bag_dir: Path, new_dir: Path, keep: list[tuple[Path, Path | None]]) -> None:
    """Move the old files aside (``keep``: old, kept name) and the rebuilt bag in; all or none.

    Every rename is undone if a later one fails, so the bag directory is never left holding a
    mix of the damaged and the rebuilt bag.
    """
    done: list[tuple[Path, Path]] = []
    try:
        for old, kept in keep:
            if kept is not None:
                old.rename(kept)
                done.append((kept, old))
        for item in sorted(new_dir.iterdir()):
            dest = bag_dir / item.name
            if dest.exists():
                raise BagError(f'{dest}: exists already, not overwriting')
            item.rename(dest)
            done.append((dest, item))
    except BaseException:
        for now, before in reversed(done):
            now.rename(before)
        raise


def main(argv: list[str] | None = None) -> int:
    """Console entry point; one line on stderr and exit 1 on failure."""
    parser = argparse.ArgumentParser(
        prog='biped-bag-recover',
        description='Rebuild a valid bag (metadata.yaml + mcap) from a damaged recording.')
    parser.add_argument('bag', type=Path, help='damaged bag directory (or its .mcap file)')
    parser.add_argument('--output', type=Path, default=None,
                        help='write the rebuilt bag here instead of repairing in place')
    args = parser.parse_args(argv)
    try:
        scans: dict[Path, McapScan] = {}
        info = _check_bag(args.bag, scans) if args.output is None else None
        if info is not None:
            print(f'biped-bag-recover: {info.path} is a valid bag '
                  f'({info.message_count} messages, every chunk checked), nothing to do')
            return 0
        report = recover(args.bag, args.output, _scans=scans)
    except (BagError, OSError) as err:
        # BagError is one line already; an OSError names its file
        print(f'biped-bag-recover: error: {" ".join(str(err).split())}', file=sys.stderr)
        return 1
    kept = f'; damaged file kept as {report.kept_original}' if report.kept_original else ''
    if report.kept_metadata:
        kept += f', old metadata.yaml as {report.kept_metadata.name}'
    print(f'biped-bag-recover: {report.output}: {report.message_count} messages on '
          f'{len(report.counts)} topics, t = {report.start_ns * 1e-9:.3f}..'
          f'{report.end_ns * 1e-9:.3f} s; {report.damage}{kept}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
