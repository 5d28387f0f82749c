"""Damaged copies of a short complete bag for the incomplete-bag tests (pure): the first
:data:`BASE_S` of the reference bag ``flat_impedance`` (its first 3 strikes, the last one cut by
the run's end), written once per process through the project's bag writer with a run.yaml
planned to last that long. Damage is a topic dropped or messages lost (rewritten), a chunk zeroed
or the file cut as a kill leaves it (then recovered by biped-bag-recover); each damaged bag is
compared with the short bag's own analysis."""

from __future__ import annotations

import atexit
import functools
import shutil
import struct
import tempfile
from pathlib import Path

import pytest
import yaml

from biped_analysis import analyze
from biped_bag import bag_recover, bagio
from biped_common import topics

REF = Path(__file__).resolve().parents[2] / 'bags' / 'reference' / 'flat_impedance'
#: what the analysis and biped-plot read (the other topics only slow the copies down)
KEEP = (*analyze.SERIES_TOPICS, topics.JOINT_STATES)
CHUNK_BYTES = 65536   # ~1400 messages, ~0.03 s of the run a chunk
#: the xdist group of the modules that damage the reference bag: one worker reads it once
DAMAGED_GROUP = pytest.mark.xdist_group('damaged_bags')
#: the short base bag's length: strike 3 (t = 2.7 s) is in its weight acceptance at the end
BASE_S = 2.75


@functools.lru_cache(maxsize=None)
def read_reference(ref: Path = REF) -> tuple[tuple[str, int, bytes, str], ...]:
    """The reference bag's messages on :data:`KEEP`, undecoded (read once per process)."""
    return tuple(bagio.read_raw(ref, KEEP))


@functools.lru_cache(maxsize=None)
def base_bag(ref: Path = REF, end_s: float = BASE_S) -> Path:
    """The first ``end_s`` of ``ref`` (its :data:`KEEP` topics), a complete bag planned to last
    ``end_s``; written once per process into a temporary directory."""
    tmp = Path(tempfile.mkdtemp(prefix='damaged_bags_'))
    atexit.register(shutil.rmtree, tmp, True)
    raw = tuple(m for m in read_reference(ref) if m[1] <= round(end_s * 1e9))
    path = rewrite(raw, tmp / ref.name, ref=ref)
    run = yaml.safe_load((ref / 'run.yaml').read_text())
    run['duration_s'] = end_s
    run['parameters']['biped_sim']['ros__parameters']['duration'] = end_s
    (path / 'run.yaml').write_text(yaml.safe_dump(run, sort_keys=False))
    return path


@functools.lru_cache(maxsize=None)
def read_base() -> tuple[tuple[str, int, bytes, str], ...]:
    """The short base bag's messages, undecoded (read once per process)."""
    return tuple(bagio.read_raw(base_bag(), KEEP))


def rewrite(raw, path: Path, *, drop=(), lose=None, topics_lost=KEEP, ref: Path = REF) -> Path:
    """The bag ``ref``'s ``raw`` messages written to ``path`` (with its run.yaml), without the
    topics ``drop`` and without the messages of ``topics_lost`` logged in
    ``lose = (t0_s, t1_s)``."""
    info = bagio.open_bag(ref)
    writer = bagio.BagWriter(path, chunk_bytes=CHUNK_BYTES)
    for topic in KEEP:
        if topic not in drop:
            writer.add_topic(topic, info.topics[topic].msgtype, info.topics[topic].offered_qos)
    for topic, t_ns, data, _type in raw:
        if topic in drop:
            continue
        if lose is not None and topic in topics_lost and lose[0] <= t_ns * 1e-9 <= lose[1]:
            continue
        writer.write(topic, t_ns, data)
    writer.close()
    shutil.copy(ref / 'run.yaml', path / 'run.yaml')
    return path


def chunks(mcap: Path) -> list[tuple[int, int, int]]:
    """``(offset, start_ns, end_ns)`` of every chunk record of an MCAP file."""
    data = mcap.read_bytes()
    pos, found = len(bagio.MCAP_MAGIC), []
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, pos)
        if opcode == 0x0F:   # data end
            break
        if opcode == 0x06:
            start, end = struct.unpack_from('<QQ', data, pos + 9)
            found.append((pos, start, end))
        pos += 9 + length
    return found


def zero_chunk_and_recover(bag: Path, after_s: float) -> tuple[int, int]:
    """Zero the messages of the first chunk starting after ``after_s`` (its CRC no longer
    matches), recover the bag in place; the chunk's ``(start_ns, end_ns)``."""
    mcap = bag / f'{bag.name}.mcap'
    pos, start, end = next(c for c in chunks(mcap) if c[1] * 1e-9 > after_s)
    data = bytearray(mcap.read_bytes())
    body = pos + 9 + 8 + 8 + 8 + 4   # opcode, length, start, end, size, crc
    name_len = struct.unpack_from('<I', data, body)[0]
    records = body + 4 + name_len + 8
    length = struct.unpack_from('<Q', data, records - 8)[0]
    data[records:records + length] = bytes(length)
    mcap.write_bytes(bytes(data))
    assert bag_recover.main([str(bag)]) == 0
    return start, end


def cut_and_recover(bag: Path, after_s: float) -> None:
    """Cut the file inside the first chunk starting after ``after_s`` and drop the metadata, as
    a SIGKILL of the recorder leaves it; recover the bag in place."""
    mcap = bag / f'{bag.name}.mcap'
    pos = next(c[0] for c in chunks(mcap) if c[1] * 1e-9 > after_s)
    with mcap.open('r+b') as f:
        f.truncate(pos + 100)
    (bag / 'metadata.yaml').unlink()
    assert bag_recover.main([str(bag)]) == 0
