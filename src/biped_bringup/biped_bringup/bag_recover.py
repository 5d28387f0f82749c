"""``biped-bag-recover DIR``: rebuild a valid bag from the readable part of a truncated MCAP.

A recorder killed with SIGKILL (or a machine losing power) leaves its bag directory with an
``.mcap`` file that ends in the middle of a chunk, without summary, footer and ``metadata.yaml``.
Every chunk written before the kill is complete: this tool reads the file record by record,
keeps every complete record (schemas, channels, messages inside complete chunks), stops at the
first incomplete or unreadable one, and writes a fresh bag (metadata v9 + rewritten mcap).

In place (default) the damaged file is kept beside the new one as ``<name>.mcap.truncated``;
with ``--output NEW`` a new bag directory is written and the damaged one is left untouched.
Same idea as ``mcap recover`` (foxglove mcap CLI) plus ``ros2 bag reindex``, without either.
"""

from __future__ import annotations

import argparse
import shutil
import struct
import sys
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, McapRecord, Message, Schema
from mcap.stream_reader import breakup_chunk
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from .bagio import MCAP_MAGIC, BagError, BagWriter, open_bag

_RECORD_HEAD = struct.Struct('<BQ')  # opcode, body length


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

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def _complete_records(data: bytes) -> tuple[list[bytes], int]:
    """Top-level MCAP records (opcode + length + body) that lie entirely inside ``data``.

    Returns the records and the offset where the readable part ends (the first record that
    is cut off, or the data-end record of a complete file).
    """
    if not data.startswith(MCAP_MAGIC):
        raise BagError('not an MCAP file (bad magic)')
    pos, records = len(MCAP_MAGIC), []
    while pos + _RECORD_HEAD.size <= len(data):
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        end = pos + _RECORD_HEAD.size + length
        if end > len(data) or opcode in (Opcode.DATA_END, Opcode.FOOTER):
            break
        records.append(data[pos:end])
        pos = end
    return records, pos


def _parse_record(raw: bytes) -> list[McapRecord]:
    """Schema, channel and message records of one complete top-level record (chunks opened)."""
    opcode, length = _RECORD_HEAD.unpack_from(raw, 0)
    body = ReadDataStream(BytesIO(raw[_RECORD_HEAD.size:]))
    if opcode == Opcode.CHUNK:
        return breakup_chunk(Chunk.read(body))
    if opcode == Opcode.SCHEMA:
        return [Schema.read(body)]
    if opcode == Opcode.CHANNEL:
        return [Channel.read(body)]
    if opcode == Opcode.MESSAGE:
        return [Message.read(body, length)]
    return []


def scan_mcap(path: Path) -> tuple[dict[int, Schema], list[Channel], list[Message], int, int]:
    """Schemas, channels (in order of appearance) and messages of the readable part of a file.

    Returns ``(schemas, channels, messages, bytes_used, bytes_total)``. A complete record that
    fails to parse (corrupt chunk) ends the readable part like a cut-off one.
    """
    data = path.read_bytes()
    try:
        records, used = _complete_records(data)
    except BagError as exc:
        raise BagError(f'{path}: {exc}') from None
    schemas: dict[int, Schema] = {}
    channels: list[Channel] = []
    messages: list[Message] = []
    for raw in records:
        try:
            parsed = _parse_record(raw)
        except Exception:  # noqa: BLE001 - any parse failure marks the end of readable data
            break
        for rec in parsed:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels.append(rec)
            elif isinstance(rec, Message):
                messages.append(rec)
    return schemas, channels, messages, used, len(data)


def _find_mcap(bag: Path) -> Path:
    if bag.is_file() and bag.suffix == '.mcap':
        return bag
    if not bag.is_dir():
        raise BagError(f'{bag}: no such bag directory')
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{bag}: expected one .mcap file, found {len(files)}')
    return files[0]


def recover(bag: Path | str, output: Path | str | None = None) -> RecoveryReport:
    """Rebuild a valid bag from the readable prefix of the MCAP file of ``bag``.

    Parameters
    ----------
    bag
        The damaged bag directory (or its ``.mcap`` file).
    output
        New bag directory to write; ``None`` repairs ``bag`` in place and keeps the damaged
        file as ``<name>.mcap.truncated``.

    Raises
    ------
    BagError
        No MCAP file, bad magic, nothing readable, or ``output`` exists.
    """
    bag = Path(bag)
    src = _find_mcap(bag)
    bag_dir = src.parent
    schemas, channels, messages, used, total = scan_mcap(src)
    if not messages:
        raise BagError(f'{src}: no complete chunk, nothing to recover')
    in_place = output is None
    target = bag_dir.parent / f'.{bag_dir.name}.recovering' / bag_dir.name if in_place \
        else Path(output)
    if in_place and target.parent.exists():
        shutil.rmtree(target.parent)
    if not in_place and target.exists():
        raise BagError(f'{target}: exists already, not overwriting')

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(target, typestore=jazzy)
    topic_of: dict[int, str] = {}
    try:
        for ch in channels:
            schema = schemas.get(ch.schema_id)
            if schema is None or ch.topic in writer.topics:
                continue
            msgdef = schema.data.decode('utf-8')
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(msgdef, schema.name))
            qos = parse_qos(ch.metadata.get('offered_qos_profiles', ''))
            writer.add_topic(ch.topic, schema.name, qos, msgdef=msgdef,
                             rihs01=store.hash_rihs01(schema.name))
            topic_of[ch.id] = ch.topic
        for msg in messages:
            topic = topic_of.get(msg.channel_id)
            if topic is not None:
                writer.write(topic, msg.log_time, msg.data)
        counts = writer.close()
    except BaseException:
        writer.abort()
        raise
    report = RecoveryReport(target, counts, total, used,
                            min(m.log_time for m in messages), max(m.log_time for m in messages))
    if in_place:
        kept = src.with_name(src.name + '.truncated')
        src.rename(kept)
        for item in target.iterdir():
            item.replace(bag_dir / item.name)
        shutil.rmtree(target.parent)
        report.output, report.kept_original = bag_dir, kept
    open_bag(report.output)  # the rebuilt bag must pass the same checks as any other
    return report


def main(argv: list[str] | None = None) -> int:
    """Console entry point; one line on stderr and exit 1 on failure."""
    parser = argparse.ArgumentParser(
        prog='biped-bag-recover',
        description='Rebuild a valid bag (metadata.yaml + mcap) from a truncated recording.')
    parser.add_argument('bag', type=Path, help='damaged bag directory (or its .mcap file)')
    parser.add_argument('--output', type=Path, default=None,
                        help='write the rebuilt bag here instead of repairing in place')
    args = parser.parse_args(argv)
    if args.output is None and (args.bag / 'metadata.yaml').is_file():
        try:
            info = open_bag(args.bag, require_messages=False)
        except BagError:
            pass
        else:
            print(f'biped-bag-recover: {info.path} is a valid bag '
                  f'({info.message_count} messages), nothing to do')
            return 0
    try:
        report = recover(args.bag, args.output)
    except BagError as err:
        print(f'biped-bag-recover: error: {err}', file=sys.stderr)
        return 1
    except OSError as err:
        print(f'biped-bag-recover: error: {err}', file=sys.stderr)
        return 1
    lost = report.bytes_total - report.bytes_used
    kept = f'; damaged file kept as {report.kept_original}' if report.kept_original else ''
    print(f'biped-bag-recover: {report.output}: {report.message_count} messages on '
          f'{len(report.counts)} topics, t = {report.start_ns * 1e-9:.3f}..'
          f'{report.end_ns * 1e-9:.3f} s; {lost} trailing bytes unreadable{kept}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
