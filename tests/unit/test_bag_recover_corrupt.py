"""Damaged bags (bad metadata fields, corrupt schemas and chunks, appended bytes): one clear line,
nothing lost, nothing half-written left behind, a damaged bag never called valid."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from biped_bag import bag_recover, bagio
from test_bagio import joint_state, write_bag


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` with its content (None for a directory)."""
    return {str(p.relative_to(root)): None if p.is_dir() else p.read_bytes()
            for p in sorted(root.rglob('*'))}


def _one_line(text: str) -> str:
    assert text.count('\n') <= 1 and 'Traceback' not in text, text
    return text


def _edit_metadata(bag: Path, **fields: object) -> None:
    path = bag / 'metadata.yaml'
    doc = yaml.safe_load(path.read_text())
    doc['rosbag2_bagfile_information'].update(fields)
    path.write_text(yaml.safe_dump(doc))


def _chunk_offsets(data: bytes) -> list[int]:
    pos, found = len(bagio.MCAP_MAGIC), []
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, pos)
        if opcode == 0x0F:
            break
        if opcode == 0x06:
            found.append(pos)
        pos += 9 + length
    return found


def _zero_crcs(mcap: Path) -> None:
    """Zero the chunk CRCs, as rosbags itself (and so the reference bags) writes them."""
    data = bytearray(mcap.read_bytes())
    for pos in _chunk_offsets(bytes(data)):
        data[pos + 33:pos + 37] = bytes(4)
    mcap.write_bytes(bytes(data))


def _compressed_bag(path: Path, ticks: int = 3000, *, crc: bool = True) -> list[tuple]:
    """A complete zstd bag like the recorder's (write_bag with compression), its messages.

    ``crc=False``: without chunk CRCs (see :func:`_zero_crcs`).
    """
    writer = bagio.BagWriter(path, chunk_bytes=16384, compress=True)
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    for k in range(ticks):
        writer.write('/joint_states', (k + 1) * 1_000_000, joint_state(k))
    writer.close()
    if not crc:
        _zero_crcs(path / f'{path.name}.mcap')
    return list(bagio.read_raw(path))


# ---------------------------------------------------------------- metadata.yaml


@pytest.mark.parametrize('fields, expected', [
    ({'relative_file_paths': [None]}, 'relative_file_paths entry None is not a string'),
    ({'relative_file_paths': [{'a': 1}]}, "relative_file_paths entry {'a': 1} is not a string"),
    ({'version': float('inf')}, 'version = inf, expected an integer'),
    ({'version': True}, 'version = True, expected an integer'),
    ({'storage_identifier': 7}, 'storage_identifier = 7, expected a string'),
    ({'relative_file_paths': 'b.mcap'}, "relative_file_paths = 'b.mcap', expected a list"),
    ({'relative_file_paths': ['../other/x.mcap']}, 'points outside the bag directory'),
    ({'relative_file_paths': ['/abs/b.mcap']}, 'points outside the bag directory'),
    ({'relative_file_paths': ['sub/b.mcap']}, 'is not a file directly in the bag directory'),
    ({'relative_file_paths': ['']}, "relative_file_paths entry '' is empty"),
])
def test_bad_metadata_fields_are_named_in_one_line(tmp_path, capsys, fields, expected):
    bag = tmp_path / 'b'
    write_bag(bag, 100)
    # ../other/b.mcap exists: the opener must not check one file while rosbags reads another
    write_bag(tmp_path / 'other', 10)
    _edit_metadata(bag, **fields)
    for call in (lambda: bagio.open_bag(bag), lambda: list(bagio.read_messages(bag))):
        with pytest.raises(bagio.BagError, match='corrupt metadata.yaml') as err:
            call()
        assert expected in _one_line(str(err.value))
    # the recovery tool rebuilds the metadata and keeps the bad one
    old = (bag / 'metadata.yaml').read_bytes()
    assert bag_recover.main([str(bag)]) == 0
    out = capsys.readouterr().out
    assert 'MCAP file intact, no message lost' in out and 'metadata.yaml.orig' in out
    assert (bag / 'metadata.yaml.orig').read_bytes() == old
    assert (bag / 'b.mcap.orig').is_file()
    assert bagio.open_bag(bag).message_count == 200


def test_metadata_yaml_that_is_a_directory_is_reported_as_one(tmp_path, capsys):
    bag = tmp_path / 'b'
    write_bag(bag, 100)
    (bag / 'metadata.yaml').unlink()
    (bag / 'metadata.yaml').mkdir()
    with pytest.raises(bagio.BagError, match='metadata.yaml: is a directory'):
        bagio.open_bag(bag)
    with pytest.raises(bagio.BagError, match='metadata.yaml: is a directory'):
        bagio.open_bag(bag / 'b.mcap')
    before = _tree(tmp_path)
    assert bag_recover.main([str(bag)]) == 1
    err = _one_line(capsys.readouterr().err)
    assert 'is a directory' in err and '--output' in err
    assert _tree(tmp_path) == before
    assert bag_recover.main([str(bag), '--output', str(tmp_path / 'fixed')]) == 0
    assert bagio.open_bag(tmp_path / 'fixed').message_count == 200


# ---------------------------------------------------------------- schemas, partial output


@pytest.mark.parametrize('damage', [b'\xff\xfe\xfd\xfc\xfb', b'@@ ## !!'])
def test_corrupt_schema_is_one_line_and_leaves_nothing_behind(tmp_path, capsys, damage):
    bag = tmp_path / 'b'
    write_bag(bag, 300)  # uncompressed: the schema text lies in the file as is
    (bag / 'metadata.yaml').unlink()
    mcap = bag / 'b.mcap'
    _zero_crcs(mcap)  # with its CRC the whole chunk would be corrupt, not just the schema
    data = bytearray(mcap.read_bytes())
    at = data.index(b'uint32 nanosec')
    data[at:at + len(damage)] = damage
    mcap.write_bytes(bytes(data))
    before = _tree(tmp_path)
    for args in ([str(bag)], [str(mcap)], [str(bag), '--output', str(tmp_path / 'new')]):
        assert bag_recover.main(args) == 1
        err = _one_line(capsys.readouterr().err)
        assert err.startswith('biped-bag-recover: error: ')
        assert 'corrupt message definition' in err and "channel '/clock'" in err
        assert "schema 'rosgraph_msgs/msg/Clock'" in err
        assert _tree(tmp_path) == before  # no .b.recovering/, no new/, bag untouched


@pytest.mark.parametrize('in_place', [True, False])
def test_failure_while_writing_removes_the_partial_output(tmp_path, monkeypatch, in_place):
    bag = tmp_path / 'b'
    writer = write_bag(bag, 2000, chunk_bytes=4096, close=False)
    writer.abort()
    before = _tree(tmp_path)
    calls = []
    write = bagio.BagWriter.write

    def failing_write(self: bagio.BagWriter, topic: str, t_ns: int, data: bytes) -> None:
        calls.append(t_ns)
        if len(calls) == 1500:  # the disk fills up half way through the rebuilt bag
            raise OSError(28, 'No space left on device')
        write(self, topic, t_ns, data)

    monkeypatch.setattr(bagio.BagWriter, 'write', failing_write)
    with pytest.raises(bagio.BagError, match='No space left on device') as err:
        bag_recover.recover(bag, None if in_place else tmp_path / 'new')
    # in place: one line suggesting to write the rebuilt bag elsewhere
    assert ('--output NEW_DIR' in str(err.value)) == in_place
    assert _tree(tmp_path) == before


# ---------------------------------------------------------------- corrupt chunks


@pytest.mark.parametrize('crc', [True, False])
def test_corrupt_middle_chunk_is_not_valid_and_later_chunks_are_kept(tmp_path, capsys, crc):
    bag = tmp_path / 'b'
    complete = _compressed_bag(bag, crc=crc)
    mcap = bag / 'b.mcap'
    data = bytearray(mcap.read_bytes())
    chunks = _chunk_offsets(bytes(data))
    hit = chunks[len(chunks) // 2]
    data[hit + 200:hit + 600] = bytes(range(256)) + bytes(144)  # ~400 bytes, header intact
    mcap.write_bytes(bytes(data))
    bagio.open_bag(bag)  # metadata, magic and footer are all fine...
    with pytest.raises(bagio.BagError):  # ...but the messages are not
        list(bagio.read_raw(bag))
    copy = tmp_path / 'copy'
    copy.mkdir()
    (copy / 'b.mcap').write_bytes(bytes(data))

    for args, out in (([str(bag)], bag),
                      ([str(copy / 'b.mcap'), '--output', str(tmp_path / 'o1')], tmp_path / 'o1')):
        assert bag_recover.main(args) == 0
        line = _one_line(capsys.readouterr().out)
        assert 'nothing to do' not in line and 'trailing' not in line
        got = list(bagio.read_raw(out))
        lost = len(complete) - len(got)
        assert 0 < lost < 200  # one 16 KiB chunk of ~150 B messages
        assert f'1 corrupt chunk, {lost} messages lost; reading resumed' in line
        # what is kept is everything but one run of messages, later chunks included
        first_lost = next(i for i, m in enumerate(got) if m != complete[i])
        assert got == complete[:first_lost] + complete[first_lost + lost:]
        assert got[-1] == complete[-1]
    assert (bag / 'b.mcap.damaged').read_bytes() == bytes(data)
    assert (copy / 'b.mcap').read_bytes() == bytes(data)  # --output leaves it as it was
    assert bag_recover.check_bag(bag) is not None
    assert bag_recover.main([str(bag)]) == 0
    assert 'nothing to do' in capsys.readouterr().out


def test_chunk_with_a_destroyed_header_is_skipped_by_resync(tmp_path, capsys):
    write_bag(tmp_path / 'full', 3000, chunk_bytes=8192)
    complete = list(bagio.read_raw(tmp_path / 'full'))
    bag = tmp_path / 'b'
    writer = write_bag(bag, 3000, chunk_bytes=8192, close=False)
    writer.abort()  # killed: no summary, the loss is only known from the message index
    mcap = bag / 'b.mcap'
    data = bytearray(mcap.read_bytes())
    hit = _chunk_offsets(bytes(data))[10]
    data[hit:hit + 40] = b'\xee' * 40  # opcode and lengths gone: the framing is lost
    mcap.write_bytes(bytes(data))
    assert bag_recover.main([str(bag), '--output', str(tmp_path / 'new')]) == 0
    line = _one_line(capsys.readouterr().out)
    got = list(bagio.read_raw(tmp_path / 'new'))
    assert set(got) <= set(complete)
    assert got[-1] in complete[-120:]  # chunks after the damaged one are kept
    lost_here = complete.index(got[-1]) + 1 - len(got)  # not counting the tail of the kill
    assert 0 < lost_here < 120
    assert f'1 unreadable region, at least {lost_here} messages lost' in line


# ---------------------------------------------------------------- trailing bytes


def test_appended_bytes_are_trailing_data_not_truncation(tmp_path, capsys):
    bag = tmp_path / 'b'
    write_bag(bag, 500)
    complete = list(bagio.read_raw(bag))
    with (bag / 'b.mcap').open('ab') as f:
        f.write(os.urandom(3000))
    with pytest.raises(bagio.BagError) as err:
        bagio.open_bag(bag)
    text = _one_line(str(err.value))
    assert 'has 3000 bytes of trailing data after the end of the MCAP file' in text
    assert 'truncated' not in text and 'biped-bag-recover' in text
    assert bag_recover.main([str(bag)]) == 0
    line = capsys.readouterr().out
    assert '3000 bytes of trailing data after the MCAP footer ignored' in line
    assert list(bagio.read_raw(bag)) == complete


def test_recover_cli_never_prints_a_traceback_for_a_corrupt_schema(tmp_path):
    bag = tmp_path / 'b'
    write_bag(bag, 100)
    (bag / 'metadata.yaml').unlink()
    mcap = bag / 'b.mcap'
    _zero_crcs(mcap)
    mcap.write_bytes(mcap.read_bytes().replace(b'uint32 nanosec', b'\xff' * 14, 1))
    res = subprocess.run([sys.executable, '-m', 'biped_bag.bag_recover', str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 1
    assert _one_line(res.stderr).startswith('biped-bag-recover: error: ')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['b']
